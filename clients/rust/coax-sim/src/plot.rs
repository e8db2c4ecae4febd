//! SVG figures of a run, drawn with `plotters`' SVG backend (no font files needed: the
//! viewer renders the text). Every function returns the SVG document as text; write it
//! with [`crate::output::write_text`].
//!
//! - [`estimate_chart`]: the estimate of the probed parameter over time, one line per
//!   approach (active, passive), the truth dashed;
//! - [`belief_snapshots`]: the belief over the grid at every snapshot time (every
//!   10 s in the paper), one panel per time, one bar per approach and grid point;
//! - [`class_metric_chart`]: velocity deviation or cumulative absolute control over
//!   time, one panel per vehicle class, one line per approach;
//! - [`speeds_chart`]: every vehicle's speed over time, to look at a world;
//! - [`band_chart`]: means with their 95 % intervals as shaded bands, one line per
//!   policy (the study's error over time and decision quality across v0).

use plotters::coord::Shift;
use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::*;
use thiserror::Error;

use crate::metrics::{ClassSeries, TimeSeries};
use crate::vehicle::VehicleClass;

/// A figure could not be drawn.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("plot: {0}")]
pub struct PlotError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError(e.to_string())
    }
}

/// One named line: (x, y) points.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// One approach's belief snapshots: (time in s, probability per grid point).
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefRun {
    pub label: String,
    pub snapshots: Vec<(f64, Vec<f64>)>,
}

/// Which per-class series [`class_metric_chart`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClassMetric {
    /// Mean |v − v(0)|, m/s.
    VelocityDeviation,
    /// Mean Σ|a|·dt, m/s.
    CumulativeControl,
}

impl ClassMetric {
    fn axis(self) -> &'static str {
        match self {
            ClassMetric::VelocityDeviation => "velocity deviation |v − v(0)| (m/s)",
            ClassMetric::CumulativeControl => "cumulative absolute control Σ|a|·dt (m/s)",
        }
    }

    fn values(self, c: &ClassSeries) -> &[f64] {
        match self {
            ClassMetric::VelocityDeviation => &c.velocity_deviation,
            ClassMetric::CumulativeControl => &c.cumulative_control,
        }
    }
}

/// Colours of approaches/lines, in order (colour-blind-safe Tableau hues).
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

