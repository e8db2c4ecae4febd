//! The study's humans: one seeded draw per human index, and its action noise.
//!
//! Every random number of a study comes from a ChaCha8 stream derived from the study
//! seed and the human's index alone:
//!
//! ```text
//! stream(seed, i, purpose) = ChaCha8(seed_from_u64(seed)), stream number 4·i + purpose
//! purpose 0: the human's parameters    purpose 1: its action noise
//! purpose 2: the `random` policy's actions
//! ```
//!
//! so human i is the same person with the same noise whatever the population size,
//! the policies or the order the runs are scheduled in — every policy meets it with
//! the same draw and the same noise (the paired design).
//!
//! **Distributions** (uniform draws, in this order from stream 0):
//!
//! | scenario | v0 (m/s) | T (s) | a (m/s²) | b (m/s²) | start headway (m) | τ (s) |
//! |---|---|---|---|---|---|---|
//! | velocity | U(20, 32) | U(1, 2) | U(0.6, 1.2) | U(1.2, 2.0) | U(60, 140) | U(0.3, 1.0) |
//! | headway | 20 (fixed) | U(1, 2.5) | U(0.6, 1.2) | U(1.2, 2.0) | 100 (fixed) | U(0.3, 1.0) |
//!
//! v0 straddles scenario 1's 23 m/s cutoff. Scenario 2 keeps v0 = 20 and the 100 m
//! start, which its layout is built around (`crate::scenario`): a faster human would
//! overtake the robot, a different start would move the lane end relative to the
//! decision. τ, the reaction delay, is drawn last, so that adding it left every
//! earlier draw as it was.
//!
//! **Populations** ([`Kind`]): every kind makes the same draws, so human i of one
//! kind is human i of another but for what the kind changes (paired across kinds too).
//!
//! - `drawn` (the default): IDM drivers with every draw above. The nuisance
//!   parameters — T, a and b in scenario 1, a and b in scenario 2 — are drawn, while
//!   the robot's model assumes the paper's fixed T = 1.5 s, a = 0.73 m/s²,
//!   b = 1.67 m/s² unless the study estimates them (`--estimate`): the mismatch
//!   factors. τ is unused.
//! - `matched`: IDM drivers whose nuisance parameters are the model's fixed values
//!   (T = 1.5 s, a = 0.73, b = 1.67); only the estimated parameter (and the start
//!   headway) vary: the model is right.
//! - `wrong-family`: drivers that are neither `features` nor `idm`
//!   ([`crate::delayed_driver`]): a constant-acceleration approach to v0 at a (the
//!   `a` draw) on a free road, easing in over the last τ_v = 2 s of speed error,
//!   never braking harder than b (the `b` draw) toward v0; a linear follower at time
//!   gap T (the `T` draw) and standstill gap s0 = 2 m,
//!   `u = k_g·(g − s0 − T·v) + k_v·(v_l − v)` with k_g = 0.1 s⁻², k_v = 0.6 s⁻¹; the
//!   lesser of the two, clamped to [−9, a] m/s²; everything computed from what the
//!   driver saw τ ago (the `τ` draw, in whole steps). Its lane changes are the
//!   world's (MOBIL weighing IDM accelerations with the drawn v0, T, a, b). The
//!   truth of the estimated parameter is its v0 (scenario 1) or T (scenario 2).
//!
//! **Action noise.** Step k adds ε_k ~ N(0, σ²) to what the human applies (default
//! σ = 0.1 m/s², [`crate::world::World::set_human_noise`]); ε comes from stream 1
//! by Box–Muller. The robot's model has rationality β = 1, i.e. for the `idm`
//! model `p(u) ∝ exp(−β·(u − a_φ)²)`, a Gaussian of standard deviation
//! `1/√(2β)` ≈ 0.71 m/s²: it expects the human to be noisier than it is (σ = 0.1),
//! and wider than the human action grid's spacing (0.25 m/s²), so that neither the
//! noise nor the grid makes the likelihood of the truth vanish.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::Serialize;

use super::Scenario;
use crate::delayed_driver::DelayedDriver;
use crate::idm::IdmParams;

/// What a stream is used for (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    Draw = 0,
    Noise = 1,
    RandomPolicy = 2,
}

/// The ChaCha8 stream of `purpose` for human `index` of a study seeded `seed`.
pub fn stream(seed: u64, index: usize, purpose: Purpose) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(4 * index as u64 + purpose as u64);
    rng
}

