use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::{Solver, SpeedBand, TrafficState};
use crate::planner::PlanSpec;

/// The body of `POST /v1/sessions/{id}/plan` (`docs/model.md` §5). Planning never changes
/// the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({
    "mode": "probe",
    "state": {"vehicles": [
        {"id": "robot", "role": "robot", "lane": 0, "x": 60.0, "v": 20.0},
        {"id": "human", "role": "human", "lane": 0, "x": 0.0, "v": 20.0},
        {"id": "car-1", "role": "background", "lane": 1, "x": 30.0, "v": 22.0}
    ]},
    "horizon": 3,
    "hold": 10,
    "robot_speed": {"min": 15.0, "max": 33.0}
}))]
pub struct PlanRequest {
    /// What the plan is for: learning about the human, or steering them.
    pub mode: PlanMode,
    /// The state to plan from.
    pub state: TrafficState,
    /// Number of stages K.
    #[serde(default = "default_horizon")]
    #[schema(default = default_horizon)]
    pub horizon: u64,
    /// Steps of the session's `dt` each stage's action is held for.
    #[serde(default = "default_hold")]
    #[schema(default = default_hold)]
    pub hold: u64,
    /// The search that finds the plan.
    #[serde(default)]
    pub solver: Solver,
    /// λ, the weight of the safety cost.
    #[serde(default = "default_safety_weight")]
    #[schema(default = default_safety_weight)]
    pub safety_weight: f64,
    /// Probe only: the information measure.
    #[serde(default)]
    pub information: Option<Information>,
    /// Influence only: `{feature: {target, weight}}`, each feature at most once.
    #[serde(default, deserialize_with = "unique_features")]
    pub objective: Option<BTreeMap<Feature, FeatureTarget>>,
    /// Influence only: which human the plan assumes.
    #[serde(default)]
    pub estimate: Option<EstimateKind>,
    /// This plan's robot speed band; absent: the session's `robot.speed`.
    #[serde(default)]
    pub robot_speed: Option<SpeedBand>,
}

/// An objective map that refuses a feature given twice, as the derived structs
/// refuse a duplicate field, rather than keeping the last value.
fn unique_features<'de, D>(de: D) -> Result<Option<BTreeMap<Feature, FeatureTarget>>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    struct Unique(BTreeMap<Feature, FeatureTarget>);

    impl<'de> Deserialize<'de> for Unique {
        fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
            struct Visit;
            impl<'de> serde::de::Visitor<'de> for Visit {
                type Value = Unique;

                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("a map from features to {target, weight}")
                }

                fn visit_map<A: serde::de::MapAccess<'de>>(
                    self,
                    mut map: A,
                ) -> Result<Unique, A::Error> {
                    let mut out = BTreeMap::new();
                    while let Some(feature) = map.next_key::<Feature>()? {
                        if out.contains_key(&feature) {
                            return Err(serde::de::Error::custom(format_args!(
                                "duplicate field `{}`",
                                feature.name()
                            )));
                        }
                        out.insert(feature, map.next_value()?);
                    }
                    Ok(Unique(out))
                }
            }
            de.deserialize_map(Visit)
        }
    }

    Ok(Option::<Unique>::deserialize(de)?.map(|u| u.0))
}

fn default_horizon() -> u64 {
    PlanSpec::DEFAULT_HORIZON as u64
}

fn default_hold() -> u64 {
    PlanSpec::DEFAULT_HOLD as u64
}

fn default_safety_weight() -> f64 {
    PlanSpec::DEFAULT_SAFETY_WEIGHT
}

/// The objective a plan maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlanMode {
    /// Maximise expected information about the human (the paper's eq. 7).
    Probe,
    /// Steer the human under the session's estimate (the paper's eq. 10).
    Influence,
}

/// How a probe plan measures what it would teach about the human, nats.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Information {
    /// `Σ_φ* b(φ*)·JSD(b, b_T^φ*)`, the paper's measure.
    #[default]
    Jsd,
    /// `Σ_φ* b(φ*)·(H(b) − H(b_T^φ*))`, expected entropy reduction.
    Entropy,
}

