//! The paper's two scenarios as data: every number of a run is a field of
//! [`ScenarioConfig`], a JSON document that `--set key=value` can change
//! ([`crate::overrides`]).
//!
//! Layout at t = 0 (x grows in the driving direction; lane 0 is the outer lane):
//!
//! ```text
//! lane 1   ◁bg11 … ◁bg6 ·····wide gap····· ◁bg5 … ◁bg0          (scenario 1)
//! lane 0               ◁human ——100 m—— ◁robot
//! ```
//!
//! **Scenario 1** (probe the desired velocity, then block the human into the faster
//! lane). Robot and human at 20 m/s in lane 0, 100 m apart (bumper to bumper); human
//! IDM v0 = 25 m/s. Lane 1 carries 12 background cars at 24 m/s. Their drivers differ
//! in time gap, T = 1.5 ± 0.25 s (uniform, seeded), and each follower (v0 = 30 m/s)
//! starts at its own equilibrium gap s_e(24; T) = 49.5 ± 7.8 m, except for one gap of
//! 180 m behind the sixth car. The car behind the wide gap and the front car lead
//! their platoons with v0 set so that they too are at equilibrium (24.3 and 24 m/s):
//! lane 1 starts in exact equilibrium, so a passive run costs the background nothing
//! and every m/s of background control the figures show is caused by the robot and
//! the human; and the wide gap stays the widest instead of being closed by a follower
//! accelerating into it. Lane 1 runs 4 m/s faster than the robot, so its gaps drift
//! forward past the human: the front of the wide gap reaches the human at ≈ 50 s (the
//! end of the paper's probing), its middle at ≈ 70 s if the robot holds 20 m/s. A
//! robot slowing to 17 m/s then makes the human brake and change into it.
//!
//! **Scenario 2** (probe the desired headway, then open a gap for the human). Same
//! start, human v0 = 20 m/s. Lane 0 ends at x = 2900 m, seen from 500 m: a robot
//! holding 20 m/s reaches the end after 140 s, and the human (≈ 19.7 m/s) starts
//! braking for it at ≈ 122 s. A run lasts 160 s. Lane 1 carries 20 background cars
//! at 18 m/s with v0 = 30 m/s and T = 0.9 s at their equilibrium gap s_e(18) =
//! 19.6 m: narrower than the human's desired headway s0 + v·T = 32 m at 20 m/s (it
//! merges only into a gap at least that long, see [`crate::lane_change`]), and wide
//! enough for the robot's 5 m + 2 × 5 m. The front car leads at v0 = 18 m/s, so the
//! stream is at equilibrium until someone disturbs it. It spans x ≈ −120…350 m at
//! t = 0 and falls back past the human at ≈ 2 m/s.
//!
//! The stream is slower than the human so that a gap the robot holds in it drifts
//! back to the human: the human merges when the gap's front is its headway ahead
//! of it and the robot is behind it, so the gap it merges into is the one the robot
//! holds (checked in `tests/scenarios.rs`). In a stream at the human's own speed
//! the human never moves along the stream: the gap it merges into reaches from the
//! lane-1 car ahead of where the robot changed lanes (≈ 110 m ahead of the human at
//! the decision) back to the robot, whatever gap the robot aims for (issue 27).

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use thiserror::Error;

use crate::idm::IdmParams;
use crate::lane_change::LaneChangeConfig;
use crate::overrides::{self, OverrideError};
use crate::road::{LaneEnd, Road};
use crate::vehicle::{Vehicle, VehicleClass, VehicleId};
use crate::world::{World, WorldError};

/// Id of the robot in a scenario world.
pub const ROBOT_ID: VehicleId = 0;
/// Id of the human in a scenario world.
pub const HUMAN_ID: VehicleId = 1;
/// Id of the first background vehicle (the front one); the rest follow in order.
pub const FIRST_BACKGROUND_ID: VehicleId = 2;

