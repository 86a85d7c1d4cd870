//! A picture of a whole game as SVG: the field, flag zones, every player's track and the
//! game's events (grabs, tags, the capture), with the result in a caption.

use std::fmt::Write;

use crate::config::CtfConfig;
use crate::field::Field;
use crate::team::{PlayerId, Team};
use crate::trajectory::Snapshot;

/// Pixels per metre.
const SCALE: f64 = 6.0;
/// Margin around the field (px).
const MARGIN: f64 = 24.0;
/// Height of the legend and caption below the field (px).
const FOOTER: f64 = 96.0;

/// Track colours: blue team members, then red team members (cycled for larger teams).
const BLUE: [&str; 3] = ["#1f5fbf", "#2aa7c9", "#6a4fc9"];
const RED: [&str; 3] = ["#c8342b", "#e8871e", "#b8307a"];

/// Something that happened to a player at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EventKind {
    Grab,
    Tagged,
    Capture,
}

fn colour(id: PlayerId, team_size: usize) -> &'static str {
    let member = id.0 % team_size;
    match id.team(team_size) {
        Team::Blue => BLUE[member % BLUE.len()],
        Team::Red => RED[member % RED.len()],
    }
}

struct Canvas {
    height: f64,
    svg: String,
}

impl Canvas {
    fn x(&self, x: f64) -> f64 {
        MARGIN + x * SCALE
    }

    fn y(&self, y: f64) -> f64 {
        MARGIN + (self.height - y) * SCALE
    }
}

/// Renders a recorded game. `labels` names each player (e.g. "2: att hard"); `caption`
/// is printed under the field.
pub fn render_svg(
    cfg: &CtfConfig,
    trajectory: &[Snapshot],
    labels: &[String],
    caption: &str,
) -> String {
    let field = Field::new(cfg);
    let [w, h] = cfg.world_size;
    let (width, height) = (w * SCALE + 2.0 * MARGIN, h * SCALE + 2.0 * MARGIN + FOOTER);
    let mut c = Canvas {
        height: h,
        svg: String::new(),
    };
    let _ = writeln!(
        c.svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="Helvetica, Arial, sans-serif" xml:space="preserve">"#
    );
    draw_field(&mut c, cfg, &field);
    let n = trajectory.first().map_or(0, |s| s.players.len());
    for p in 0..n {
        draw_track(&mut c, trajectory, PlayerId(p), cfg.team_size);
    }
    for (p, step, kind) in events(trajectory) {
        let s = &trajectory[step].players[p];
        draw_event(&mut c, s.x, s.y, kind, colour(PlayerId(p), cfg.team_size));
        let _ = writeln!(
            c.svg,
            r##"<text x="{:.1}" y="{:.1}" font-size="10" fill="#333">t{step}</text>"##,
            c.x(s.x) + 8.0,
            c.y(s.y) + 14.0
        );
    }
    draw_footer(&mut c, cfg, labels, caption, w);
    c.svg.push_str("</svg>\n");
    c.svg
}

fn draw_field(c: &mut Canvas, cfg: &CtfConfig, field: &Field) {
    let [w, h] = cfg.world_size;
    let (x0, y0, x1, y1) = (c.x(0.0), c.y(h), c.x(w), c.y(0.0));
    let _ = writeln!(
        c.svg,
        r##"<rect x="0" y="0" width="100%" height="100%" fill="#ffffff"/>"##
    );
    let mid = c.x(field.scrimmage);
    let _ = writeln!(
        c.svg,
        r##"<rect x="{x0}" y="{y0}" width="{}" height="{}" fill="#fbe9e7"/>"##,
        mid - x0,
        y1 - y0
    );
    let _ = writeln!(
        c.svg,
        r##"<rect x="{mid}" y="{y0}" width="{}" height="{}" fill="#e3f0fb"/>"##,
        x1 - mid,
        y1 - y0
    );
    let _ = writeln!(
        c.svg,
        r##"<rect x="{x0}" y="{y0}" width="{}" height="{}" fill="none" stroke="#222" stroke-width="3"/>"##,
        x1 - x0,
        y1 - y0
    );
    let _ = writeln!(
        c.svg,
        r##"<line x1="{mid}" y1="{y0}" x2="{mid}" y2="{y1}" stroke="#444" stroke-width="2" stroke-dasharray="8 6"/>"##
    );
    for team in Team::BOTH {
        let [fx, fy] = field.flag_home[team.index()];
        let (cx, cy) = (c.x(fx), c.y(fy));
        let fill = if team == Team::Blue { BLUE[0] } else { RED[0] };
        let _ = writeln!(
            c.svg,
            r##"<circle cx="{cx}" cy="{cy}" r="{}" fill="none" stroke="#555" stroke-width="1" stroke-dasharray="3 3"/>"##,
            cfg.catch_radius * SCALE
        );
        let _ = writeln!(
            c.svg,
            r##"<circle cx="{cx}" cy="{cy}" r="{}" fill="{fill}" fill-opacity="0.12" stroke="{fill}" stroke-width="1"/>"##,
            cfg.flag_keepout * SCALE
        );
        draw_flag(c, cx, cy, fill, 1.0);
    }
}