/// Uniform in [0, 1) from the top 53 bits of one draw.
pub fn unit(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// Uniform in [lo, hi).
pub fn uniform(rng: &mut impl RngCore, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit(rng)
}

/// `n` independent N(0, σ²) values by Box–Muller: from u1 ∈ (0, 1], u2 ∈ [0, 1),
/// `√(−2 ln u1)·(cos 2πu2, sin 2πu2)` are two standard normals.
pub fn gaussians(rng: &mut impl RngCore, n: usize, sigma: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(n + 1);
    while out.len() < n {
        let u1 = 1.0 - unit(rng);
        let u2 = unit(rng);
        let r = (-2.0 * u1.ln()).sqrt();
        let phase = std::f64::consts::TAU * u2;
        out.push(sigma * r * phase.cos());
        out.push(sigma * r * phase.sin());
    }
    out.truncate(n);
    out
}

/// What kind of drivers a population holds (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    Drawn,
    Matched,
    WrongFamily,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Drawn, Kind::Matched, Kind::WrongFamily];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Drawn => "drawn",
            Kind::Matched => "matched",
            Kind::WrongFamily => "wrong-family",
        }
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == text)
            .ok_or_else(|| {
                format!("unknown population {text:?} (known: drawn, matched, wrong-family)")
            })
    }
}

/// The fixed T, a and b the robot's `idm` model assumes (the paper's, as the study
/// session keeps them): what a `matched` human has.
pub const ASSUMED: (f64, f64, f64) = (1.5, 0.73, 1.67);

/// One human of the population: its draw (recorded in `study.json`) and its noise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Human {
    /// The study seed it was drawn from.
    pub seed: u64,
    pub index: usize,
    /// `idm` or `delayed` (a `wrong-family` driver, [`crate::delayed_driver`]).
    pub driver: &'static str,
    /// Desired speed v0, m/s.
    pub v0: f64,
    /// Desired time gap T, s.
    pub time_gap: f64,
    /// Maximum acceleration a, m/s².
    pub a_max: f64,
    /// Comfortable deceleration b, m/s².
    pub b: f64,
    /// Bumper-to-bumper gap to the robot at t = 0, m.
    pub start_headway: f64,
    /// The `delayed` driver's reaction delay τ, s (none for `idm` drivers).
    pub reaction_delay_s: Option<f64>,
    /// σ of the action noise, m/s².
    pub noise_sigma: f64,
    /// ε_k per step, m/s² (not written: it is re-derived from the seed).
    #[serde(skip)]
    pub noise: Vec<f64>,
}

impl Human {
    /// The `delayed` driver's law (none for an `idm` driver): this human's v0, T, a
    /// and b, the world's s0 and b_max (`idm`), at the world's step `dt`.
    pub fn delayed_driver(&self, idm: &IdmParams, dt: f64) -> Option<DelayedDriver> {
        self.reaction_delay_s.map(|delay| {
            DelayedDriver::new(
                self.v0,
                self.time_gap,
                idm.min_gap,
                self.a_max,
                self.b,
                idm.b_max,
                delay,
                dt,
            )
        })
    }
}

/// Human `index` of a `kind` population of the study seeded `seed` (module docs);
/// `steps` noise values.
pub fn draw(
    kind: Kind,
    scenario: Scenario,
    seed: u64,
    index: usize,
    steps: usize,
    sigma: f64,
) -> Human {
    let mut rng = stream(seed, index, Purpose::Draw);
    let (v0, time_gap) = match scenario {
        Scenario::Velocity => {
            let v0 = uniform(&mut rng, 20.0, 32.0);
            (v0, uniform(&mut rng, 1.0, 2.0))
        }
        Scenario::Headway => (20.0, uniform(&mut rng, 1.0, 2.5)),
    };
    let a_max = uniform(&mut rng, 0.6, 1.2);
    let b = uniform(&mut rng, 1.2, 2.0);
    let start_headway = match scenario {
        Scenario::Velocity => uniform(&mut rng, 60.0, 140.0),
        Scenario::Headway => 100.0,
    };
    let reaction_delay = uniform(&mut rng, 0.3, 1.0);
    let (time_gap, a_max, b) = match (kind, scenario) {
        (Kind::Matched, Scenario::Velocity) => ASSUMED,
        (Kind::Matched, Scenario::Headway) => (time_gap, ASSUMED.1, ASSUMED.2),
        _ => (time_gap, a_max, b),
    };
    let noise = if sigma > 0.0 {
        gaussians(&mut stream(seed, index, Purpose::Noise), steps, sigma)
    } else {
        Vec::new()
    };
    let delayed = kind == Kind::WrongFamily;
    Human {
        seed,
        index,
        driver: if delayed { "delayed" } else { "idm" },
        v0,
        time_gap,
        a_max,
        b,
        start_headway,
        reaction_delay_s: delayed.then_some(reaction_delay),
        noise_sigma: sigma,
        noise,
    }
}

