//! `pitwall history --plot FILE.svg|FILE.png`: max stable speed and ALT against training data,
//! one point per model (iteration), for a report or a paper.

use super::history::Iteration;
use crate::plot::{Figure, Mark, Series};

/// The two panels for the iterations table; models that never passed have no point.
pub fn figures(table: &[Iteration]) -> Vec<Figure> {
    // Without training metadata the x axis falls back to the iteration number.
    let by_frames = table.iter().all(|i| i.frames > 0);
    let x = |i: &Iteration| if by_frames { i.frames as f64 } else { i.iteration as f64 };
    let x_label = if by_frames { "training frames" } else { "iteration" };
    let speed: Vec<(f64, f64)> =
        table.iter().filter_map(|i| i.max_stable_speed_mph.map(|s| (x(i), s))).collect();
    let alt: Vec<(f64, f64)> = table.iter().filter_map(|i| i.alt_s.map(|a| (x(i), a))).collect();
    let panel = |title: &str, y_label: &str, points: Vec<(f64, f64)>, y_top| Figure {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series: vec![
            Series { label: "model".into(), points: points.clone(), mark: Mark::Dot, color: 0 },
            Series { label: "in training order".into(), points, mark: Mark::Line, color: 0 },
        ],
        empty_note: "no model has passed the protocol yet".into(),
        y_top,
        legend_low: false,
    };
    vec![
        panel("Max stable speed", "mph", speed, None),
        panel("Average lap time at that speed", "s", alt, None),
    ]
}
