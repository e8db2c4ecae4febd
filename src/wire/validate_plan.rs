//! `PlanRequest` → the planner's validated [`PlanSpec`] and start state (`docs/model.md`
//! §5, §6).

use super::ValidationErrors;
use super::{EstimateKind, Feature, Information, PlanMode, PlanRequest};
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
        let mut push = |field: &str, message: String| {
            errors.0.push(super::FieldError {
                field: field.to_string(),
                message,
            })
        };
        let bounded = |x: u64, max: usize| (1..=max as u64).contains(&x);
        if !bounded(self.horizon, limits.max_horizon) {
            push(
                "horizon",
                format!(
                    "must be in 1..={}, got {}",
                    limits.max_horizon, self.horizon
                ),
            );
        }
        if !bounded(self.hold, limits.max_hold) {
            push(
                "hold",
                format!("must be in 1..={}, got {}", limits.max_hold, self.hold),
            );
        }
        if !self.safety_weight.is_finite() {
            push("safety_weight", "must be a finite number".into());
        } else if self.safety_weight < 0.0 {
            push(
                "safety_weight",
                format!("must be ≥ 0, got {}", self.safety_weight),
            );
        } else if let Some(m) = super::ranges::out_of_range("safety_weight", self.safety_weight) {
            push("safety_weight", m);
        }
        let mode = match self.mode {
            PlanMode::Probe => {
                if self.objective.is_some() {
                    push(
                        "objective",
                        "only influence requests carry an objective".into(),
                    );
                }
                if self.estimate.is_some() {
                    push(
                        "estimate",
                        "only influence requests carry an estimate".into(),
                    );
                }
                planner::PlanMode::Probe {
                    information: match self.information.unwrap_or_default() {
                        Information::Jsd => planner::Information::Jsd,
                        Information::Entropy => planner::Information::Entropy,
                    },
                }
            }
            PlanMode::Influence => {
                if self.information.is_some() {
                    push(
                        "information",
                        "only probe requests carry an information measure".into(),
                    );
                }
                let mut terms = Vec::new();
                match &self.objective {
                    None => push(
                        "objective",
                        "an influence request needs an objective".into(),
                    ),
                    Some(o) if o.is_empty() => {
                        push("objective", "needs at least one feature".into())
                    }
                    Some(o) => {
                        for (feature, t) in o {
                            let field = format!("objective.{}", feature.name());
                            let target = format!("{field}.target");
                            if !t.target.is_finite() {
                                push(&target, "must be a finite number".into());
                            } else if let Some(m) = super::ranges::out_of_range(&target, t.target) {
                                push(&target, m);
                            }
                            if !t.weight.is_finite() {
                                push(&format!("{field}.weight"), "must be a finite number".into());
                            } else if t.weight < 0.0 {
                                push(
                                    &format!("{field}.weight"),
                                    format!("must be ≥ 0, got {}", t.weight),
                                );
                            } else if let Some(m) =
                                super::ranges::out_of_range(&format!("{field}.weight"), t.weight)
                            {
                                push(&format!("{field}.weight"), m);
                            }
                            terms.push(FeatureTerm {
                                feature: feature_of(*feature),
                                target: t.target,
                                weight: t.weight,
                            });
                        }
                    }
                }
                planner::PlanMode::Influence {
                    objective: terms,
                    estimate: match self.estimate.unwrap_or_default() {
                        EstimateKind::Map => planner::EstimateKind::Map,
                        EstimateKind::Mean => planner::EstimateKind::Mean,
                    },
                }
            }
        };
        let robot_speed = self
            .robot_speed
            .as_ref()
            .map(|band| super::validate::speed_band(&mut errors, "robot_speed", band));
        if !errors.is_empty() {
            return Err(errors);
        }
        let spec = PlanSpec {
            mode,
            horizon: self.horizon as usize,
            hold: self.hold as usize,
            solver: self.solver,
            safety_weight: self.safety_weight,
            robot_speed: robot_speed.map(|b| b.expect("checked")),
        };
        Ok((state.expect("checked"), spec))
    }
}

#[cfg(test)]
mod tests {
    use super::super::{FeatureTarget, TrafficState, VehicleRole, VehicleState};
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
