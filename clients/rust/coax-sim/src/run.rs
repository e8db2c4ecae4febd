//! A run: a controller drives the robot through a world for a number of steps while
//! the time series is recorded.
//!
//! ```text
//! record(s_0)
//! for k in 0..steps:  u = controller.act(t_k, world);  world.step(u);  record(s_{k+1}, controller.notes())
//! ```
//!
//! A collision ends the run early and is kept in [`Run::stop`]; the series then ends
//! with the state in which it happened.

use crate::collision::Collision;
use crate::controller::RobotController;
use crate::lane_change::{LaneChange, LaneChangeRefused};
use crate::metrics::TimeSeries;
use crate::world::{StepError, StepReport, World};

/// What a run produced.
#[derive(Debug, Clone)]
pub struct Run {
    pub series: TimeSeries,
    /// Every lane change, in order.
    pub lane_changes: Vec<LaneChange>,
    /// Robot lane changes that were asked for and refused: (time, why).
    pub refused: Vec<(f64, LaneChangeRefused)>,
    /// Why the run ended before its last step, if it did.
    pub stop: Option<StepError>,
}

impl Run {
    /// The collision that ended the run, if one did.
    pub fn collision(&self) -> Option<&Collision> {
        match &self.stop {
            Some(StepError::Collision(c) | StepError::Stopped(c)) => Some(c),
            _ => None,
        }
    }
}

/// Runs `steps` steps (module docs).
pub fn run(world: &mut World, controller: &mut dyn RobotController, steps: u64) -> Run {
    run_with(world, controller, steps, |_, _| {})
}

/// [`run`], calling `on_step(report, world)` after every successful step.
pub fn run_with(
    world: &mut World,
    controller: &mut dyn RobotController,
    steps: u64,
    mut on_step: impl FnMut(&StepReport, &World),
) -> Run {
    let mut series = TimeSeries::new(world);
    series.record(world, controller.notes());
    let mut out = Run {
        series,
        lane_changes: Vec::new(),
        refused: Vec::new(),
        stop: None,
    };
    for _ in 0..steps {
        let command = controller.act(world.t(), world);
        match world.step(&command) {
            Ok(report) => {
                out.series.record(world, controller.notes());
                out.lane_changes.extend_from_slice(&report.lane_changes);
                if let Some(Err(why)) = report.robot_lane_change {
                    out.refused.push((report.t, why));
                }
                on_step(&report, world);
            }
            Err(e) => {
                if matches!(e, StepError::Collision(_)) {
                    out.series.record(world, controller.notes());
                }
                out.stop = Some(e);
                break;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::HoldSpeed;
    use crate::scenario::ScenarioConfig;

    #[test]
    fn scenario1_with_a_robot_holding_20_m_s_runs_60_s_without_collision() {
        let config = ScenarioConfig::scenario1();
        let mut world = config.build().unwrap();
        let run = run(&mut world, &mut HoldSpeed::new(20.0), 600);
        assert!(run.stop.is_none(), "{:?}", run.stop);
        assert_eq!(run.series.samples.len(), 601);
        assert!((world.t() - 60.0).abs() < 1e-9);
        // The passive robot does not push the egocentric human out of its lane.
        let human = world.human().unwrap();
        assert_eq!(human.lane, 0);
        assert!(human.v > 19.0 && human.v < 21.0, "v = {}", human.v);
    }

    #[test]
    fn scenario2_with_a_robot_holding_20_m_s_runs_60_s_without_collision() {
        let mut world = ScenarioConfig::scenario2().build().unwrap();
        let run = run(&mut world, &mut HoldSpeed::new(20.0), 600);
        assert!(run.stop.is_none(), "{:?}", run.stop);
        assert_eq!(world.human().unwrap().lane, 0);
    }
}
