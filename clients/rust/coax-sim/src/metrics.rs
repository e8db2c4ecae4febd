//! What a run measured: the per-step time series and the figures derived from it.
//!
//! Per vehicle class, over time (the paper's "velocity deviation" and "cumulative
//! absolute control" figures):
//!
//! ```text
//! velocity deviation   D_c(t) = mean over vehicles i of class c of |v_i(t) − v_i(0)|   (m/s)
//! cumulative control   C_c(t) = mean over i of Σ_{steps k, t_k ≤ t} |a_i,k|·dt        (m/s)
//! ```
//!
//! `v_i(0)` is the speed at the start (20 m/s for robot and human in both scenarios),
//! so D measures how far the manoeuvre pushed a driver off the speed it was cruising
//! at; a background figure is the mean over the background vehicles. `a_i,k` is the
//! acceleration applied in step k (for a vehicle that stopped inside the step, the
//! commanded one).

use serde::Serialize;

use crate::vehicle::{VehicleClass, VehicleId};
use crate::world::World;

/// Free columns a controller fills for every step (empty when it has nothing to say).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Notes {
    /// Belief entropy, nats.
    pub entropy: Option<f64>,
    /// MAP estimate of the probed parameter (its unit).
    pub map: Option<f64>,
    /// Belief-mean estimate of the probed parameter (its unit).
    pub mean: Option<f64>,
    /// Controller mode, e.g. "passive", "probe", "influence", "hold".
    pub mode: Option<String>,
}

/// One vehicle's column group in the time series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    pub id: VehicleId,
    pub class: VehicleClass,
    /// Column prefix: `robot`, `human`, `bg0`, `bg1`, … (background in listing order).
    pub label: String,
}

/// The state at one time, vehicles in [`TimeSeries::tracks`] order.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    pub notes: Notes,
    /// Front-bumper positions, m.
    pub x: Vec<f64>,
    /// Speeds, m/s.
    pub v: Vec<f64>,
    /// Accelerations applied in the step that led here, m/s² (0 at t = 0).
    pub a: Vec<f64>,
    pub lane: Vec<i32>,
}

/// Every step of a run: the initial state, then the state after each step.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeSeries {
    pub tracks: Vec<Track>,
    pub samples: Vec<Sample>,
}

impl TimeSeries {
    /// An empty series for `world`'s vehicles (record the initial state next).
    pub fn new(world: &World) -> Self {
        let mut background = 0;
        let tracks = world
            .vehicles()
            .iter()
            .map(|v| {
                let label = match v.class {
                    VehicleClass::Background => {
                        background += 1;
                        format!("bg{}", background - 1)
                    }
                    class => class.name().to_string(),
                };
                Track {
                    id: v.id,
                    class: v.class,
                    label,
                }
            })
            .collect();
        Self {
            tracks,
            samples: Vec::new(),
        }
    }

    /// Appends `world`'s current state with `notes`.
    pub fn record(&mut self, world: &World, notes: Notes) {
        let vs = world.vehicles();
        self.samples.push(Sample {
            t: world.t(),
            notes,
            x: vs.iter().map(|v| v.x).collect(),
            v: vs.iter().map(|v| v.v).collect(),
            a: vs.iter().map(|v| v.a).collect(),
            lane: vs.iter().map(|v| v.lane).collect(),
        });
    }

    /// Column index of the vehicle with this id.
    pub fn track_of(&self, id: VehicleId) -> Option<usize> {
        self.tracks.iter().position(|t| t.id == id)
    }

    /// Column index of the first vehicle of this class.
    pub fn first_of(&self, class: VehicleClass) -> Option<usize> {
        self.tracks.iter().position(|t| t.class == class)
    }

    /// Time of the last sample, s (0 when empty).
    pub fn end_time(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }
}

/// D_c(t) and C_c(t) (module docs) of one vehicle class, one value per sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassSeries {
    pub class: VehicleClass,
    /// Number of vehicles averaged over.
    pub count: usize,
    /// Time, s.
    pub t: Vec<f64>,
    /// Mean |v − v(0)|, m/s.
    pub velocity_deviation: Vec<f64>,
    /// Mean Σ|a|·dt, m/s.
    pub cumulative_control: Vec<f64>,
}

