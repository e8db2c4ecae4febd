//! The study's policies: how the robot gathers information and when and from what
//! it decides. Everything else is shared.
//!
//! **Shared by every policy.** The session (one model set, [`super::session`]); the
//! robot's speed band ([`band`]: scenario 1 15–33 m/s, a highway robot's; scenario
//! 2 14–26 m/s, around its 20 m/s cruise and above the 15 m/s it opens the gap at);
//! the decision rule of the paper job ([`crate::coax_robot::Schedule`]): decide at
//! the first convergence after 30 s — the MAP unchanged for 10 s holding ≥ 0.5 of
//! the mass — and at 50 s (scenario 1) or 70 s (scenario 2) at the latest; what the
//! decision reads from the belief is the run's decision rule (`--decisions`,
//! [`crate::coax_robot::DecisionRule`]; by default the paper job's: scenario 1
//! influences iff the MAP desired speed is ≥ 23 m/s, scenario 2 opens a gap of
//! s0 + T₀.₉·20 m/s + 15 m, T₀.₉ the belief's 90th percentile); the manoeuvre itself
//! (the server's influence plans) and the IDM following after it.
//!
//! | policy | gathering (until the decision) | decides |
//! |---|---|---|
//! | `active` | 5 s hold, 5 s JSD probe plans from the server, repeated | by the rule |
//! | `passive` | holds 20 m/s | by the rule |
//! | `passive-early` | holds 20 m/s | at 30 s, the earliest the rule allows, from its belief |
//! | `excite` | ±a for 4 s each, about the cruise speed (+a for 2 s first; a = 1.5 m/s², scenario 2: 1.0, its probe range) | by the rule |
//! | `random` | each 1 s one action drawn uniformly from the session's robot grid | by the rule |
//! | `oracle` | holds 20 m/s | at 30 s, from the true parameter: the ceiling |
//! | `always` (scenario 1) | holds 20 m/s | by the rule's timing, always influences |
//!
//! Every gathering action but `active`'s is clamped into the band step by step
//! ([`SpeedBand::clamp`]), so those policies stay in it by construction; `active`'s
//! plans come from the server, which keeps them in the session's `robot.speed` (the
//! same band), and the study reports the speeds every policy reached.

use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::coax_robot::{Approach, GatherRule, SpeedBand, Variant};

use super::population::{stream, uniform, Purpose};
use super::Scenario;

/// A study policy (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Policy {
    Active,
    Passive,
    PassiveEarly,
    Excite,
    Random,
    Oracle,
    Always,
}

impl Policy {
    pub const ALL: [Policy; 7] = [
        Policy::Active,
        Policy::Passive,
        Policy::PassiveEarly,
        Policy::Excite,
        Policy::Random,
        Policy::Oracle,
        Policy::Always,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Policy::Active => "active",
            Policy::Passive => "passive",
            Policy::PassiveEarly => "passive-early",
            Policy::Excite => "excite",
            Policy::Random => "random",
            Policy::Oracle => "oracle",
            Policy::Always => "always",
        }
    }

    /// Whether its decision reads the belief (`oracle` decides from the truth,
    /// `always` always influences): only such a policy runs under each rule.
    pub fn reads_belief(self) -> bool {
        !matches!(self, Policy::Oracle | Policy::Always)
    }

    /// Whether the policy means something in `scenario` (`always` does not in
    /// scenario 2, whose robot always opens a gap).
    pub fn applies_to(self, scenario: Scenario) -> bool {
        !(self == Policy::Always && scenario == Scenario::Headway)
    }

    /// The policies of `scenario`, in order.
    pub fn all_for(scenario: Scenario) -> Vec<Policy> {
        Self::ALL
            .into_iter()
            .filter(|p| p.applies_to(scenario))
            .collect()
    }

    /// Parses `a,b,…`; an unknown or inapplicable name is an error listing the known
    /// ones.
    pub fn parse_list(text: &str, scenario: Scenario) -> Result<Vec<Policy>, String> {
        let known = || {
            Self::all_for(scenario)
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut out: Vec<Policy> = Vec::new();
        for name in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let p = Self::ALL
                .into_iter()
                .find(|p| p.name() == name)
                .filter(|p| p.applies_to(scenario))
                .ok_or_else(|| {
                    format!(
                        "unknown policy {name:?} for {} (known: {})",
                        scenario.name(),
                        known()
                    )
                })?;
            if !out.contains(&p) {
                out.push(p);
            }
        }
        if out.is_empty() {
            return Err(format!("no policies given (known: {})", known()));
        }
        out.sort();
        Ok(out)
    }
}

