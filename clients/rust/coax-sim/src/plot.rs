//! SVG figures of a run, drawn with `plotters`' SVG backend (no font files needed: the
//! viewer renders the text). Every function returns the SVG document as text; write it
//! with [`crate::output::write_figure`], which writes a PNG beside it.
//!
//! Charts over time take each run's [`RunMarks`]: its probing phases are shaded and
//! its decision is a dashed vertical line, in the run's colour.
//!
//! - [`estimate_chart`]: the estimate of the probed parameter over time, one line per
//!   approach (active, passive), the truth dashed;
//! - [`belief_heatmap`]: the belief over time, one time × hypothesis heatmap per
//!   approach, side by side;
//! - [`class_metric_chart`]: velocity deviation or cumulative absolute control over
//!   time, one panel per vehicle class, one line per approach;
//! - [`speeds_chart`]: every vehicle's speed over time, to look at a world;
//! - [`band_chart`]: means with their 95 % intervals as shaded bands, one line per
//!   policy (the study's error over time and decision quality across v0).

use plotters::coord::types::RangedCoordf64;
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

/// What happened when in one run, for the charts over time: the spans (s) in which
/// the robot probed, and when it decided.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunMarks {
    pub label: String,
    pub probing: Vec<(f64, f64)>,
    pub decision: Option<f64>,
}

impl RunMarks {
    /// The spans of consecutive samples whose mode is `probe` (from the first such
    /// sample's time to the next sample's), and the decision time.
    pub fn new(label: &str, modes: &[(f64, Option<&str>)], decision: Option<f64>) -> Self {
        let mut probing = Vec::new();
        let mut start = None;
        for (k, &(t, mode)) in modes.iter().enumerate() {
            let probe = mode == Some("probe");
            match (probe, start) {
                (true, None) => start = Some(t),
                (false, Some(from)) => {
                    probing.push((from, t));
                    start = None;
                }
                _ => {}
            }
            if k + 1 == modes.len() {
                if let Some(from) = start {
                    probing.push((from, t));
                }
            }
        }
        Self {
            label: label.to_string(),
            probing,
            decision,
        }
    }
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
    marks: &[RunMarks],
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
    let mut labelled = draw_marks(&mut chart, marks, (y0, y1))?;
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

/// Shades each run's probing spans and draws its decision line over the y range
/// `y`; true when it added a legend entry.
fn draw_marks<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    marks: &[RunMarks],
    (y0, y1): (f64, f64),
) -> Result<bool, PlotError>
where
    DB::ErrorType: 'static,
{
    let mut labelled = false;
    for (k, m) in marks.iter().enumerate() {
        let c = colour(k);
        if !m.probing.is_empty() {
            chart
                .draw_series(
                    m.probing
                        .iter()
                        .map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], c.mix(0.12).filled())),
                )
                .map_err(|e| PlotError(e.to_string()))?
                .label(format!("{} probing", m.label))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 22, y + 5)], c.mix(0.25).filled())
                });
            labelled = true;
        }
        if let Some(t) = m.decision {
            chart
                .draw_series(DashedLineSeries::new(
                    [(t, y0), (t, y1)],
                    4,
                    4,
                    c.stroke_width(2),
                ))
                .map_err(|e| PlotError(e.to_string()))?
                .label(format!("{} decides ({t:.1} s)", m.label))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x + 11, y - 6), (x + 11, y + 6)], c.stroke_width(2))
                });
            labelled = true;
        }
    }
    Ok(labelled)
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
    marks: &[RunMarks],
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
        draw_line_panel(area, "", "time t (s)", y_label, &lines, false, marks)
    })
}

