//! PNG plots of a run: stacked areas of BERTeam's distribution over training, like the paper's.

use std::path::Path;

use mctf::FixedAgent;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::register_font;

use crate::coevolution::{Analysis, History as CoevolutionHistory};
use crate::comparison::report::Table2;
use crate::fixed::History;
use crate::population::behaviour::AGGRESSION_THRESHOLD;
use crate::train_ppo::TrainPpoReport;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    path: String,
    message: String,
}

/// Draws a picture with `draw` at a temporary path and renames it over `path`
/// ([`berteam_io::replace_with`]): an interrupted run never leaves half a picture, and a
/// `path` that is not a regular file is refused.
fn atomically(
    path: &Path,
    draw: impl FnOnce(&Path) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    let mut failed = None;
    let io = berteam_io::replace_with(path, |tmp| {
        draw(tmp).map_err(|e| {
            let io = std::io::Error::other(e.message.clone());
            failed = Some(e);
            io
        })
    });
    match (io, failed) {
        (Ok(()), _) => Ok(()),
        (Err(_), Some(e)) => Err(e),
        (Err(e), None) => Err(PlotError {
            path: path.display().to_string(),
            message: e.to_string(),
        }),
    }
}

fn ensure_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Registering the embedded font cannot fail for a valid TTF.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

const PALETTE: [RGBColor; 11] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(200, 200, 200),
];

/// The chart every plot here uses: linear x and y ranges.
type UnitChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Labels of a [`UnitChart`].
struct Frame<'t> {
    title: &'t str,
    x_label: &'t str,
    y_label: &'t str,
    x: (f64, f64),
    y: (f64, f64),
    legend: SeriesLabelPosition,
    /// Numbered x ticks (off for category charts, which label their bars themselves).
    x_ticks: bool,
}

impl<'t> Frame<'t> {
    /// x from 0 to `x_max` (at least 1), y from 0 to 1.
    fn unit(title: &'t str, x_label: &'t str, y_label: &'t str, x_max: f64) -> Self {
        Self {
            title,
            x_label,
            y_label,
            x: (0.0, x_max.max(1.0)),
            y: (0.0, 1.0),
            legend: SeriesLabelPosition::UpperRight,
            x_ticks: true,
        }
    }
}

/// Draws a PNG at `path`: the frame (caption, axes, grid), whatever `series` draws into it,
/// then the legend.
fn unit_chart(
    path: &Path,
    frame: Frame<'_>,
    series: impl FnOnce(&mut UnitChart<'_, '_>) -> Result<(), String>,
) -> Result<(), PlotError> {
    ensure_font();
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    // Enough decimals for ticks about a tenth of the range apart.
    let decimals = (1.0 - (frame.x.1 - frame.x.0).log10().floor()).clamp(0.0, 6.0) as usize;
    atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1100, 620)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(frame.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(frame.x.0..frame.x.1, frame.y.0..frame.y.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_labels(if frame.x_ticks { 10 } else { 0 })
            .x_desc(frame.x_label)
            .x_label_formatter(&|v| format!("{v:.decimals$}"))
            .y_desc(frame.y_label)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        series(&mut chart).map_err(|e| err(&e))?;
        legend(&mut chart, frame.legend, 14).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))
    })
}

/// Draws a chart's legend at `position`, in the project's style, labels `size` points high.
fn legend<'a, 'b: 'a>(
    chart: &mut UnitChart<'a, 'b>,
    position: SeriesLabelPosition,
    size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", size))
        .draw()
        .map_err(|e| e.to_string())
}