fn draw_flag(c: &mut Canvas, x: f64, y: f64, fill: &str, size: f64) {
    let (pole, top) = (14.0 * size, 9.0 * size);
    let _ = writeln!(
        c.svg,
        r##"<g><line x1="{x}" y1="{y}" x2="{x}" y2="{}" stroke="#222" stroke-width="1.5"/><path d="M {x} {} L {} {} L {x} {} Z" fill="{fill}" stroke="#222" stroke-width="0.8"/></g>"##,
        y - pole,
        y - pole,
        x + top,
        y - pole + top / 2.0,
        y - pole + top
    );
}

fn draw_track(c: &mut Canvas, trajectory: &[Snapshot], id: PlayerId, team_size: usize) {
    let col = colour(id, team_size);
    // Split the track into runs of equal tagged-ness: tagged legs are drawn dashed.
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut tagged = false;
    let flush = |c: &mut Canvas, run: &[(f64, f64)], tagged: bool| {
        if run.len() < 2 {
            return;
        }
        let pts: Vec<String> = run.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
        let dash = if tagged {
            r#" stroke-dasharray="2 4" stroke-opacity="0.7""#
        } else {
            ""
        };
        let _ = writeln!(
            c.svg,
            r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="2"{dash} stroke-linejoin="round"/>"#,
            pts.join(" ")
        );
    };
    for s in trajectory {
        let p = &s.players[id.0];
        let pt = (c.x(p.x), c.y(p.y));
        if p.is_tagged != tagged {
            run.push(pt);
            flush(c, &run, tagged);
            run.clear();
            tagged = p.is_tagged;
        }
        run.push(pt);
    }
    flush(c, &run, tagged);
    if let (Some(first), Some(last)) = (trajectory.first(), trajectory.last()) {
        let (s, e) = (&first.players[id.0], &last.players[id.0]);
        let _ = writeln!(
            c.svg,
            r##"<circle cx="{}" cy="{}" r="4" fill="#fff" stroke="{col}" stroke-width="2"/>"##,
            c.x(s.x),
            c.y(s.y)
        );
        // End: an arrowhead along the final heading.
        let (hx, hy) = (e.heading.to_radians().sin(), e.heading.to_radians().cos());
        let (ex, ey) = (c.x(e.x), c.y(e.y));
        let (tx, ty) = (ex + 9.0 * hx, ey - 9.0 * hy);
        let (lx, ly) = (ex - 5.0 * hy, ey - 5.0 * hx);
        let (rx, ry) = (ex + 5.0 * hy, ey + 5.0 * hx);
        let _ = writeln!(
            c.svg,
            r##"<path d="M {tx:.1} {ty:.1} L {lx:.1} {ly:.1} L {rx:.1} {ry:.1} Z" fill="{col}" stroke="#222" stroke-width="0.8"/>"##
        );
    }
}

/// Grabs, tags and captures, from the changes between consecutive snapshots.
fn events(trajectory: &[Snapshot]) -> Vec<(usize, usize, EventKind)> {
    let mut out = Vec::new();
    for (t, pair) in trajectory.windows(2).enumerate() {
        let (before, after) = (&pair[0], &pair[1]);
        let captured = after.score.blue_captures + after.score.red_captures
            > before.score.blue_captures + before.score.red_captures;
        for (p, (b, a)) in before.players.iter().zip(&after.players).enumerate() {
            if a.has_flag && !b.has_flag {
                out.push((p, t + 1, EventKind::Grab));
            }
            if a.is_tagged && !b.is_tagged {
                out.push((p, t + 1, EventKind::Tagged));
            }
            if captured && b.has_flag && !a.has_flag && a.on_own_side {
                out.push((p, t + 1, EventKind::Capture));
            }
        }
    }
    out
}