const GREY: RGBColor = RGBColor(150, 150, 150);
const FONT: &str = "sans-serif";

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A line of a panel.
struct Line {
    label: Option<String>,
    colour: RGBColor,
    width: u32,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

/// A tick label without trailing zeros: 10 not 10.0, 0.25 not 0.250.
fn tick(v: &f64) -> String {
    let text = format!("{v:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

/// Smallest and largest of `values`, widened so that the range is never empty.
fn range(values: impl Iterator<Item = f64>, pad_fraction: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    let pad = (hi - lo) * pad_fraction;
    (lo - pad, hi + pad)
}

fn draw_line_panel(
    area: &Area<'_>,
    caption: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Line],
    y_from_zero: bool,
) -> Result<(), PlotError> {
    let (x0, x1) = range(lines.iter().flat_map(|l| l.points.iter().map(|p| p.0)), 0.0);
    let (mut y0, mut y1) = range(
        lines.iter().flat_map(|l| l.points.iter().map(|p| p.1)),
        0.05,
    );
    if y_from_zero {
        y0 = y0.min(0.0);
    }
    // Head room for the legend in the upper left corner.
    if lines.iter().any(|l| l.label.is_some()) {
        y1 += 0.15 * (y1 - y0);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style((FONT, 16))
        .label_style((FONT, 13))
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let mut labelled = false;
    for line in lines {
        let style = line.colour.stroke_width(line.width);
        let drawn = if line.dashed {
            chart.draw_series(DashedLineSeries::new(
                line.points.iter().copied(),
                8,
                5,
                style,
            ))?
        } else {
            chart.draw_series(LineSeries::new(line.points.iter().copied(), style))?
        };
        if let Some(label) = &line.label {
            let (c, w, dashed) = (line.colour, line.width, line.dashed);
            drawn.label(label.as_str()).legend(move |(x, y)| {
                let end = if dashed { x + 8 } else { x + 22 };
                PathElement::new(vec![(x, y), (end, y)], c.stroke_width(w.max(2)))
            });
            labelled = true;
        }
    }
    if labelled {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

fn svg_document(
    size: (u32, u32),
    title: &str,
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<String, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE)?;
        let body = root.titled(title, (FONT, 24))?;
        draw(&body)?;
        root.present()?;
    }
    Ok(svg)
}

/// The estimate over time (module docs): `curves` are (label, [(t in s, estimate)]);
/// `truth`, if given, is drawn as a dashed black line labelled "truth".
pub fn estimate_chart(
    title: &str,
    y_label: &str,
    truth: Option<f64>,
    curves: &[Curve],
) -> Result<String, PlotError> {
    let mut lines: Vec<Line> = curves
        .iter()
        .enumerate()
        .map(|(k, c)| Line {
            label: Some(c.label.clone()),
            colour: colour(k),
            width: 2,
            dashed: false,
            points: c.points.clone(),
        })
        .collect();
    if let Some(truth) = truth {
        let (t0, t1) = range(
            curves.iter().flat_map(|c| c.points.iter().map(|p| p.0)),
            0.0,
        );
        lines.push(Line {
            label: Some(format!("truth ({truth})")),
            colour: BLACK,
            width: 2,
            dashed: true,
            points: vec![(t0, truth), (t1, truth)],
        });
    }
    svg_document((1000, 600), title, |area| {
        draw_line_panel(area, "", "time t (s)", y_label, &lines, false)
    })
}

/// Belief snapshots (module docs): `grid` are the hypothesis values (x axis, labelled
/// `x_label` with its unit), each run's snapshots are (t, probabilities over the grid);
/// panels follow the first run's snapshot times, other runs are matched by time.
pub fn belief_snapshots(
    title: &str,
    x_label: &str,
    grid: &[f64],
    truth: Option<f64>,
    runs: &[BeliefRun],
) -> Result<String, PlotError> {
    if grid.is_empty() {
        return Err(PlotError("belief_snapshots: the grid is empty".into()));
    }
    let times: Vec<f64> = runs
        .first()
        .map(|r| r.snapshots.iter().map(|s| s.0).collect())
        .unwrap_or_default();
    if times.is_empty() {
        return Err(PlotError("belief_snapshots: no snapshots".into()));
    }
    for run in runs {
        if let Some((t, b)) = run.snapshots.iter().find(|(_, b)| b.len() != grid.len()) {
            return Err(PlotError(format!(
                "belief_snapshots: {} at t = {t} has {} values for {} grid points",
                run.label,
                b.len(),
                grid.len()
            )));
        }
    }
    let cols = times.len().min(4);
    let rows = times.len().div_ceil(cols);
    let spacing = if grid.len() > 1 {
        (grid[grid.len() - 1] - grid[0]) / (grid.len() - 1) as f64
    } else {
        1.0
    };
    let p_max = runs
        .iter()
        .flat_map(|r| r.snapshots.iter().flat_map(|s| s.1.iter().copied()))
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.08;
    let size = (360 * cols as u32, 300 * rows as u32 + 50);
    svg_document(size, title, |area| {
        let panels = area.split_evenly((rows, cols));
        for (k, (panel, &t)) in panels.iter().zip(&times).enumerate() {
            let x0 = grid[0] - spacing * 0.6;
            let x1 = grid[grid.len() - 1] + spacing * 0.6;
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("t = {t:.0} s"), (FONT, 17))
                .margin(8)
                .x_label_area_size(38)
                .y_label_area_size(48)
                .build_cartesian_2d(x0..x1, 0.0..p_max)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc("probability")
                .axis_desc_style((FONT, 13))
                .label_style((FONT, 11))
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .x_labels(6)
                .y_labels(5)
                .light_line_style(RGBColor(240, 240, 240))
                .draw()?;
            let width = spacing * 0.8 / runs.len().max(1) as f64;
            for (r, run) in runs.iter().enumerate() {
                let Some((_, belief)) = run.snapshots.iter().find(|(s, _)| (s - t).abs() < 1e-6)
                else {
                    continue;
                };
                let c = colour(r);
                let drawn = chart.draw_series(grid.iter().zip(belief).map(|(&g, &p)| {
                    let left = g - spacing * 0.4 + r as f64 * width;
                    Rectangle::new([(left, 0.0), (left + width, p)], c.mix(0.85).filled())
                }))?;
                drawn.label(run.label.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled())
                });
            }
            if let Some(truth) = truth {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(truth, 0.0), (truth, p_max)],
                        6,
                        4,
                        BLACK.stroke_width(1),
                    ))?
                    .label(format!("truth ({truth})"))
                    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK));
            }
            // One legend, in the first panel.
            if k == 0 {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(GREY)
                    .label_font((FONT, 12))
                    .position(SeriesLabelPosition::UpperLeft)
                    .draw()?;
            }
        }
        Ok(())
    })
}