/// Which human an influence plan assumes (`docs/model.md` §5.5).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum EstimateKind {
    /// The most likely hypothesis (`estimate.map`).
    #[default]
    Map,
    /// The belief-weighted mean of each parameter (`estimate.mean`), driven by the
    /// family of the most likely hypothesis.
    Mean,
    /// The expectation over the belief's most likely hypotheses (`docs/model.md`
    /// §5.5), each rolled out with its own response: tracking reward and safety cost.
    Belief,
    /// Tracking reward in expectation as `belief`; safety cost the worst over the
    /// credible set at the session's `belief.level`.
    Robust,
}

/// An influence feature (`docs/model.md` §5.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Feature {
    /// m/s.
    RobotSpeed,
    /// m/s.
    HumanSpeed,
    /// m.
    HumanGap,
    /// m.
    RobotGap,
    /// m.
    RobotX,
    /// m/s².
    RobotAccel,
}

/// A quadratic target: the objective adds `−weight·(feature − target)²` per step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FeatureTarget {
    /// In the feature's unit.
    pub target: f64,
    /// ≥ 0.
    pub weight: f64,
}

/// A plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "actions": [
        -3.0,
        -3.0
    ],
    "action": -3.0,
    "value": 0.2027894130497937,
    "info_gain": 0.2027894130497937,
    "safety_cost": 0.0,
    "predicted": [
        {
            "vehicles": [
                {
                    "id": "robot",
                    "role": "robot",
                    "lane": 0,
                    "x": 69.62499999999999,
                    "v": 18.499999999999996,
                    "length": 5.0
                },
                {
                    "id": "human",
                    "role": "human",
                    "lane": 0,
                    "x": 10.03125,
                    "v": 20.124999999999993,
                    "length": 5.0
                }
            ]
        },
        {
            "vehicles": [
                {
                    "id": "robot",
                    "role": "robot",
                    "lane": 0,
                    "x": 78.49999999999999,
                    "v": 16.999999999999993,
                    "length": 5.0
                },
                {
                    "id": "human",
                    "role": "human",
                    "lane": 0,
                    "x": 20.124999999999993,
                    "v": 20.249999999999986,
                    "length": 5.0
                }
            ]
        }
    ],
    "stats": {
        "solver": "dp",
        "nodes": 94,
        "micros": 8819
    }
}))]
pub struct PlanResponse {
    /// The robot's action per stage, m/s².
    pub actions: Vec<f64>,
    /// `actions[0]`, the action to apply now, m/s².
    pub action: f64,
    /// The exact objective of the returned plan.
    pub value: f64,
    /// Probe only: the plan's information measure, nats.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub info_gain: Option<f64>,
    /// The plan's safety cost, m²·s (`docs/model.md` §5.2): the squared shortfalls of
    /// the watched gaps below the background's s0 + T·v, summed over the predicted
    /// steps times dt (for probe, weighted by the belief over φ*).
    pub safety_cost: f64,
    /// The state after each stage under the MAP hypothesis.
    pub predicted: Vec<TrafficState>,
    /// What finding the plan cost.
    pub stats: PlanStats,
}

/// What finding a plan cost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct PlanStats {
    /// The solver that ran.
    pub solver: Solver,
    /// Partial plans expanded.
    pub nodes: u64,
    /// Wall-clock planning time, µs.
    pub micros: u64,
}

impl PlanResponse {
    /// The response for `plan`; `start` is the request's state, whose vehicle ids
    /// (in the same order) name the vehicles of the predicted states.
    pub fn from_plan(plan: &crate::planner::Plan, start: &TrafficState) -> Self {
        let predicted = plan
            .predicted
            .iter()
            .map(|s| TrafficState {
                vehicles: s
                    .vehicles()
                    .iter()
                    .zip(&start.vehicles)
                    .map(|(v, named)| super::VehicleState {
                        id: named.id.clone(),
                        role: named.role,
                        lane: v.lane,
                        x: v.x,
                        v: v.v,
                        length: v.length,
                    })
                    .collect(),
            })
            .collect();
        Self {
            action: plan.actions[0],
            actions: plan.actions.clone(),
            value: plan.value,
            info_gain: plan.info_gain,
            safety_cost: plan.safety_cost,
            predicted,
            stats: PlanStats {
                solver: plan.solver,
                nodes: plan.nodes,
                micros: plan.micros,
            },
        }
    }
}