/// The robot's speed band in `scenario`, m/s: the paper job's session band
/// (scenario 1 15–33 m/s, scenario 2 12–28 m/s).
pub fn band(scenario: Scenario) -> SpeedBand {
    let speed = super::session::base_experiment(scenario)
        .session
        .robot
        .speed;
    SpeedBand {
        min: speed.min,
        max: speed.max.unwrap_or(f64::INFINITY),
    }
}

/// The earliest decision of the shared rule, s.
pub const EARLIEST_DECISION_S: f64 = 30.0;

/// `excite`: ±`accel` for `half_period` s each, about the speed it starts from:
/// +`accel` for the first half of a half period, then −, +, − … for whole half
/// periods, so that the speed swings ±`accel`·`half_period`/2 about its start and
/// the robot does not drift ahead. (Until 24 Dec 2026 it started a whole half
/// period of +`accel`, swinging between the start and `accel`·`half_period` above
/// it: 16 m ahead per cycle in scenario 2, which left the robot ahead of the whole
/// stream at the decision, where it opened no gap the human could reach: 0 of 20
/// merges.)
#[derive(Debug, Clone, Copy)]
pub struct Excite {
    pub accel: f64,
    pub half_period: f64,
}

impl GatherRule for Excite {
    fn accel(&mut self, t: f64, _v: f64, _dt: f64) -> f64 {
        let phase = ((t + 1e-9) / self.half_period + 0.5).floor() as i64;
        if phase % 2 == 0 {
            self.accel
        } else {
            -self.accel
        }
    }
}

/// `random`: every `hold` steps one action drawn uniformly from `actions` among
/// those that keep the speed in `band` over the stage (all of them if none does),
/// from the human's `random` stream.
pub struct RandomActions {
    pub actions: Vec<f64>,
    pub hold: u64,
    pub band: SpeedBand,
    pub rng: ChaCha8Rng,
    step: u64,
    current: f64,
}

impl RandomActions {
    pub fn new(actions: Vec<f64>, hold: u64, band: SpeedBand, rng: ChaCha8Rng) -> Self {
        Self {
            actions,
            hold: hold.max(1),
            band,
            rng,
            step: 0,
            current: 0.0,
        }
    }
}

impl GatherRule for RandomActions {
    fn accel(&mut self, _t: f64, v: f64, dt: f64) -> f64 {
        if self.step % self.hold == 0 {
            let span = self.hold as f64 * dt;
            let feasible: Vec<f64> = self
                .actions
                .iter()
                .copied()
                .filter(|a| self.band.contains(v + a * span))
                .collect();
            let pool = if feasible.is_empty() {
                &self.actions
            } else {
                &feasible
            };
            let k = (uniform(&mut self.rng, 0.0, pool.len() as f64) as usize).min(pool.len() - 1);
            self.current = pool[k];
        }
        self.step += 1;
        self.current
    }
}

/// The values of an action grid.
pub fn action_values(grid: &coax_client::wire::ActionGrid) -> Vec<f64> {
    (0..grid.count)
        .map(|k| {
            if grid.count < 2 {
                grid.min
            } else {
                grid.min + k as f64 * (grid.max - grid.min) / (grid.count - 1) as f64
            }
        })
        .collect()
}

