//! PNG plots of a run: stacked areas of BERTeam's distribution over training, like the paper's.

use std::path::Path;

use mctf::FixedAgent;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::register_font;

use crate::fixed::History;
use crate::train_ppo::TrainPpoReport;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    path: String,
    message: String,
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

/// The chart every plot here uses: x from 0 to `x_max`, y from 0 to 1.
type UnitChart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Labels of a [`UnitChart`].
struct Frame<'t> {
    title: &'t str,
    x_label: &'t str,
    y_label: &'t str,
    x_max: f64,
    legend: SeriesLabelPosition,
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
    let root = BitMapBackend::new(path, (1100, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(frame.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..frame.x_max.max(1.0), 0.0..1.0)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(frame.x_label)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc(frame.y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| err(&e))?;
    series(&mut chart).map_err(|e| err(&e))?;
    chart
        .configure_series_labels()
        .position(frame.legend)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))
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
    let frame = Frame {
        title,
        x_label,
        y_label: "probability",
        x_max: x.last().copied().unwrap_or(1.0),
        legend: SeriesLabelPosition::UpperRight,
    };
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
        title: &title,
        x_label: "env steps of training",
        y_label: "fraction of games",
        x_max: report.curve.last().map_or(1.0, |p| p.env_steps as f64),
        legend: SeriesLabelPosition::UpperLeft,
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