/// The belief over time (module docs): one panel per run, time on x, the grid's
/// values (`grid`, labelled `y_label`) on y, each cell's shade its probability
/// (white 0, darkest the largest of the figure, stated in the caption). Each run's
/// belief trace is (t, probabilities over the grid); a cell spans from its time to
/// the next. The truth is a dashed line, the run's probing spans a bar along the
/// top, its decision a vertical line.
pub fn belief_heatmap(
    title: &str,
    y_label: &str,
    grid: &[f64],
    truth: Option<f64>,
    runs: &[BeliefRun],
    marks: &[RunMarks],
) -> Result<String, PlotError> {
    if grid.is_empty() {
        return Err(PlotError("belief_heatmap: the grid is empty".into()));
    }
    for run in runs {
        if run.snapshots.is_empty() {
            return Err(PlotError(format!(
                "belief_heatmap: {} has no belief",
                run.label
            )));
        }
        if let Some((t, b)) = run.snapshots.iter().find(|(_, b)| b.len() != grid.len()) {
            return Err(PlotError(format!(
                "belief_heatmap: {} at t = {t} has {} values for {} grid points",
                run.label,
                b.len(),
                grid.len()
            )));
        }
    }
    // Cell edges between grid values (half a spacing beyond the ends).
    let spacing = if grid.len() > 1 {
        (grid[grid.len() - 1] - grid[0]) / (grid.len() - 1) as f64
    } else {
        1.0
    };
    let (g0, g1) = (
        grid[0] - spacing / 2.0,
        grid[grid.len() - 1] + spacing / 2.0,
    );
    // Head room above the grid for the probing bar.
    let bar = 0.04 * (g1 - g0);
    let p_max = runs
        .iter()
        .flat_map(|r| r.snapshots.iter().flat_map(|s| s.1.iter().copied()))
        .fold(0.0, f64::max)
        .max(1e-12);
    let (t0, t1) = range(
        runs.iter().flat_map(|r| r.snapshots.iter().map(|s| s.0)),
        0.0,
    );
    let shade = |p: f64| {
        // White → dark blue; the square root shows the tails of a peaked belief.
        let f = (p / p_max).clamp(0.0, 1.0).sqrt();
        let mix = |white: f64, dark: f64| (white + (dark - white) * f).round() as u8;
        RGBColor(mix(255.0, 8.0), mix(255.0, 48.0), mix(255.0, 107.0))
    };
    let width = 620 * runs.len().max(1) as u32;
    svg_document((width, 560), title, |area| {
        let panels = area.split_evenly((1, runs.len().max(1)));
        for (k, (panel, run)) in panels.iter().zip(runs).enumerate() {
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("{} (darkest: p = {})", run.label, tick(&p_max)),
                    (FONT, 17),
                )
                .margin(10)
                .x_label_area_size(42)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, g0..g1 + 2.0 * bar)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("time t (s)")
                .y_desc(y_label)
                .axis_desc_style((FONT, 15))
                .label_style((FONT, 12))
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .draw()?;
            let cells = run
                .snapshots
                .iter()
                .enumerate()
                .flat_map(|(j, (t, belief))| {
                    let next = run.snapshots.get(j + 1).map_or(t1, |s| s.0);
                    grid.iter().zip(belief).map(move |(&g, &p)| {
                        Rectangle::new(
                            [(*t, g - spacing / 2.0), (next, g + spacing / 2.0)],
                            shade(p).filled(),
                        )
                    })
                });
            chart.draw_series(cells)?;
            let c = colour(k);
            if let Some(m) = marks.get(k) {
                chart.draw_series(m.probing.iter().map(|&(a, b)| {
                    Rectangle::new([(a, g1 + 0.5 * bar), (b, g1 + 1.5 * bar)], c.filled())
                }))?;
                if let Some(t) = m.decision {
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(t, g0), (t, g1 + 2.0 * bar)],
                            6,
                            4,
                            RGBColor(230, 85, 13).stroke_width(3),
                        ))?
                        .label(format!("decision ({t:.1} s)"))
                        .legend(|(x, y)| {
                            PathElement::new(
                                vec![(x, y), (x + 16, y)],
                                RGBColor(230, 85, 13).stroke_width(3),
                            )
                        });
                }
                if !m.probing.is_empty() {
                    chart
                        .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                        .label("probing (bar at the top)")
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 4), (x + 16, y + 4)], c.filled())
                        });
                }
            }
            if let Some(truth) = truth {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(t0, truth), (t1, truth)],
                        8,
                        5,
                        RGBColor(214, 39, 40).stroke_width(2),
                    ))?
                    .label(format!("truth ({truth})"))
                    .legend(|(x, y)| {
                        PathElement::new(
                            vec![(x, y), (x + 16, y)],
                            RGBColor(214, 39, 40).stroke_width(2),
                        )
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(GREY)
                .label_font((FONT, 12))
                .position(SeriesLabelPosition::LowerRight)
                .draw()?;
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
    marks: &[RunMarks],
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
            draw_line_panel(
                panel,
                &caption,
                "time t (s)",
                metric.axis(),
                &lines,
                true,
                marks,
            )?;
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
        draw_line_panel(area, "", "time t (s)", "speed v (m/s)", &lines, false, &[])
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
        let svg = estimate_chart(
            "Desired velocity estimate",
            "v0 (m/s)",
            Some(25.0),
            &curves,
            &[],
        )
        .unwrap();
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
    fn run_marks_are_the_probe_spans_and_the_decision() {
        let modes = [
            (0.0, Some("passive")),
            (1.0, Some("probe")),
            (2.0, Some("probe")),
            (3.0, Some("passive")),
            (4.0, Some("probe")),
            (5.0, Some("probe")),
        ];
        let m = RunMarks::new("active", &modes, Some(4.5));
        assert_eq!(m.probing, vec![(1.0, 3.0), (4.0, 5.0)]);
        assert_eq!(m.decision, Some(4.5));
        assert!(
            RunMarks::new("passive", &[(0.0, Some("passive")), (1.0, None)], None)
                .probing
                .is_empty()
        );
    }

    #[test]
    fn the_charts_over_time_shade_probing_and_mark_the_decision() {
        let curves = vec![Curve {
            label: "active".into(),
            points: vec![(0.0, 18.0), (10.0, 22.0), (20.0, 24.0)],
        }];
        let marks = vec![RunMarks {
            label: "active".into(),
            probing: vec![(5.0, 10.0)],
            decision: Some(15.0),
        }];
        let plain = estimate_chart("E", "v0 (m/s)", None, &curves, &[]).unwrap();
        let marked = estimate_chart("E", "v0 (m/s)", None, &curves, &marks).unwrap();
        assert!(!plain.contains("probing") && !plain.contains("decides"));
        assert!(marked.contains("active probing") && marked.contains("active decides (15.0 s)"));
        assert!(marked.matches("<rect").count() > plain.matches("<rect").count());
    }

    #[test]
    fn a_belief_heatmap_refuses_a_belief_that_does_not_fit_the_grid() {
        let run = BeliefRun {
            label: "active".into(),
            snapshots: vec![(10.0, vec![0.5, 0.5])],
        };
        assert!(belief_heatmap("b", "v0 (m/s)", &[1.0, 2.0, 3.0], None, &[run], &[]).is_err());
    }

    #[test]
    fn a_belief_heatmap_has_one_cell_per_time_and_hypothesis_and_one_panel_per_run() {
        let grid: Vec<f64> = (0..30).map(|i| 36.0 / 29.0 * i as f64).collect();
        let flat = vec![1.0 / 30.0; 30];
        let mut peaked = vec![0.0; 30];
        peaked[20] = 1.0;
        let runs = vec![
            BeliefRun {
                label: "active".into(),
                snapshots: vec![(0.0, flat.clone()), (1.0, peaked.clone()), (2.0, peaked)],
            },
            BeliefRun {
                label: "passive".into(),
                snapshots: vec![(0.0, flat.clone()), (1.0, flat.clone()), (2.0, flat)],
            },
        ];
        let marks = vec![
            RunMarks {
                label: "active".into(),
                probing: vec![(0.5, 1.5)],
                decision: Some(1.5),
            },
            RunMarks::default(),
        ];
        let svg = belief_heatmap("Belief", "v0 (m/s)", &grid, Some(25.0), &runs, &marks).unwrap();
        assert!(svg.contains("active (darkest: p = 1)") && svg.contains("passive (darkest"));
        assert!(svg.contains("decision (1.5 s)") && svg.contains("truth (25)"));
        // 2 runs × 3 times × 30 hypotheses cells, at least.
        assert!(svg.matches("<rect").count() >= 180);
        // The certain hypothesis is the darkest shade; the flat belief a light one.
        assert!(svg.contains("#08306B"), "no darkest cell");
    }
}