/// The robot at t = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotConfig {
    pub lane: i32,
    /// Bumper-to-bumper gap from the human's front to the robot's rear at t = 0, m
    /// (the paper's "relative headway of 100 m").
    pub headway: f64,
    /// Initial speed, m/s.
    pub v: f64,
    /// Length, m.
    pub length: f64,
    /// IDM used only when other drivers judge how hard the robot would brake behind
    /// them (MOBIL's safety test); the robot itself is driven by its controller.
    pub proxy_idm: IdmParams,
}

/// The human at t = 0 and its true driving parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HumanConfig {
    pub lane: i32,
    /// Initial front-bumper position, m.
    pub x: f64,
    /// Initial speed, m/s.
    pub v: f64,
    /// Length, m.
    pub length: f64,
    /// The ground truth the robot tries to learn (`human.v0`, `human.time_gap`, …).
    #[serde(flatten)]
    pub idm: IdmParams,
}

/// The background traffic of one lane: `count` cars front to back, the front one at
/// `front_x`, all at `speed`. Driver k has time gap T_k = `time_gap` ±
/// `time_gap_jitter` (uniform, seeded) and starts at its equilibrium gap
/// s_e(speed; T_k) behind the car ahead (or at `gap` if that is set), except behind gap
/// number `wide_gap_index` (0 = behind the front car), which is `wide_gap` long.
///
/// The two platoon leaders (the front car and the car behind the wide gap) get the
/// desired speed that makes them cruise at `speed` too, unless `head_v0` is set:
///
/// ```text
/// front car (no leader):  v0 = speed
/// behind the wide gap g:  a = 0  ⇔  v0 = speed / (1 − ((s0 + speed·T)/g)²)^(1/δ)
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackgroundConfig {
    pub lane: i32,
    pub count: usize,
    /// Front bumper of the front car, m.
    pub front_x: f64,
    /// Initial speed of every car, m/s (> 0).
    pub speed: f64,
    /// Bumper-to-bumper gap between consecutive cars, m; `null` = each follower's
    /// equilibrium gap s_e(speed; T_k) = (s0 + speed·T_k)/√(1 − (speed/v0)^δ).
    pub gap: Option<f64>,
    /// Half-width of the uniform spread of the drivers' time gaps around `time_gap`, s.
    pub time_gap_jitter: f64,
    /// Which gap is the wide one (0 = behind the front car), if any.
    pub wide_gap_index: Option<usize>,
    /// Length of the wide gap, m.
    pub wide_gap: f64,
    /// Desired speed of the platoon leaders (the front car and the car behind the wide
    /// gap), m/s; `null` = the one that keeps them at `speed` (type docs).
    pub head_v0: Option<f64>,
    /// Length of every car, m.
    pub length: f64,
    /// IDM of the drivers (`background.v0`, `background.time_gap`, …); T and, for the
    /// platoon leaders, v0 vary per driver as above.
    #[serde(flatten)]
    pub idm: IdmParams,
}

/// Everything a run needs. Presets: [`ScenarioConfig::scenario1`],
/// [`ScenarioConfig::scenario2`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioConfig {
    pub name: String,
    /// Step length, s.
    pub dt: f64,
    /// Time limit of a run, s.
    pub duration: f64,
    /// Seed of the background drivers' time-gap spread (ChaCha8).
    pub seed: u64,
    pub road: Road,
    pub robot: RobotConfig,
    pub human: HumanConfig,
    pub background: BackgroundConfig,
    pub lane_change: LaneChangeConfig,
}

/// Why a scenario could not be loaded or built.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("unknown scenario {0:?} (presets: scenario1, scenario2; or a path to a JSON file)")]
    UnknownPreset(String),
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid scenario JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("unknown key {0:?}")]
    UnknownKey(String),
    #[error(transparent)]
    Override(#[from] OverrideError),
    #[error("invalid {field}: {message}")]
    Invalid { field: String, message: String },
    #[error(transparent)]
    World(#[from] WorldError),
}

fn invalid(field: &str, message: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.to_string(),
        message: message.into(),
    }
}