/// Velocity deviation or cumulative absolute control (module docs): one panel per
/// class (robot, human, background), one line per run (`(label, its class series)`).
pub fn class_metric_chart(
    title: &str,
    metric: ClassMetric,
    runs: &[(&str, &[ClassSeries])],
) -> Result<String, PlotError> {
    let classes = [
        VehicleClass::Robot,
        VehicleClass::Human,
        VehicleClass::Background,
    ];
    svg_document((1500, 500), title, |area| {
        let panels = area.split_evenly((1, classes.len()));
        for (panel, class) in panels.iter().zip(classes) {
            let mut caption = class.name().to_string();
            let lines: Vec<Line> = runs
                .iter()
                .enumerate()
                .filter_map(|(k, (label, series))| {
                    let c = series.iter().find(|c| c.class == class)?;
                    if class == VehicleClass::Background {
                        caption = format!("background (mean of {})", c.count);
                    }
                    Some(Line {
                        label: Some(label.to_string()),
                        colour: colour(k),
                        width: 2,
                        dashed: false,
                        points: c
                            .t
                            .iter()
                            .copied()
                            .zip(metric.values(c).iter().copied())
                            .collect(),
                    })
                })
                .collect();
            draw_line_panel(panel, &caption, "time t (s)", metric.axis(), &lines, true)?;
        }
        Ok(())
    })
}

/// Every vehicle's speed over time: robot and human in colour, background in grey.
pub fn speeds_chart(title: &str, series: &TimeSeries) -> Result<String, PlotError> {
    let mut lines = Vec::new();
    let mut background_labelled = false;
    for (k, track) in series.tracks.iter().enumerate() {
        let points = series.samples.iter().map(|s| (s.t, s.v[k])).collect();
        let (label, colour, width) = match track.class {
            VehicleClass::Robot => (Some("robot".to_string()), PALETTE[0], 3),
            VehicleClass::Human => (Some("human".to_string()), PALETTE[1], 3),
            VehicleClass::Background => {
                let label = (!background_labelled).then(|| "background".to_string());
                background_labelled = true;
                (label, GREY, 1)
            }
        };
        lines.push(Line {
            label,
            colour,
            width,
            dashed: false,
            points,
        });
    }
    // Draw background first so robot and human stay on top.
    lines.sort_by_key(|l| l.width);
    svg_document((1000, 600), title, |area| {
        draw_line_panel(area, "", "time t (s)", "speed v (m/s)", &lines, false)
    })
}

/// A line with an interval around each point: (x, y, [lo, hi] if known).
#[derive(Debug, Clone, PartialEq)]
pub struct BandCurve {
    pub label: String,
    pub points: Vec<(f64, f64, Option<[f64; 2]>)>,
}