/// What the robot of `policy` is: the paper robot's approach and its [`Variant`].
/// `truth` is the human's true value of the estimated parameter (the oracle decides
/// from it), `robot_actions` the session's robot action grid, `hold` the steps per
/// stage; `sample_at` the times the study reads the belief at.
#[allow(clippy::too_many_arguments)] // each is one fact about the run; a struct would only rename them
pub fn variant(
    policy: Policy,
    scenario: Scenario,
    truth: f64,
    robot_actions: &coax_client::wire::ActionGrid,
    hold: u64,
    seed: u64,
    human: usize,
    sample_at: &[f64],
) -> (Approach, Variant) {
    let band = band(scenario);
    let base = Variant {
        band: Some(band),
        sample_at: sample_at.to_vec(),
        ..Variant::default()
    };
    let excite_accel = match scenario {
        Scenario::Velocity => 1.5,
        Scenario::Headway => 1.0,
    };
    match policy {
        Policy::Active => (Approach::Active, Variant { band: None, ..base }),
        Policy::Passive => (Approach::Passive, base),
        Policy::PassiveEarly => (
            Approach::Passive,
            Variant {
                decide_at_s: Some(EARLIEST_DECISION_S),
                ..base
            },
        ),
        Policy::Excite => (
            Approach::Passive,
            Variant {
                gather: Some(Box::new(Excite {
                    accel: excite_accel,
                    half_period: 4.0,
                })),
                ..base
            },
        ),
        Policy::Random => (
            Approach::Passive,
            Variant {
                gather: Some(Box::new(RandomActions::new(
                    action_values(robot_actions),
                    hold,
                    band,
                    stream(seed, human, Purpose::RandomPolicy),
                ))),
                ..base
            },
        ),
        Policy::Oracle => (
            Approach::Passive,
            Variant {
                decide_at_s: Some(EARLIEST_DECISION_S),
                decide_from: Some(truth),
                ..base
            },
        ),
        Policy::Always => (
            Approach::Passive,
            Variant {
                always_influence: true,
                ..base
            },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_policy_is_an_error_listing_the_known_ones() {
        let err = Policy::parse_list("active,pasive", Scenario::Velocity).unwrap_err();
        assert!(
            err.contains("\"pasive\"") && err.contains("passive-early"),
            "{err}"
        );
        let err = Policy::parse_list("always", Scenario::Headway).unwrap_err();
        assert!(!err.contains("always,") && err.contains("oracle"), "{err}");
        assert_eq!(
            Policy::parse_list("oracle, active,active", Scenario::Velocity).unwrap(),
            vec![Policy::Active, Policy::Oracle]
        );
    }

    #[test]
    fn excite_alternates_every_half_period_about_its_start_speed() {
        let mut e = Excite {
            accel: 1.5,
            half_period: 4.0,
        };
        assert_eq!(e.accel(0.0, 20.0, 0.1), 1.5);
        assert_eq!(e.accel(1.9, 20.0, 0.1), 1.5);
        assert_eq!(e.accel(2.0, 20.0, 0.1), -1.5);
        assert_eq!(e.accel(5.9, 20.0, 0.1), -1.5);
        assert_eq!(e.accel(6.0, 20.0, 0.1), 1.5);
        // Over whole periods the speed comes back and the mean speed is the start's:
        // the robot does not drift ahead.
        let (dt, mut v, mut x) = (0.1, 20.0, 0.0);
        for k in 0..800 {
            v += e.accel(k as f64 * dt, v, dt) * dt;
            x += v * dt;
        }
        assert!((v - 20.0).abs() < 1e-9, "{v}");
        assert!((x - 20.0 * 80.0).abs() < 1.0, "{x}");
    }

    #[test]
    fn random_actions_keep_to_the_band_and_hold_for_a_stage() {
        let band = SpeedBand {
            min: 15.0,
            max: 16.0,
        };
        let mut r = RandomActions::new(
            vec![-3.0, 0.0, 2.0],
            10,
            band,
            stream(1, 0, Purpose::RandomPolicy),
        );
        let first = r.accel(0.0, 15.5, 0.1);
        assert_eq!(first, 0.0, "only 0 keeps 15.5 m/s in 15–16 for 1 s");
        for _ in 0..9 {
            assert_eq!(r.accel(0.0, 15.5, 0.1), first);
        }
    }

    #[test]
    fn the_band_clamp_keeps_a_robot_inside() {
        let band = SpeedBand {
            min: 15.0,
            max: 33.0,
        };
        assert_eq!(band.clamp(2.0, 32.95, 0.1), (33.0 - 32.95) / 0.1);
        assert_eq!(band.clamp(-3.0, 15.1, 0.1), (15.0 - 15.1) / 0.1);
        assert_eq!(band.clamp(1.0, 20.0, 0.1), 1.0);
        // Outside: back toward the band, no harder than −3 / +2.
        assert_eq!(band.clamp(1.0, 40.0, 0.1), -3.0);
        assert_eq!(band.clamp(-1.0, 10.0, 0.1), 2.0);
    }
}
