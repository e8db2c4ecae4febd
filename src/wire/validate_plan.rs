//! `PlanRequest` → the planner's validated [`PlanSpec`] and start state (`docs/model.md`
//! §5, §6).

use super::checker::Checker;
use super::validate::speed_band;
use super::ValidationErrors;
use super::{EstimateKind, Feature, FeatureTarget, Information, PlanMode, PlanRequest};
use crate::limits::Limits;
use crate::model;
use crate::planner::{self, FeatureTerm, PlanSpec};

impl Feature {
    /// The wire name (`human_gap`, …), as in field paths.
    pub fn name(self) -> &'static str {
        match self {
            Feature::RobotSpeed => "robot_speed",
            Feature::HumanSpeed => "human_speed",
            Feature::HumanGap => "human_gap",
            Feature::RobotGap => "robot_gap",
            Feature::RobotX => "robot_x",
            Feature::RobotAccel => "robot_accel",
        }
    }
}

fn feature_of(f: Feature) -> planner::Feature {
    match f {
        Feature::RobotSpeed => planner::Feature::RobotSpeed,
        Feature::HumanSpeed => planner::Feature::HumanSpeed,
        Feature::HumanGap => planner::Feature::HumanGap,
        Feature::RobotGap => planner::Feature::RobotGap,
        Feature::RobotX => planner::Feature::RobotX,
        Feature::RobotAccel => planner::Feature::RobotAccel,
    }
}

impl PlanRequest {
    /// The start state and the planner's request, or every invalid field:
    /// `horizon` in 1..=`limits.max_horizon`, `hold` in 1..=`limits.max_hold`,
    /// `safety_weight` finite and ≥ 0; a probe request carries no `objective` or
    /// `estimate`; an influence request carries a non-empty `objective` (each
    /// `objective.<feature>.target` finite, `.weight` finite and ≥ 0) and no
    /// `information`. Sizes that depend on the session (the work budget, the
    /// exhaustive limit) are the planner's to refuse.
    pub fn validate(&self, limits: &Limits) -> Result<(model::State, PlanSpec), ValidationErrors> {
        let mut errors = ValidationErrors::default();
        let state = match self.state.validate("state", limits) {
            Ok(s) => Some(s),
            Err(e) => {
                errors.0.extend(e.0);
                None
            }
        };
        let mut c = Checker {
            errors: &mut errors,
        };
        c.count("horizon", self.horizon, limits.max_horizon);
        c.count("hold", self.hold, limits.max_hold);
        c.weight("safety_weight", self.safety_weight);
        let mode = match self.mode {
            PlanMode::Probe => self.probe(&mut c),
            PlanMode::Influence => self.influence(&mut c),
        };
        let robot_speed = match &self.robot_speed {
            None => Some(None),
            Some(band) => speed_band(&mut c, "robot_speed", band).map(Some),
        };
        let (Some(state), Some(robot_speed)) = (state, robot_speed) else {
            return Err(errors);
        };
        errors.into_result(|| {
            let spec = PlanSpec {
                mode,
                horizon: self.horizon as usize,
                hold: self.hold as usize,
                solver: self.solver,
                safety_weight: self.safety_weight,
                robot_speed,
            };
            (state, spec)
        })
    }

    /// A probe's mode: no influence fields, the information measure (JSD by default).
    fn probe(&self, c: &mut Checker) -> planner::PlanMode {
        if self.objective.is_some() {
            c.errors
                .push("objective", "only influence requests carry an objective");
        }
        if self.estimate.is_some() {
            c.errors
                .push("estimate", "only influence requests carry an estimate");
        }
        planner::PlanMode::Probe {
            information: match self.information.unwrap_or_default() {
                Information::Jsd => planner::Information::Jsd,
                Information::Entropy => planner::Information::Entropy,
            },
        }
    }

    /// An influence's mode: no information measure, a non-empty objective, the
    /// estimate acted on (MAP by default).
    fn influence(&self, c: &mut Checker) -> planner::PlanMode {
        if self.information.is_some() {
            c.errors.push(
                "information",
                "only probe requests carry an information measure",
            );
        }
        let objective = match &self.objective {
            None => {
                c.errors
                    .push("objective", "an influence request needs an objective");
                Vec::new()
            }
            Some(o) if o.is_empty() => {
                c.errors.push("objective", "needs at least one feature");
                Vec::new()
            }
            Some(o) => o.iter().map(|(f, t)| objective_term(c, *f, t)).collect(),
        };
        planner::PlanMode::Influence {
            objective,
            estimate: match self.estimate.unwrap_or_default() {
                EstimateKind::Map => planner::EstimateKind::Map,
                EstimateKind::Mean => planner::EstimateKind::Mean,
                EstimateKind::Belief => planner::EstimateKind::Belief,
                EstimateKind::Robust => planner::EstimateKind::Robust,
            },
        }
    }
}

