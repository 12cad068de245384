//! The review screen.
//!
//! ```text
//! ┌ title: pitwall review · session · frame · time · lap · revision · playback ─────┐
//! │ ┌ center camera ──────────────────────┐ ┌ frame ─────────────────────────────┐ │
//! │ │                                     │ │ control, labels (and originals),  │ │
//! │ │                                     │ │ expert, model, speed, tags, images│ │
//! │ └─────────────────────────────────────┘ └───────────────────────────────────┘ │
//! │ ┌ detail: one frame per column ─────────────────────────────────────────────┐ │
//! │ │ steering (yellow), throttle (green), model (magenta), cursor; marks; sel. │ │
//! │ ┌ session ──────────────────────────────────────────────────────────────────┐ │
//! │ │ marks of the whole session; cursor and selection                          │ │
//! └ status: event kind · labels · selection · undo · prompt ──────────────────────┘
//! ```

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Paragraph, Widget};

use super::actions::rate_name;
use super::app::{Overlay, PromptKind, ReviewApp};
use super::loader::ImageSlot;
use super::timeline;
use crate::input::Action;
use crate::tui::screens::overlays::HelpList;
use crate::tui::theme;
use crate::tui::widgets::camera::CameraPane;
use crate::tui::widgets::text::abbreviate;

/// The render-side image caches, one per camera.
#[derive(Debug)]
pub struct ReviewPanes {
    /// Center, left, right.
    pub cameras: [CameraPane; 3],
}

impl Default for ReviewPanes {
    fn default() -> Self {
        Self {
            cameras: [CameraPane::halfblocks(), CameraPane::halfblocks(), CameraPane::halfblocks()],
        }
    }
}

fn panel(title: String) -> Block<'static> {
    Block::bordered().border_style(theme::BORDER).title(Span::styled(title, theme::TITLE))
}

/// Draws the whole review screen.
pub fn render(app: &ReviewApp, panes: &mut ReviewPanes, area: Rect, buf: &mut Buffer) {
    let [title, body, detail, overview, status] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(6),
        Constraint::Length(7),
        Constraint::Length(4),
        Constraint::Length(2),
    ])
    .areas(area);
    render_title(app, title, buf);
    let side = if area.width >= 100 { 44 } else { 34 };
    let [cams, info] =
        Layout::horizontal([Constraint::Min(20), Constraint::Length(side)]).areas(body);
    render_cameras(app, panes, cams, buf);
    render_info(app, info, buf);
    let block = panel(format!(" detail ±{} frames ", detail.width.saturating_sub(2) / 2));
    timeline::detail(app, block.inner(detail), buf);
    block.render(detail, buf);
    let block = panel(format!(" session: {} frames ", app.len()));
    let inner = block.inner(overview);
    block.render(overview, buf);
    timeline::overview(app, inner, buf);
    render_status(app, status, buf);
    match app.overlay {
        Overlay::None => {}
        Overlay::Help => help(app, area, buf),
        Overlay::Diagnostics => super::diagnostics_panel::render(app, area, buf),
        Overlay::Map => super::map::render(app, area, buf),
    }
}

