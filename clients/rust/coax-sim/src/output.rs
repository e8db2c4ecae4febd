//! Files a run writes: the per-step trajectory CSV, the per-class metrics CSV and JSON
//! documents.
//!
//! `trajectory.csv` columns: `t` (s), `mode`, `entropy` (nats), `map`, `mean` (empty
//! where the controller had nothing to say), then for every vehicle `<label>_x` (m),
//! `<label>_v` (m/s), `<label>_a` (m/s²), `<label>_lane`, labels `robot`, `human`,
//! `bg0`, `bg1`, …
//!
//! Figures ([`write_figure`]) are written twice: `NAME.svg` and `NAME.png` beside it.
//!
//! `metrics.csv` columns: `t` (s), then for every class present
//! `<class>_velocity_deviation` (m/s) and `<class>_cumulative_control` (m/s), as
//! defined in [`crate::metrics`].

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use serde::Serialize;

use crate::metrics::{ClassSeries, TimeSeries};

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

fn text_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The trajectory CSV as text (module docs).
pub fn trajectory_csv(series: &TimeSeries) -> String {
    let mut out = String::from("t,mode,entropy,map,mean");
    for track in &series.tracks {
        let l = &track.label;
        let _ = write!(out, ",{l}_x,{l}_v,{l}_a,{l}_lane");
    }
    out.push('\n');
    for s in &series.samples {
        let n = &s.notes;
        let _ = write!(
            out,
            "{},{},{},{},{}",
            s.t,
            text_cell(n.mode.as_deref().unwrap_or("")),
            opt(n.entropy),
            opt(n.map),
            opt(n.mean)
        );
        for k in 0..series.tracks.len() {
            let _ = write!(out, ",{},{},{},{}", s.x[k], s.v[k], s.a[k], s.lane[k]);
        }
        out.push('\n');
    }
    out
}

/// The per-class metrics CSV as text (module docs). Every series must share the same
/// time column (they do when they come from one [`crate::metrics::class_series`]).
pub fn metrics_csv(classes: &[ClassSeries]) -> String {
    let mut out = String::from("t");
    for c in classes {
        let name = c.class.name();
        let _ = write!(out, ",{name}_velocity_deviation,{name}_cumulative_control");
    }
    out.push('\n');
    let rows = classes.first().map_or(0, |c| c.t.len());
    for k in 0..rows {
        let _ = write!(out, "{}", classes[0].t[k]);
        for c in classes {
            let _ = write!(
                out,
                ",{},{}",
                c.velocity_deviation[k], c.cumulative_control[k]
            );
        }
        out.push('\n');
    }
    out
}

/// Writes `text` to `path`, creating its directory.
pub fn write_text(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir)?;
    }
    fs::write(path, text)
}

/// Writes the SVG document `svg` to `path` (`….svg`) and its rendering beside it
/// (`….png`, [`crate::png`]).
pub fn write_figure(path: &Path, svg: &str) -> std::io::Result<()> {
    write_text(path, svg)?;
    let png = crate::png::svg_to_png(svg).map_err(std::io::Error::other)?;
    fs::write(path.with_extension("png"), png)
}

/// Writes `value` as pretty JSON to `path`.
pub fn write_json(path: &Path, value: &impl Serialize) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    write_text(path, &(text + "\n"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{HoldSpeed, RobotController};
    use crate::metrics::{class_series, Notes};
    use crate::scenario::ScenarioConfig;

    #[test]
    fn the_trajectory_csv_has_one_row_per_sample_and_four_columns_per_vehicle() {
        let mut world = ScenarioConfig::scenario1().build().unwrap();
        let mut series = TimeSeries::new(&world);
        series.record(&world, Notes::default());
        let mut hold = HoldSpeed::new(20.0);
        let cmd = hold.act(0.0, &world);
        world.step(&cmd).unwrap();
        series.record(
            &world,
            Notes {
                entropy: Some(3.4),
                mode: Some("probe, 1".into()),
                ..Notes::default()
            },
        );
        let csv = trajectory_csv(&series);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        let header: Vec<&str> = lines[0].split(',').collect();
        assert_eq!(header.len(), 5 + 4 * world.vehicles().len());
        assert_eq!(
            &header[5..9],
            ["robot_x", "robot_v", "robot_a", "robot_lane"]
        );
        assert!(lines[2].starts_with("0.1,\"probe, 1\",3.4,,,"));
        let metrics = metrics_csv(&class_series(&series));
        assert!(metrics.starts_with(
            "t,robot_velocity_deviation,robot_cumulative_control,human_velocity_deviation"
        ));
        assert_eq!(metrics.lines().count(), 3);
    }
}