/// `objective.<feature>`: its target finite, its weight finite and ≥ 0, each within
/// its range.
fn objective_term(c: &mut Checker, feature: Feature, t: &FeatureTarget) -> FeatureTerm {
    let field = format!("objective.{}", feature.name());
    c.finite(&format!("{field}.target"), t.target);
    c.weight(&format!("{field}.weight"), t.weight);
    FeatureTerm {
        feature: feature_of(feature),
        target: t.target,
        weight: t.weight,
    }
}

#[cfg(test)]
mod tests {
    use super::super::{TrafficState, VehicleRole, VehicleState};
    use super::*;

    fn vehicle(id: &str, role: VehicleRole, x: f64) -> VehicleState {
        VehicleState {
            id: id.into(),
            role,
            lane: 0,
            x,
            v: 20.0,
            length: 5.0,
        }
    }

    fn request(mode: PlanMode) -> PlanRequest {
        PlanRequest {
            mode,
            state: TrafficState {
                vehicles: vec![
                    vehicle("av", VehicleRole::Robot, 50.0),
                    vehicle("h", VehicleRole::Human, 0.0),
                ],
            },
            horizon: 5,
            hold: 10,
            solver: crate::planner::Solver::Dp,
            safety_weight: 1.0,
            information: None,
            objective: None,
            estimate: None,
            robot_speed: None,
        }
    }

    fn fields(e: &ValidationErrors) -> Vec<&str> {
        e.0.iter().map(|f| f.field.as_str()).collect()
    }

    #[test]
    fn a_default_probe_request_validates_to_jsd() {
        let (_, spec) = request(PlanMode::Probe)
            .validate(&Limits::default())
            .unwrap();
        assert_eq!(
            spec.mode,
            planner::PlanMode::Probe {
                information: planner::Information::Jsd
            }
        );
        assert_eq!((spec.horizon, spec.hold), (5, 10));
    }

    #[test]
    fn a_probe_request_must_not_carry_influence_fields_and_sizes_are_bounded() {
        let mut r = request(PlanMode::Probe);
        r.objective = Some(Default::default());
        r.estimate = Some(EstimateKind::Mean);
        r.horizon = 0;
        r.hold = 1000;
        r.safety_weight = -1.0;
        let e = r.validate(&Limits::default()).unwrap_err();
        assert_eq!(
            fields(&e),
            ["horizon", "hold", "safety_weight", "objective", "estimate"]
        );
    }

    #[test]
    fn an_influence_request_needs_a_valid_objective_and_no_information() {
        let mut r = request(PlanMode::Influence);
        r.information = Some(Information::Jsd);
        let e = r.validate(&Limits::default()).unwrap_err();
        assert_eq!(fields(&e), ["information", "objective"]);

        let mut r = request(PlanMode::Influence);
        r.objective = Some(
            [(
                Feature::HumanGap,
                FeatureTarget {
                    target: 40.0,
                    weight: -2.0,
                },
            )]
            .into(),
        );
        let e = r.validate(&Limits::default()).unwrap_err();
        assert_eq!(fields(&e), ["objective.human_gap.weight"]);

        let mut r = request(PlanMode::Influence);
        r.objective = Some(
            [(
                Feature::RobotSpeed,
                FeatureTarget {
                    target: 17.0,
                    weight: 1.0,
                },
            )]
            .into(),
        );
        let (_, spec) = r.validate(&Limits::default()).unwrap();
        assert!(
            matches!(spec.mode, planner::PlanMode::Influence { ref objective, .. } if objective.len() == 1)
        );
    }

    #[test]
    fn an_invalid_state_is_reported_under_state() {
        let mut r = request(PlanMode::Probe);
        r.state.vehicles[0].role = VehicleRole::Human;
        let e = r.validate(&Limits::default()).unwrap_err();
        assert_eq!(fields(&e), ["state.vehicles"]);
    }
}