/// The paper's human ([`IdmParams::PAPER`]) with desired speed `v0`.
pub fn paper_human(v0: f64) -> IdmParams {
    IdmParams {
        v0,
        ..IdmParams::default()
    }
}

impl ScenarioConfig {
    /// Scenario 1 (module docs).
    pub fn scenario1() -> Self {
        Self {
            name: "scenario1".into(),
            dt: 0.1,
            duration: 100.0,
            seed: 1,
            road: Road {
                lanes: 2,
                lane_end: None,
            },
            robot: RobotConfig {
                lane: 0,
                headway: 100.0,
                v: 20.0,
                length: 5.0,
                proxy_idm: IdmParams::default(),
            },
            human: HumanConfig {
                lane: 0,
                x: 0.0,
                v: 20.0,
                length: 5.0,
                idm: paper_human(25.0),
            },
            background: BackgroundConfig {
                lane: 1,
                count: 12,
                front_x: 130.0,
                speed: 24.0,
                gap: None,
                time_gap_jitter: 0.25,
                wide_gap_index: Some(5),
                wide_gap: 180.0,
                head_v0: None,
                length: 5.0,
                idm: IdmParams {
                    v0: 30.0,
                    ..IdmParams::default()
                },
            },
            lane_change: LaneChangeConfig::default(),
        }
    }

    /// Scenario 2 (module docs).
    pub fn scenario2() -> Self {
        let s1 = Self::scenario1();
        Self {
            name: "scenario2".into(),
            duration: 160.0,
            road: Road {
                lanes: 2,
                lane_end: Some(LaneEnd {
                    lane: 0,
                    x_end: 2900.0,
                    sight_distance: 500.0,
                }),
            },
            human: HumanConfig {
                idm: paper_human(20.0),
                ..s1.human
            },
            background: BackgroundConfig {
                lane: 1,
                count: 20,
                front_x: 350.0,
                speed: 18.0,
                gap: None,
                time_gap_jitter: 0.0,
                wide_gap_index: None,
                wide_gap: 0.0,
                head_v0: None,
                length: 5.0,
                idm: IdmParams {
                    v0: 30.0,
                    time_gap: 0.9,
                    ..IdmParams::default()
                },
            },
            ..s1
        }
    }