/// A stacked-area chart: `series[i][t]` over `x[t]`, labelled `labels[i]`.
fn stacked(
    path: &Path,
    title: &str,
    x_label: &str,
    x: &[f64],
    series: &[Vec<f64>],
    labels: &[String],
) -> Result<(), PlotError> {
    let frame = Frame::unit(
        title,
        x_label,
        "probability",
        x.last().copied().unwrap_or(1.0),
    );
    unit_chart(path, frame, |chart| {
        let mut base = vec![0.0; x.len()];
        for (i, (s, label)) in series.iter().zip(labels).enumerate() {
            let top: Vec<f64> = base.iter().zip(s).map(|(b, v)| b + v).collect();
            let colour = PALETTE[i % PALETTE.len()];
            let upper = x.iter().copied().zip(top.iter().copied());
            let lower = x.iter().copied().zip(base.iter().copied()).rev();
            let polygon: Vec<(f64, f64)> = upper.chain(lower).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    polygon,
                    colour.mix(0.85).filled(),
                )))
                .map_err(|e| e.to_string())?
                .label(label.clone())
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled())
                });
            base = top;
        }
        Ok(())
    })
}

/// The unordered total distribution over training: the `top` teams at the end, plus "other".
pub fn total_distribution(
    path: &Path,
    history: &History,
    teams: &[Vec<usize>],
    top: usize,
) -> Result<(), PlotError> {
    let last = history.unordered.last().cloned().unwrap_or_default();
    let mut order: Vec<usize> = (0..last.len()).collect();
    order.sort_by(|&a, &b| last[b].total_cmp(&last[a]));
    order.truncate(top);
    let mut series: Vec<Vec<f64>> = order
        .iter()
        .map(|&i| history.unordered.iter().map(|d| d[i]).collect())
        .collect();
    let other: Vec<f64> = history
        .unordered
        .iter()
        .map(|d| 1.0 - order.iter().map(|&i| d[i]).sum::<f64>())
        .collect();
    series.push(other.into_iter().map(|v| v.max(0.0)).collect());
    let mut labels: Vec<String> = order
        .iter()
        .map(|&i| {
            let names: Vec<String> = teams[i]
                .iter()
                .map(|&a| format!("{a} {}", FixedAgent::ALL[a].label()))
                .collect();
            names.join(" + ")
        })
        .collect();
    labels.push("other".into());
    let x: Vec<f64> = history.games.iter().map(|&g| g as f64).collect();
    stacked(
        path,
        "BERTeam's distribution over unordered teams",
        "training games",
        &x,
        &series,
        &labels,
    )
}

/// The distribution of the first member placed into an empty team, per agent.
pub fn empty_team_marginal(path: &Path, history: &History) -> Result<(), PlotError> {
    let n = history.empty_marginal.first().map_or(0, Vec::len);
    let series: Vec<Vec<f64>> = (0..n)
        .map(|a| history.empty_marginal.iter().map(|m| m[a]).collect())
        .collect();
    let labels: Vec<String> = (0..n).map(|a| FixedAgent::ALL[a].to_string()).collect();
    let x: Vec<f64> = history.games.iter().map(|&g| g as f64).collect();
    stacked(
        path,
        "Empty-team marginal per agent",
        "training games",
        &x,
        &series,
        &labels,
    )
}

/// The learning curve of a `train-ppo` run: win, tie, loss and win-or-tie rates per window of
/// training games, over env steps, with the untrained and trained evaluations in the caption.
pub fn learning_curve(path: &Path, report: &TrainPpoReport) -> Result<(), PlotError> {
    let (u, t) = (&report.untrained, &report.trained);
    let title = format!(
        "PPO vs fixed team — win-or-tie {:.0}% untrained, {:.0}% trained",
        100.0 * (u.win + u.tie),
        100.0 * (t.win + t.tie)
    );
    let frame = Frame {
        legend: SeriesLabelPosition::UpperLeft,
        ..Frame::unit(
            &title,
            "env steps of training",
            "fraction of games",
            report.curve.last().map_or(1.0, |p| p.env_steps as f64),
        )
    };
    type Pick = fn(&crate::train_ppo::Outcomes) -> f64;
    let lines: [(&str, Pick, RGBColor); 4] = [
        ("win", |o| o.win, PALETTE[2]),
        ("tie", |o| o.tie, PALETTE[7]),
        ("loss", |o| o.loss, PALETTE[3]),
        ("win or tie", |o| o.win + o.tie, PALETTE[0]),
    ];
    unit_chart(path, frame, |chart| {
        for (label, pick, colour) in lines {
            let points: Vec<(f64, f64)> = report
                .curve
                .iter()
                .map(|p| (p.env_steps as f64, pick(&p.outcomes)))
                .collect();
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(3)))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
                });
        }
        Ok(())
    })
}