impl Human {
    /// The true value of an estimated parameter, by its wire name; none for one the
    /// human has no value of (`rationality`: it is not a Boltzmann driver).
    pub fn truth(&self, parameter: &str) -> Option<f64> {
        match parameter {
            "desired_velocity" => Some(self.v0),
            "time_gap" => Some(self.time_gap),
            "a_max" => Some(self.a_max),
            "b" => Some(self.b),
            _ => None,
        }
    }
}

/// Humans 0..n of a `kind` population.
pub fn population(
    kind: Kind,
    scenario: Scenario,
    seed: u64,
    n: usize,
    steps: usize,
    sigma: f64,
) -> Vec<Human> {
    (0..n)
        .map(|i| draw(kind, scenario, seed, i, steps, sigma))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_human_does_not_depend_on_the_population_size() {
        let small = population(Kind::Drawn, Scenario::Velocity, 7, 3, 100, 0.1);
        let large = population(Kind::Drawn, Scenario::Velocity, 7, 10, 100, 0.1);
        assert_eq!(small[..], large[..3]);
        assert_ne!(small[0], small[1]);
        assert_ne!(
            draw(Kind::Drawn, Scenario::Velocity, 8, 0, 100, 0.1),
            small[0]
        );
    }

    #[test]
    fn draws_stay_in_their_ranges() {
        for h in population(Kind::Drawn, Scenario::Velocity, 1, 200, 0, 0.0) {
            assert!((20.0..32.0).contains(&h.v0));
            assert!((1.0..2.0).contains(&h.time_gap));
            assert!((0.6..1.2).contains(&h.a_max) && (1.2..2.0).contains(&h.b));
            assert!((60.0..140.0).contains(&h.start_headway));
        }
        for h in population(Kind::Drawn, Scenario::Headway, 1, 200, 0, 0.0) {
            assert_eq!((h.v0, h.start_headway), (20.0, 100.0));
            assert!((1.0..2.5).contains(&h.time_gap));
        }
    }

    #[test]
    fn the_kinds_share_every_draw_but_what_they_change() {
        for scenario in [Scenario::Velocity, Scenario::Headway] {
            let drawn = population(Kind::Drawn, scenario, 5, 20, 10, 0.1);
            let matched = population(Kind::Matched, scenario, 5, 20, 10, 0.1);
            let wrong = population(Kind::WrongFamily, scenario, 5, 20, 10, 0.1);
            for ((d, m), w) in drawn.iter().zip(&matched).zip(&wrong) {
                assert_eq!(
                    (d.v0, d.start_headway, &d.noise),
                    (m.v0, m.start_headway, &m.noise)
                );
                assert_eq!((m.a_max, m.b), (ASSUMED.1, ASSUMED.2));
                let t = if scenario == Scenario::Velocity {
                    ASSUMED.0
                } else {
                    d.time_gap
                };
                assert_eq!(m.time_gap, t);
                assert_eq!(
                    (d.v0, d.time_gap, d.a_max, d.b, &d.noise),
                    (w.v0, w.time_gap, w.a_max, w.b, &w.noise)
                );
                assert_eq!((d.driver, w.driver), ("idm", "delayed"));
                let tau = w.reaction_delay_s.unwrap();
                assert!((0.3..1.0).contains(&tau) && d.reaction_delay_s.is_none());
            }
        }
    }

    #[test]
    fn the_noise_has_the_stated_spread() {
        let e = gaussians(&mut stream(3, 0, Purpose::Noise), 20_000, 0.1);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let var = e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (e.len() - 1) as f64;
        assert!(mean.abs() < 0.003, "mean {mean}");
        assert!((var.sqrt() - 0.1).abs() < 0.003, "sd {}", var.sqrt());
    }
}