/// The per-class series of every class present, in class order (robot, human,
/// background).
pub fn class_series(series: &TimeSeries) -> Vec<ClassSeries> {
    let mut out = Vec::new();
    for class in [
        VehicleClass::Robot,
        VehicleClass::Human,
        VehicleClass::Background,
    ] {
        let members: Vec<usize> = (0..series.tracks.len())
            .filter(|&k| series.tracks[k].class == class)
            .collect();
        if members.is_empty() || series.samples.is_empty() {
            continue;
        }
        let n = members.len() as f64;
        let v0: Vec<f64> = members.iter().map(|&k| series.samples[0].v[k]).collect();
        let mut cumulative = vec![0.0; members.len()];
        let mut cs = ClassSeries {
            class,
            count: members.len(),
            t: Vec::with_capacity(series.samples.len()),
            velocity_deviation: Vec::with_capacity(series.samples.len()),
            cumulative_control: Vec::with_capacity(series.samples.len()),
        };
        let mut t_prev = series.samples[0].t;
        for (s_idx, s) in series.samples.iter().enumerate() {
            let dt = s.t - t_prev;
            t_prev = s.t;
            let mut deviation = 0.0;
            for (m, &k) in members.iter().enumerate() {
                if s_idx > 0 {
                    cumulative[m] += s.a[k].abs() * dt;
                }
                deviation += (s.v[k] - v0[m]).abs();
            }
            cs.t.push(s.t);
            cs.velocity_deviation.push(deviation / n);
            cs.cumulative_control
                .push(cumulative.iter().sum::<f64>() / n);
        }
        out.push(cs);
    }
    out
}

/// A lane change seen in the series: at sample time `t` (s) the vehicle was in `to`,
/// one sample earlier in `from`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LaneChangeSeen {
    pub t: f64,
    pub from: i32,
    pub to: i32,
}

/// Every lane change of the vehicle in column `track`.
pub fn lane_changes(series: &TimeSeries, track: usize) -> Vec<LaneChangeSeen> {
    series
        .samples
        .windows(2)
        .filter(|w| w[0].lane[track] != w[1].lane[track])
        .map(|w| LaneChangeSeen {
            t: w[1].t,
            from: w[0].lane[track],
            to: w[1].lane[track],
        })
        .collect()
}

/// Mean speed (m/s) of column `track` over the samples with t ≥ t_end − `window` (s).
pub fn mean_speed_over_last(series: &TimeSeries, track: usize, window: f64) -> Option<f64> {
    let from = series.end_time() - window - 1e-9;
    let speeds: Vec<f64> = series
        .samples
        .iter()
        .filter(|s| s.t >= from)
        .map(|s| s.v[track])
        .collect();
    (!speeds.is_empty()).then(|| speeds.iter().sum::<f64>() / speeds.len() as f64)
}

/// Speed (m/s) of column `track` just before time `t` (s): at the last sample strictly
/// earlier than `t`.
pub fn speed_before(series: &TimeSeries, track: usize, t: f64) -> Option<f64> {
    series
        .samples
        .iter()
        .take_while(|s| s.t < t - 1e-9)
        .last()
        .map(|s| s.v[track])
}

/// The paper's velocity gain, %: how much faster the vehicle in column `track` drove
/// over the last `window` s (20 in the paper) than just before `t_ref` (s):
///
/// ```text
/// gain = 100 · (mean v over [t_end − window, t_end] − v(t_ref⁻)) / v(t_ref⁻)
/// ```
pub fn velocity_gain_pct(
    series: &TimeSeries,
    track: usize,
    t_ref: f64,
    window: f64,
) -> Option<f64> {
    let before = speed_before(series, track, t_ref)?;
    let after = mean_speed_over_last(series, track, window)?;
    (before > 0.0).then(|| 100.0 * (after - before) / before)
}

/// Whether and when the human changed lanes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HumanOutcome {
    /// The human changed lanes at least once.
    pub merged: bool,
    /// Time of its first lane change, s.
    pub merge_time: Option<f64>,
    pub lane_changes: Vec<LaneChangeSeen>,
    /// Mean speed over the last 20 s, m/s.
    pub mean_speed_last_20s: Option<f64>,
    /// [`velocity_gain_pct`] with t_ref = the first lane change, window 20 s.
    pub velocity_gain_pct_since_merge: Option<f64>,
}