fn render_title(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    let name = app.session.dir.file_name().map_or_else(
        || app.session.dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let frame = app.session.frames.get(app.cursor);
    let lap = frame
        .and_then(|f| f.record.as_ref())
        .and_then(|r| r.lap)
        .map_or_else(String::new, |l| format!(" │ lap {}", l + 1));
    let play =
        app.playback.map_or_else(|| "paused".to_owned(), |p| format!("▶ {}", rate_name(p.rate)));
    let overdub = if app.overdub.is_some() { "  ● OVERDUB" } else { "" };
    let text = format!(
        " pitwall review │ {name} │ frame {}/{} │ {:.1} s{lap} │ rev {} │ {play}",
        app.cursor,
        app.len(),
        frame.map_or(0.0, |f| f.t),
        app.view.revision
    );
    Paragraph::new(Line::from(vec![
        Span::styled(text, theme::TITLE),
        Span::styled(overdub, theme::REC),
    ]))
    .render(area, buf);
}

fn render_cameras(app: &ReviewApp, panes: &mut ReviewPanes, area: Rect, buf: &mut Buffer) {
    let slots = app.images.get(&app.cursor);
    let has_sides = app
        .session
        .frames
        .get(app.cursor)
        .is_some_and(|f| f.images[1].is_some() || f.images[2].is_some());
    let (center, sides) = if has_sides && area.height >= 18 {
        let [c, s] = Layout::vertical([Constraint::Min(8), Constraint::Length(8)]).areas(area);
        (c, Some(s))
    } else {
        (area, None)
    };
    camera(slots.map(|s| &s[0]), &mut panes.cameras[0], " center ", center, buf);
    if let Some(sides) = sides {
        let [l, r] = Layout::horizontal([Constraint::Percentage(50); 2]).areas(sides);
        let [pl, pr] = {
            let [_, a, b] = &mut panes.cameras;
            [a, b]
        };
        camera(slots.map(|s| &s[1]), pl, " left ", l, buf);
        camera(slots.map(|s| &s[2]), pr, " right ", r, buf);
    }
}

fn camera(
    slot: Option<&ImageSlot>,
    pane: &mut CameraPane,
    title: &str,
    area: Rect,
    buf: &mut Buffer,
) {
    let block = panel(title.to_owned());
    let inner = block.inner(area);
    block.render(area, buf);
    let message = match slot {
        Some(ImageSlot::Loaded(view)) => {
            pane.render(view, inner, buf);
            return;
        }
        None => ("loading…".to_owned(), theme::LABEL),
        Some(ImageSlot::Absent) => ("no image for this camera".to_owned(), theme::LABEL),
        Some(ImageSlot::Missing(m) | ImageSlot::Failed(m)) => (m.clone(), theme::WARN),
    };
    Paragraph::new(vec![Line::raw(""), Line::styled(message.0, message.1)])
        .centered()
        .wrap(ratatui::widgets::Wrap { trim: true })
        .render(inner, buf);
}

fn render_info(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    let block = panel(" frame ".into());
    let inner = block.inner(area);
    block.render(area, buf);
    let Some(f) = app.session.frames.get(app.cursor) else { return };
    let v = &app.view.frames[app.cursor];
    let kv = |k: &str, val: String| {
        Line::from(vec![
            Span::styled(format!("{k:<9}"), theme::LABEL),
            Span::styled(val, theme::VALUE),
        ])
    };
    let orig = |now: f64, was: f64| {
        if (now - was).abs() > 1e-9 {
            format!("{now:+.3} (was {was:+.3})")
        } else {
            format!("{now:+.3}")
        }
    };
    let r = f.record.as_ref();
    let mut lines = vec![
        kv(
            "control",
            r.map_or_else(
                || "unknown (Udacity log)".into(),
                |r| format!("{:?}", r.control).to_lowercase(),
            ),
        ),
        kv("steer", orig(v.steering, f.steering)),
        kv("throttle", orig(v.throttle, f.throttle)),
        kv("speed", format!("{:.1} mph", f.speed_mph)),
    ];
    if let Some(r) = r {
        let opt = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{v:+.2}"));
        lines.push(kv("expert", opt(r.expert_steering)));
        lines.push(kv("model", opt(r.model_steering)));
    }
    if let Some(o) = &app.overdub {
        lines.push(Line::from(vec![
            Span::styled("overdub  ", theme::WARN),
            Span::styled(format!("steer {:+.3}", app.control.expert.steering), theme::VALUE),
            Span::styled(format!(" · {}/{} frames", o.steering.len(), o.range.len()), theme::LABEL),
        ]));
    }
    if let Some(p) = app.predictions.get(app.cursor).copied().flatten() {
        lines.push(kv("predicts", format!("{p:+.3} (off by {:+.3})", p - v.steering)));
    }
    let mut flags = Vec::new();
    if v.deleted {
        flags.push("DELETED".to_owned());
    }
    if v.relabelled {
        flags.push("relabelled".to_owned());
    }
    flags.extend(v.tags.iter().cloned());
    if !flags.is_empty() {
        lines.push(Line::styled(flags.join(" · "), theme::WARN));
    }
    Paragraph::new(lines).render(inner, buf);
}

fn render_status(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    if let Some((kind, text)) = &app.prompt {
        let label = match kind {
            PromptKind::GoTo => "go to (frame, 95.5s or 1:35)",
            PromptKind::Set => "set labels to",
            PromptKind::Scale => "scale labels by",
            PromptKind::Offset => "add to labels",
            PromptKind::Smooth => "smooth (window, or g + sigma)",
            PromptKind::Shift => "shift labels by frames",
            PromptKind::Tag => "tag",
        };
        Paragraph::new(Line::from(vec![
            Span::styled(format!(" {label}: "), theme::TITLE),
            Span::styled(format!("{text}▏"), theme::VALUE),
        ]))
        .render(area, buf);
        return;
    }
    let selection = app.selection().map_or_else(
        || "no selection".into(),
        |r| format!("sel {}..{} ({})", r.start, r.end, r.len()),
    );
    let text = format!(
        " {} │ {} │ {selection} │ undo: {}",
        app.event_kind.name(),
        app.labels,
        app.undo.as_deref().unwrap_or("-")
    );
    let [status, message] =
        Layout::vertical([Constraint::Length(1), Constraint::Length(1)]).areas(area);
    Paragraph::new(Span::styled(text, theme::LABEL)).render(status, buf);
    // The latest message on a line of its own, abbreviated only when longer than the line.
    if let Some((_, said)) = app.log.back() {
        let line = abbreviate(said, usize::from(message.width.saturating_sub(1)));
        Line::styled(format!(" {line}"), theme::WARN).render(message, buf);
    }
}

fn help(app: &ReviewApp, area: Rect, buf: &mut Buffer) {
    let entries: Vec<(String, &str)> = Action::ALL
        .iter()
        .filter_map(|&a| {
            let keys = app.keymap.review_bindings_of(a);
            (!keys.is_empty())
                .then(|| (keys.join(" "), a.describe().trim_start_matches("Review: ")))
        })
        .collect();
    let keys = |a| app.keymap.review_bindings_of(a).join("/");
    HelpList {
        title: "review keys",
        entries,
        foot: format!("keymap: {}", app.keymap.sources.join(" + ")),
        scroll_keys: format!("{} and {} scroll", keys(Action::Forward10s), keys(Action::Back10s)),
    }
    .render(app.help_scroll, 14, area, buf);
}
