//! `pitwall history --plot FILE.svg`: max stable speed and ALT against training data, one point
//! per model (iteration), as a small self-contained SVG for a report or a paper.

use std::fmt::Write as _;

use super::history::Iteration;

const W: f64 = 640.0;
const H: f64 = 240.0;
const PAD: f64 = 48.0;

/// One panel: `values` (x, y) drawn as a polyline with points, axes labelled.
fn panel(out: &mut String, top: f64, title: &str, unit: &str, values: &[(f64, f64)]) {
    let _ = writeln!(out, r#"<text x="{PAD}" y="{}" font-size="14">{title}</text>"#, top + 18.0);
    if values.is_empty() {
        // No bounds to draw axes between.
        let _ = writeln!(
            out,
            r#"<text x="{PAD}" y="{}" font-size="12">no model has passed the protocol yet</text>"#,
            top + H / 2.0
        );
        return;
    }
    let (x0, x1) = bounds(values.iter().map(|v| v.0));
    let (_, y1) = bounds(values.iter().map(|v| v.1));
    let px = |x: f64| PAD + (x - x0) / (x1 - x0).max(1e-9) * (W - 2.0 * PAD);
    let py = |y: f64| top + H - PAD - y / y1.max(1e-9) * (H - 2.0 * PAD);
    let _ = writeln!(
        out,
        r#"<line x1="{PAD}" y1="{b}" x2="{r}" y2="{b}" stroke="black"/><line x1="{PAD}" y1="{t}" x2="{PAD}" y2="{b}" stroke="black"/>"#,
        b = top + H - PAD,
        r = W - PAD,
        t = top + PAD
    );
    let _ = writeln!(
        out,
        r#"<text x="4" y="{}" font-size="11">{y1:.0} {unit}</text>"#,
        top + PAD + 4.0
    );
    let _ = writeln!(
        out,
        r#"<text x="{PAD}" y="{}" font-size="11">{x0:.0}</text>"#,
        top + H - PAD + 16.0
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="11" text-anchor="end">{x1:.0} training frames</text>"#,
        W - PAD,
        top + H - PAD + 16.0
    );
    let points: Vec<String> =
        values.iter().map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y))).collect();
    let _ = writeln!(
        out,
        r#"<polyline fill="none" stroke="steelblue" stroke-width="2" points="{}"/>"#,
        points.join(" ")
    );
    for &(x, y) in values {
        let _ = writeln!(
            out,
            r#"<circle cx="{:.1}" cy="{:.1}" r="3" fill="steelblue"><title>{y:.1} {unit}</title></circle>"#,
            px(x),
            py(y)
        );
    }
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// The SVG document for the iterations table; models that never passed are left out.
pub fn svg(table: &[Iteration]) -> String {
    // Without training metadata the x axis falls back to the iteration number.
    let x = |i: &Iteration| if i.frames > 0 { i.frames as f64 } else { i.iteration as f64 };
    let speed: Vec<(f64, f64)> =
        table.iter().filter_map(|i| i.max_stable_speed_mph.map(|s| (x(i), s))).collect();
    let alt: Vec<(f64, f64)> = table.iter().filter_map(|i| i.alt_s.map(|a| (x(i), a))).collect();
    let mut out = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{}" font-family="sans-serif">"#,
        2.0 * H
    );
    out.push('\n');
    panel(&mut out, 0.0, "max stable speed", "mph", &speed);
    panel(&mut out, H, "average lap time at that speed", "s", &alt);
    out.push_str("</svg>\n");
    out
}