fn draw_event(c: &mut Canvas, x: f64, y: f64, kind: EventKind, col: &str) {
    let (x, y) = (c.x(x), c.y(y));
    match kind {
        EventKind::Grab => draw_flag(c, x, y, "#f2c80f", 1.1),
        EventKind::Tagged => {
            let _ = writeln!(
                c.svg,
                r##"<g stroke="#111" stroke-width="3"><line x1="{}" y1="{}" x2="{}" y2="{}"/><line x1="{}" y1="{}" x2="{}" y2="{}"/></g><circle cx="{x}" cy="{y}" r="9" fill="none" stroke="{col}" stroke-width="2"/>"##,
                x - 6.0,
                y - 6.0,
                x + 6.0,
                y + 6.0,
                x - 6.0,
                y + 6.0,
                x + 6.0,
                y - 6.0
            );
        }
        EventKind::Capture => {
            let pts: Vec<String> = (0..10)
                .map(|i| {
                    let r = if i % 2 == 0 { 14.0 } else { 6.0 };
                    let a = std::f64::consts::PI * i as f64 / 5.0;
                    format!("{:.1},{:.1}", x + r * a.sin(), y - r * a.cos())
                })
                .collect();
            let _ = writeln!(
                c.svg,
                r##"<polygon points="{}" fill="#f2c80f" stroke="#111" stroke-width="1.5"/>"##,
                pts.join(" ")
            );
        }
    }
}

fn draw_footer(c: &mut Canvas, cfg: &CtfConfig, labels: &[String], caption: &str, w: f64) {
    let top = MARGIN + cfg.world_size[1] * SCALE + 24.0;
    let mut x = MARGIN;
    for (p, label) in labels.iter().enumerate() {
        let id = PlayerId(p);
        let col = colour(id, cfg.team_size);
        let side = id.team(cfg.team_size).name();
        let _ = writeln!(
            c.svg,
            r#"<line x1="{x}" y1="{top}" x2="{}" y2="{top}" stroke="{col}" stroke-width="4"/>"#,
            x + 24.0
        );
        let _ = writeln!(
            c.svg,
            r##"<text x="{}" y="{}" font-size="13" fill="#222">{side} {}: {}</text>"##,
            x + 30.0,
            top + 4.5,
            p % cfg.team_size,
            escape(label)
        );
        x += (w * SCALE) / labels.len().max(1) as f64;
    }
    let y = top + 24.0;
    let legend = "○ start   ▲ end (heading)   ⚑ grab   ✕ tagged (dashed: driving home tagged)   ★ capture   dashed circles: catch radius; shaded: keepout";
    let _ = writeln!(
        c.svg,
        r##"<text x="{MARGIN}" y="{y}" font-size="12" fill="#555">{legend}</text>"##
    );
    let _ = writeln!(
        c.svg,
        r##"<text x="{MARGIN}" y="{}" font-size="16" font-weight="bold" fill="#111">{}</text>"##,
        y + 28.0,
        escape(caption)
    );
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{play_game, FixedAgent, GameOptions, GameRng, Policy};
    use rand::SeedableRng;

    #[test]
    fn a_rendered_game_shows_its_events() {
        let cfg = CtfConfig::default();
        let mut ps: Vec<_> = [2u8, 5, 2, 2]
            .map(|i| FixedAgent::from_index(i).unwrap().policy(&cfg))
            .into();
        let mut refs: Vec<&mut dyn Policy> = ps.iter_mut().map(|p| p as &mut dyn Policy).collect();
        let opts = GameOptions {
            record_trajectory: true,
            ..GameOptions::default()
        };
        let r = play_game(&cfg, &mut refs, &mut GameRng::seed_from_u64(0), opts).unwrap();
        let t = r.trajectory.unwrap();
        let ev = events(&t);
        assert!(
            ev.iter().any(|e| e.2 == EventKind::Capture),
            "this game ends with a capture"
        );
        let labels: Vec<String> = (0..4).map(|i| format!("agent {i}")).collect();
        let svg = render_svg(&cfg, &t, &labels, "Blue wins");
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.matches("<polyline").count() >= 4);
        assert!(svg.contains("Blue wins"));
    }
}