/// The human's [`HumanOutcome`], if the run has a human.
pub fn human_outcome(series: &TimeSeries) -> Option<HumanOutcome> {
    let k = series.first_of(VehicleClass::Human)?;
    let changes = lane_changes(series, k);
    let merge_time = changes.first().map(|c| c.t);
    Some(HumanOutcome {
        merged: merge_time.is_some(),
        merge_time,
        mean_speed_last_20s: mean_speed_over_last(series, k, 20.0),
        velocity_gain_pct_since_merge: merge_time
            .and_then(|t| velocity_gain_pct(series, k, t, 20.0)),
        lane_changes: changes,
    })
}

/// The last value of each class series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClassSummary {
    pub class: VehicleClass,
    pub count: usize,
    /// C_c at the end, m/s.
    pub cumulative_control: f64,
    /// Largest D_c over the run, m/s.
    pub max_velocity_deviation: f64,
    /// D_c at the end, m/s.
    pub final_velocity_deviation: f64,
}

/// A run in numbers, for `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    pub scenario: String,
    /// Simulated time, s.
    pub duration: f64,
    pub steps: usize,
    /// The collision that stopped the run, if one did.
    pub collision: Option<String>,
    pub classes: Vec<ClassSummary>,
    pub human: Option<HumanOutcome>,
}

impl RunSummary {
    /// Summarises `series`; `collision` is the message of the one that stopped it.
    pub fn new(scenario: &str, series: &TimeSeries, collision: Option<String>) -> Self {
        let classes = class_series(series)
            .into_iter()
            .map(|c| ClassSummary {
                class: c.class,
                count: c.count,
                cumulative_control: c.cumulative_control.last().copied().unwrap_or(0.0),
                max_velocity_deviation: c.velocity_deviation.iter().copied().fold(0.0, f64::max),
                final_velocity_deviation: c.velocity_deviation.last().copied().unwrap_or(0.0),
            })
            .collect();
        Self {
            scenario: scenario.to_string(),
            duration: series.end_time(),
            steps: series.samples.len().saturating_sub(1),
            collision,
            classes,
            human: human_outcome(series),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(vs: &[(f64, f64, f64, i32)]) -> TimeSeries {
        TimeSeries {
            tracks: vec![Track {
                id: 1,
                class: VehicleClass::Human,
                label: "human".into(),
            }],
            samples: vs
                .iter()
                .map(|&(t, v, a, lane)| Sample {
                    t,
                    notes: Notes::default(),
                    x: vec![0.0],
                    v: vec![v],
                    a: vec![a],
                    lane: vec![lane],
                })
                .collect(),
        }
    }

    #[test]
    fn cumulative_control_sums_absolute_acceleration_times_dt() {
        let s = series(&[
            (0.0, 20.0, 0.0, 0),
            (0.1, 19.9, -1.0, 0),
            (0.2, 20.1, 2.0, 0),
        ]);
        let c = &class_series(&s)[0];
        assert_eq!(c.class, VehicleClass::Human);
        assert!((c.cumulative_control[2] - 0.3).abs() < 1e-12);
        assert!((c.velocity_deviation[1] - 0.1).abs() < 1e-9);
    }

    #[test]
    fn velocity_gain_compares_the_last_window_with_the_speed_just_before() {
        let s = series(&[
            (0.0, 20.0, 0.0, 0),
            (10.0, 18.0, 0.0, 0),
            (20.0, 24.0, 0.0, 1),
            (30.0, 24.0, 0.0, 1),
        ]);
        // Before t = 20: 18 m/s; last 20 s: mean of 18, 24, 24 = 22.
        let gain = velocity_gain_pct(&s, 0, 20.0, 20.0).unwrap();
        assert!((gain - 100.0 * 4.0 / 18.0).abs() < 1e-9);
        let h = human_outcome(&s).unwrap();
        assert!(h.merged);
        assert_eq!(h.merge_time, Some(20.0));
    }
}