/// Draws `points` as filled circles of `radius`, with a legend entry.
fn scatter(
    chart: &mut UnitChart<'_, '_>,
    points: impl Iterator<Item = (f64, f64)>,
    radius: i32,
    colour: RGBColor,
    label: &str,
) -> Result<(), String> {
    let circles: Vec<_> = points
        .map(|p| Circle::new(p, radius, colour.filled()))
        .collect();
    chart
        .draw_series(circles)
        .map_err(|e| e.to_string())?
        .label(label.to_string())
        .legend(move |(x, y)| Circle::new((x + 7, y), radius, colour.filled()));
    Ok(())
}

/// Figure 2 (a): every agent's aggression against its captain Elo, coloured by cluster.
pub fn coevolution_aggression(path: &Path, a: &Analysis) -> Result<(), PlotError> {
    let elo: Vec<f64> = a.agents.iter().map(|r| r.captain_elo).collect();
    let agg: Vec<f64> = a.agents.iter().map(|r| r.aggression).collect();
    let title = format!(
        "Aggression against captain Elo, generation {}",
        a.generation
    );
    let frame = Frame {
        title: &title,
        x_label: "captain Elo",
        y_label: "aggression",
        x: padded(&elo),
        y: padded(&agg),
        legend: SeriesLabelPosition::UpperRight,
        x_ticks: true,
    };
    unit_chart(path, frame, |chart| {
        for (aggressive, label, colour) in [
            (false, "defensive", PALETTE[0]),
            (true, "aggressive", PALETTE[3]),
        ] {
            let points = a
                .agents
                .iter()
                .filter(|r| r.aggressive == aggressive)
                .map(|r| (r.captain_elo, r.aggression));
            scatter(chart, points, 5, colour, label)?;
        }
        let (x0, x1) = padded(&elo);
        chart
            .draw_series(LineSeries::new(
                [(x0, AGGRESSION_THRESHOLD), (x1, AGGRESSION_THRESHOLD)],
                BLACK.mix(0.4).stroke_width(1),
            ))
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

/// Figure 2 (b): BERTeam's mass per team type, plain and order-compensated, as bars.
pub fn coevolution_type_mass(path: &Path, a: &Analysis) -> Result<(), PlotError> {
    let title = format!(
        "BERTeam's distribution by team type, generation {}",
        a.generation
    );
    let n = a.type_names.len() as f64;
    let frame = Frame {
        x_ticks: false,
        ..Frame::unit(
            &title,
            "team type (number of aggressive members)",
            "probability",
            n,
        )
    };
    unit_chart(path, frame, |chart| {
        let labels = a.type_names.iter().enumerate().map(|(i, name)| {
            let top = a.plain.type_mass[i].max(a.compensated.type_mass[i]);
            let text = format!("{name} {:.0}%", 100.0 * a.plain.type_mass[i]);
            Text::new(
                text,
                (i as f64 + 0.25, (top + 0.06).min(0.97)),
                ("sans-serif", 18),
            )
        });
        chart.draw_series(labels).map_err(|e| e.to_string())?;
        for (j, (label, mass, colour)) in [
            ("plain", &a.plain.type_mass, PALETTE[0]),
            ("compensated", &a.compensated.type_mass, PALETTE[1]),
        ]
        .into_iter()
        .enumerate()
        {
            let bars = mass.iter().enumerate().map(|(i, &m)| {
                let x0 = i as f64 + 0.1 + 0.4 * j as f64;
                Rectangle::new([(x0, 0.0), (x0 + 0.38, m)], colour.filled())
            });
            chart
                .draw_series(bars)
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled())
                });
        }
        Ok(())
    })
}