/// Means with shaded 95 % bands (module docs): a line with a dot per point and the
/// band between the intervals' ends where every point of a stretch has one.
pub fn band_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[BandCurve],
) -> Result<String, PlotError> {
    let finite = |v: &f64| v.is_finite();
    let xs = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .filter(finite);
    let (x0, x1) = range(xs, 0.04);
    let ys = curves.iter().flat_map(|c| {
        c.points.iter().flat_map(|p| {
            let [lo, hi] = p.2.unwrap_or([p.1, p.1]);
            [p.1, lo, hi]
        })
    });
    let (y0, mut y1) = range(ys.filter(finite), 0.05);
    y1 += 0.15 * (y1 - y0);
    svg_document((1000, 600), title, |area| {
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 13))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (k, c) in curves.iter().enumerate() {
            let colour = colour(k);
            let pts: Vec<(f64, f64, Option<[f64; 2]>)> = c
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            let with_band: Vec<(f64, f64, f64)> = pts
                .iter()
                .filter_map(|p| p.2.map(|[lo, hi]| (p.0, lo, hi)))
                .filter(|p| p.1.is_finite() && p.2.is_finite())
                .collect();
            if with_band.len() >= 2 {
                let mut outline: Vec<(f64, f64)> = with_band.iter().map(|p| (p.0, p.1)).collect();
                outline.extend(with_band.iter().rev().map(|p| (p.0, p.2)));
                chart.draw_series(std::iter::once(Polygon::new(
                    outline,
                    colour.mix(0.15).filled(),
                )))?;
            } else {
                chart.draw_series(with_band.iter().map(|&(x, lo, hi)| {
                    PathElement::new(vec![(x, lo), (x, hi)], colour.mix(0.5).stroke_width(3))
                }))?;
            }
            let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
            chart
                .draw_series(LineSeries::new(
                    line.iter().copied(),
                    colour.stroke_width(2),
                ))?
                .label(c.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(2))
                });
            chart.draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_band_chart_has_its_labels_and_a_band() {
        let curves = vec![BandCurve {
            label: "active".into(),
            points: vec![(5.0, 2.0, Some([1.0, 3.0])), (10.0, 1.0, Some([0.5, 1.5]))],
        }];
        let svg = band_chart("Error", "time t (s)", "|MAP − truth|", &curves).unwrap();
        assert!(svg.contains("active") && svg.contains("|MAP − truth|"));
        assert!(svg.contains("<polygon"), "no band drawn");
    }

    #[test]
    fn an_estimate_chart_is_an_svg_with_title_axis_labels_and_legend() {
        let curves = vec![
            Curve {
                label: "active".into(),
                points: vec![(0.0, 18.0), (10.0, 22.0), (20.0, 24.0)],
            },
            Curve {
                label: "passive".into(),
                points: vec![(0.0, 18.0), (10.0, 19.0), (20.0, 19.9)],
            },
        ];
        let svg =
            estimate_chart("Desired velocity estimate", "v0 (m/s)", Some(25.0), &curves).unwrap();
        assert!(svg.starts_with("<svg"));
        for text in [
            "Desired velocity estimate",
            "time t (s)",
            "v0 (m/s)",
            "active",
            "passive",
            "truth (25)",
        ] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn belief_snapshots_refuse_a_belief_that_does_not_fit_the_grid() {
        let run = BeliefRun {
            label: "active".into(),
            snapshots: vec![(10.0, vec![0.5, 0.5])],
        };
        assert!(belief_snapshots("b", "v0 (m/s)", &[1.0, 2.0, 3.0], None, &[run]).is_err());
    }

    #[test]
    fn belief_snapshots_draw_one_panel_per_time() {
        let grid: Vec<f64> = (0..30).map(|i| 36.0 / 29.0 * i as f64).collect();
        let flat = vec![1.0 / 30.0; 30];
        let runs = vec![
            BeliefRun {
                label: "active".into(),
                snapshots: vec![(10.0, flat.clone()), (20.0, flat.clone())],
            },
            BeliefRun {
                label: "passive".into(),
                snapshots: vec![(10.0, flat.clone()), (20.0, flat)],
            },
        ];
        let svg = belief_snapshots("Belief", "v0 (m/s)", &grid, Some(25.0), &runs).unwrap();
        assert!(svg.contains("t = 10 s") && svg.contains("t = 20 s"));
    }
}