    /// A preset by name: `scenario1` or `scenario2`.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "scenario1" => Some(Self::scenario1()),
            "scenario2" => Some(Self::scenario2()),
            _ => None,
        }
    }

    /// Loads a preset (by name) or a JSON file (by path), applies `sets`
    /// (`key.path=value`, in order) and checks the result.
    pub fn load(source: &str, sets: &[String]) -> Result<Self, ScenarioError> {
        let base = match Self::preset(source) {
            Some(config) => config,
            None if source.ends_with(".json") || std::path::Path::new(source).exists() => {
                let text = std::fs::read_to_string(source).map_err(|e| ScenarioError::Read {
                    path: source.to_string(),
                    source: e,
                })?;
                Self::from_value(serde_json::from_str(&text)?)?
            }
            None => return Err(ScenarioError::UnknownPreset(source.to_string())),
        };
        base.with_overrides(sets)
    }

    /// This config with `sets` applied (`key.path=value`; an unknown key is an error
    /// naming it), checked.
    pub fn with_overrides(&self, sets: &[String]) -> Result<Self, ScenarioError> {
        let mut value = serde_json::to_value(self)?;
        for set in sets {
            overrides::apply(&mut value, set)?;
        }
        let config = Self::from_value(value)?;
        config.check()?;
        Ok(config)
    }

    /// Deserialises a config, refusing keys it does not know (serde's
    /// `deny_unknown_fields` does not combine with the flattened IDM fields, so the
    /// input's keys are compared with the re-serialised config's).
    pub fn from_value(value: Value) -> Result<Self, ScenarioError> {
        let config: Self = serde_json::from_value(value.clone())?;
        let known = serde_json::to_value(&config)?;
        if let Some(key) = overrides::unknown_keys(&value, &known).into_iter().next() {
            return Err(ScenarioError::UnknownKey(key));
        }
        Ok(config)
    }

    /// Refuses numbers a run cannot use; the error names the field.
    pub fn check(&self) -> Result<(), ScenarioError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid("dt", "must be > 0"));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(invalid("duration", "must be > 0"));
        }
        for (field, idm) in [
            ("human", &self.human.idm),
            ("background", &self.background.idm),
            ("robot.proxy_idm", &self.robot.proxy_idm),
        ] {
            idm.check()
                .map_err(|p| invalid(&format!("{field}.{p}"), "out of range"))?;
        }
        let bg = &self.background;
        if !(bg.speed.is_finite() && bg.speed > 0.0) {
            return Err(invalid("background.speed", "must be > 0"));
        }
        if bg.gap.is_none() && bg.idm.equilibrium_gap(bg.speed).is_none() {
            return Err(invalid(
                "background.gap",
                "needed when background.speed ≥ background.v0 (no equilibrium gap)",
            ));
        }
        if !(bg.time_gap_jitter.is_finite()
            && bg.time_gap_jitter >= 0.0
            && bg.time_gap_jitter <= bg.idm.time_gap)
        {
            return Err(invalid(
                "background.time_gap_jitter",
                "must be between 0 and background.time_gap",
            ));
        }
        if bg.gap.is_some_and(|g| !(g.is_finite() && g >= 0.0)) {
            return Err(invalid("background.gap", "must be ≥ 0"));
        }
        if let Some(k) = bg.wide_gap_index {
            let g = bg.wide_gap;
            let t_max = bg.idm.time_gap + bg.time_gap_jitter;
            if !(g.is_finite() && g > bg.idm.min_gap + bg.speed * t_max) {
                return Err(invalid(
                    "background.wide_gap",
                    format!("gap {k} must exceed s0 + speed·T for its driver to cruise behind it"),
                ));
            }
        }
        if let Some(k) = bg.wide_gap_index {
            if k + 1 >= bg.count {
                return Err(invalid(
                    "background.wide_gap_index",
                    format!(
                        "{} cars have only {} gaps",
                        bg.count,
                        bg.count.saturating_sub(1)
                    ),
                ));
            }
        }
        if bg.head_v0.is_some_and(|v0| !(v0.is_finite() && v0 > 0.0)) {
            return Err(invalid("background.head_v0", "must be > 0"));
        }
        if !(self.robot.headway.is_finite() && self.robot.headway >= 0.0) {
            return Err(invalid("robot.headway", "must be ≥ 0"));
        }
        self.lane_change
            .check()
            .map_err(|field| invalid(field, "out of range"))?;
        Ok(())
    }

    /// The background drivers front to back: each one's IDM and the gap ahead of it
    /// (`None` for the front car), m (type docs of [`BackgroundConfig`]).
    pub fn background_drivers(&self) -> Vec<(IdmParams, Option<f64>)> {
        let bg = &self.background;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        (0..bg.count)
            .map(|k| {
                // Uniform in [0, 1) from the top 53 bits.
                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                let mut idm = IdmParams {
                    time_gap: bg.idm.time_gap + bg.time_gap_jitter * (2.0 * u - 1.0),
                    ..bg.idm
                };
                let behind_wide = k > 0 && bg.wide_gap_index == Some(k - 1);
                let gap = if k == 0 {
                    None
                } else if behind_wide {
                    Some(bg.wide_gap)
                } else {
                    Some(
                        bg.gap
                            .unwrap_or_else(|| idm.equilibrium_gap(bg.speed).unwrap_or(0.0)),
                    )
                };
                if k == 0 || behind_wide {
                    idm.v0 = bg.head_v0.unwrap_or_else(|| match gap {
                        None => bg.speed,
                        Some(g) => {
                            let ratio = (idm.min_gap + bg.speed * idm.time_gap) / g;
                            bg.speed / (1.0 - ratio * ratio).powf(1.0 / idm.delta)
                        }
                    });
                }
                (idm, gap)
            })
            .collect()
    }

    /// The background gaps front to back, m.
    pub fn background_gaps(&self) -> Vec<f64> {
        self.background_drivers()
            .iter()
            .filter_map(|(_, gap)| *gap)
            .collect()
    }

    /// The vehicles at t = 0: robot (id 0), human (id 1), background front to back
    /// (ids 2, 3, …).
    pub fn vehicles(&self) -> Vec<Vehicle> {
        let h = &self.human;
        let r = &self.robot;
        let mut vehicles = vec![
            Vehicle {
                id: ROBOT_ID,
                class: VehicleClass::Robot,
                lane: r.lane,
                x: h.x + r.headway + r.length,
                v: r.v,
                a: 0.0,
                length: r.length,
                idm: r.proxy_idm,
            },
            Vehicle {
                id: HUMAN_ID,
                class: VehicleClass::Human,
                lane: h.lane,
                x: h.x,
                v: h.v,
                a: 0.0,
                length: h.length,
                idm: h.idm,
            },
        ];
        let bg = &self.background;
        let mut x = bg.front_x;
        for (k, (idm, gap)) in self.background_drivers().into_iter().enumerate() {
            if let Some(gap) = gap {
                x -= bg.length + gap;
            }
            vehicles.push(Vehicle {
                id: FIRST_BACKGROUND_ID + k as VehicleId,
                class: VehicleClass::Background,
                lane: bg.lane,
                x,
                v: bg.speed,
                a: 0.0,
                length: bg.length,
                idm,
            });
        }
        vehicles
    }

    /// The world at t = 0.
    pub fn build(&self) -> Result<World, ScenarioError> {
        self.check()?;
        Ok(World::new(
            self.road.clone(),
            self.vehicles(),
            self.dt,
            self.lane_change,
        )?)
    }

    /// Number of steps in `duration`.
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_presets_match_the_paper() {
        let s1 = ScenarioConfig::scenario1();
        let w = s1.build().unwrap();
        let robot = w.robot().unwrap();
        let human = w.human().unwrap();
        assert_eq!((robot.lane, human.lane), (0, 0));
        assert_eq!((robot.v, human.v), (20.0, 20.0));
        assert_eq!(robot.x - robot.length - human.x, 100.0);
        assert_eq!(human.idm, paper_human(25.0));
        assert_eq!(
            ScenarioConfig::scenario2()
                .build()
                .unwrap()
                .human()
                .unwrap()
                .idm
                .v0,
            20.0
        );
    }

    #[test]
    fn scenario1_has_one_clearly_widest_gap() {
        let s1 = ScenarioConfig::scenario1();
        let gaps = s1.background_gaps();
        let widest = gaps.iter().copied().fold(0.0, f64::max);
        let second = gaps
            .iter()
            .copied()
            .filter(|&g| g < widest)
            .fold(0.0, f64::max);
        assert_eq!(widest, 180.0);
        assert!(second < 60.0, "{gaps:?}");
        let w = s1.build().unwrap();
        assert_eq!(w.widest_gap(1).unwrap().length(), 180.0);
    }

    #[test]
    fn the_background_of_both_scenarios_starts_in_exact_equilibrium() {
        use crate::controller::{HoldSpeed, RobotController};
        for config in [ScenarioConfig::scenario1(), ScenarioConfig::scenario2()] {
            let mut world = config.build().unwrap();
            let mut hold = HoldSpeed::new(20.0);
            for _ in 0..100 {
                let command = hold.act(world.t(), &world);
                world.step(&command).unwrap();
            }
            for v in world.vehicles() {
                if v.class == VehicleClass::Background {
                    assert!(
                        v.a.abs() < 1e-9,
                        "{}: vehicle {} a = {}",
                        config.name,
                        v.id,
                        v.a
                    );
                    assert!((v.v - config.background.speed).abs() < 1e-9);
                }
            }
        }
        // The drivers really differ.
        let drivers = ScenarioConfig::scenario1().background_drivers();
        let t: Vec<f64> = drivers.iter().map(|(idm, _)| idm.time_gap).collect();
        assert!(
            t.iter().any(|&t| t < 1.4) && t.iter().any(|&t| t > 1.6),
            "{t:?}"
        );
    }

    #[test]
    fn scenario2_gaps_are_too_narrow_for_the_human_and_wide_enough_for_the_robot() {
        let s2 = ScenarioConfig::scenario2();
        let human = &s2.human.idm;
        let headway = human.min_gap + 20.0 * human.time_gap;
        for g in s2.background_gaps() {
            assert!(g < headway, "gap {g} ≥ {headway}");
            assert!(g >= 5.0 + 2.0 * s2.lane_change.robot_min_gap);
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_gaps_and_another_seed_others() {
        let s1 = ScenarioConfig::scenario1();
        assert_eq!(s1.background_gaps(), s1.background_gaps());
        let other = ScenarioConfig {
            seed: 2,
            ..s1.clone()
        };
        assert_ne!(s1.background_gaps(), other.background_gaps());
    }

    #[test]
    fn set_overrides_a_nested_field() {
        let sets = vec![
            "human.v0=27".to_string(),
            "background.count=8".to_string(),
            "lane_change.mobil.politeness=0.1".to_string(),
            "road.lane_end={\"lane\": 0, \"x_end\": 900, \"sight_distance\": 300}".to_string(),
            "lane_change.model=scripted".to_string(),
        ];
        let c = ScenarioConfig::scenario1().with_overrides(&sets).unwrap();
        assert_eq!(c.human.idm.v0, 27.0);
        assert_eq!(c.background.count, 8);
        assert_eq!(c.lane_change.mobil.politeness, 0.1);
        assert_eq!(c.road.lane_end.unwrap().x_end, 900.0);
        assert_eq!(
            c.lane_change.model,
            crate::lane_change::LaneChangeModelKind::Scripted
        );
        assert_eq!(c.build().unwrap().vehicles().len(), 2 + 8);
    }

    #[test]
    fn set_rejects_an_unknown_key_and_names_it() {
        let err = ScenarioConfig::scenario1()
            .with_overrides(&["human.desired_speed=27".to_string()])
            .unwrap_err();
        assert!(err.to_string().contains("human.desired_speed"), "{err}");
        let err = ScenarioConfig::scenario1()
            .with_overrides(&["backgrund.count=3".to_string()])
            .unwrap_err();
        assert!(err.to_string().contains("backgrund"), "{err}");
    }

    #[test]
    fn a_json_file_with_an_unknown_key_is_refused() {
        let mut value = serde_json::to_value(ScenarioConfig::scenario2()).unwrap();
        value["human"]["v00"] = serde_json::json!(3.0);
        let err = ScenarioConfig::from_value(value).unwrap_err();
        assert!(err.to_string().contains("human.v00"), "{err}");
    }

    #[test]
    fn a_config_survives_a_json_round_trip() {
        for c in [ScenarioConfig::scenario1(), ScenarioConfig::scenario2()] {
            let back = ScenarioConfig::from_value(serde_json::to_value(&c).unwrap()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn an_impossible_value_is_refused_with_its_field() {
        let err = ScenarioConfig::scenario1()
            .with_overrides(&["background.wide_gap_index=11".to_string()])
            .unwrap_err();
        assert!(
            err.to_string().contains("background.wide_gap_index"),
            "{err}"
        );
        let err = ScenarioConfig::scenario1()
            .with_overrides(&["human.b=0".to_string()])
            .unwrap_err();
        assert!(err.to_string().contains("human.b"), "{err}");
    }
}