/// Figure 2 (c): every team's BERTeam occurrence against its true Elo, with the linear fit.
pub fn coevolution_occurrence(path: &Path, a: &Analysis) -> Result<(), PlotError> {
    let elo: Vec<f64> = a.teams.iter().map(|t| t.elo).collect();
    let occ: Vec<f64> = a.teams.iter().map(|t| t.occurrence).collect();
    let title = format!(
        "Occurrence against true Elo (R² {:.2}, Spearman {:.2}), generation {}",
        a.plain.r2, a.plain.spearman, a.generation
    );
    let (x0, x1) = padded(&elo);
    let frame = Frame {
        title: &title,
        x_label: "true Elo (against the fixed teams)",
        y_label: "BERTeam occurrence",
        x: (x0, x1),
        y: (0.0, occ.iter().copied().fold(0.0, f64::max) * 1.1 + 1e-9),
        legend: SeriesLabelPosition::UpperLeft,
        x_ticks: true,
    };
    unit_chart(path, frame, |chart| {
        for (ty, name) in a.type_names.iter().enumerate() {
            let colour = PALETTE[ty % PALETTE.len()];
            let points = a
                .teams
                .iter()
                .filter(|t| t.team_type == ty)
                .map(|t| (t.elo, t.occurrence));
            scatter(chart, points, 3, colour, name)?;
        }
        let [slope, intercept] = a.plain.fit;
        chart
            .draw_series(LineSeries::new(
                [(x0, slope * x0 + intercept), (x1, slope * x1 + intercept)],
                BLACK.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("linear fit")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        Ok(())
    })
}

/// Training curves over generations, six panels: captain-Elo spread, BERTeam's mass per team
/// type (at each snapshot), mean episode return, tie rate, the PPO updates' policy entropy
/// (window means) and the probes' win rate against the fixed teams.
pub fn coevolution_training(
    path: &Path,
    h: &CoevolutionHistory,
    type_names: &[String],
) -> Result<(), PlotError> {
    ensure_font();
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    atomically(path, |tmp| {
        let root = BitMapBackend::new(tmp, (1800, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = root.split_evenly((2, 3));
        let x_max = h.generations.len().max(1) as f64;
        let line_panels = [&panels[0], &panels[2], &panels[3], &panels[4], &panels[5]];
        for (panel, (title, points)) in line_panels.into_iter().zip(training_lines(h)) {
            let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
            let (lo, hi) = padded(&ys);
            let mut chart = generation_panel(panel, title, x_max, lo..hi).map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(points, PALETTE[0].stroke_width(2)))
                .map_err(|e| err(&e))?;
        }
        let mut chart =
            generation_panel(&panels[1], "BERTeam's mass per team type", x_max, 0.0..1.0)
                .map_err(|e| err(&e))?;
        for (ty, name) in type_names.iter().enumerate() {
            let colour = PALETTE[ty % PALETTE.len()];
            let points: Vec<(f64, f64)> = h
                .snapshots
                .iter()
                .map(|s| {
                    (
                        s.generation as f64,
                        s.type_mass.get(ty).copied().unwrap_or(0.0),
                    )
                })
                .collect();
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft, 13).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))
    })
}

/// The five line panels of [`coevolution_training`], each a title and its points: window
/// means of about 1/200 of the run (at least one generation), and every probe.
fn training_lines(h: &CoevolutionHistory) -> [(&'static str, Vec<(f64, f64)>); 5] {
    let window = (h.generations.len() / 200).max(1);
    let smooth = |f: &dyn Fn(&crate::coevolution::GenerationStats) -> f64| -> Vec<(f64, f64)> {
        h.generations
            .chunks(window)
            .map(|c| {
                let x = c.last().map_or(0, |s| s.generation + 1) as f64;
                (x, c.iter().map(f).sum::<f64>() / c.len() as f64)
            })
            .collect()
    };
    let entropy_window = (h.policy_entropy.len() / 200).max(1);
    let entropy: Vec<(f64, f64)> = h
        .policy_entropy
        .chunks(entropy_window)
        .map(|c| {
            let x = c.last().map_or(0, |e| e.0 + 1) as f64;
            (x, c.iter().map(|e| e.1).sum::<f64>() / c.len() as f64)
        })
        .collect();
    let probes: Vec<(f64, f64)> = h
        .probes
        .iter()
        .map(|p| (p.generation as f64, p.win_rate()))
        .collect();
    [
        (
            "captain-Elo spread (std, classic points)",
            smooth(&|s| s.elo_spread),
        ),
        (
            "mean episode return of the PPO seats",
            smooth(&|s| s.mean_return),
        ),
        (
            "tie rate",
            smooth(&|s| s.ties as f64 / s.games.max(1) as f64),
        ),
        ("policy entropy of the PPO updates (nats)", entropy),
        ("probes: share of games won against the fixed teams", probes),
    ]
}

/// One panel of [`coevolution_training`] over generations `0..x_max`, its mesh drawn.
fn generation_panel<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    x_max: f64,
    y: std::ops::Range<f64>,
) -> Result<UnitChart<'a, 'b>, String> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..x_max, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("generation")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// Table 2: each algorithm's `A[Elo]` per seed with its bootstrap interval, and the paper's
/// value as a black bar.
pub fn table2(path: &Path, t: &Table2) -> Result<(), PlotError> {
    let title = format!("Algorithm Elo after {} generations", t.generations);
    let values: Vec<f64> = t
        .rows
        .iter()
        .flat_map(|r| {
            let paper = r.paper.map(|p| p.0);
            r.interval.iter().flatten().copied().chain(paper)
        })
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi) = padded(&values);
    let labels: Vec<String> = t.rows.iter().map(|r| r.name.clone()).collect();
    let x_label = labels.join("   |   ");
    let frame = Frame {
        x_ticks: false,
        y: (lo, hi),
        legend: SeriesLabelPosition::UpperRight,
        ..Frame::unit(
            &title,
            &x_label,
            "A[Elo] (1000 = mean fixed team)",
            t.rows.len() as f64,
        )
    };
    unit_chart(path, frame, |chart| {
        let seeds = t.seeds.len().max(1) as f64;
        for (i, r) in t.rows.iter().enumerate() {
            for (j, (&e, iv)) in r.elo.iter().zip(&r.interval).enumerate() {
                let x = i as f64 + 0.2 + 0.6 * (j as f64 + 0.5) / seeds;
                let bar =
                    PathElement::new(vec![(x, iv[0]), (x, iv[1])], PALETTE[0].stroke_width(3));
                let dot = Circle::new((x, e), 5, PALETTE[0].filled());
                chart.draw_series([bar]).map_err(|e| e.to_string())?;
                let series = chart.draw_series([dot]).map_err(|e| e.to_string())?;
                if i == 0 && j == 0 {
                    series
                        .label("this run (95 % interval)")
                        .legend(|(x, y)| Circle::new((x + 7, y), 5, PALETTE[0].filled()));
                }
            }
            if let Some((p, _, _)) = r.paper {
                let x = i as f64;
                let line =
                    PathElement::new(vec![(x + 0.15, p), (x + 0.85, p)], BLACK.stroke_width(2));
                let series = chart.draw_series([line]).map_err(|e| e.to_string())?;
                if i == 0 {
                    series.label("paper").legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2))
                    });
                }
            }
        }
        Ok(())
    })
}

/// The range of `v` with 5 % padding on both sides (a unit range around a constant).
fn padded(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad =
        ((hi - lo) * 0.05).max(0.5 * f64::EPSILON.max(1e-6) + if hi == lo { 0.5 } else { 0.0 });
    (lo - pad, hi + pad)
}
