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
//! | scenario | v0 (m/s) | T (s) | a (m/s²) | b (m/s²) | start headway (m) |
//! |---|---|---|---|---|---|
//! | velocity | U(20, 32) | U(1, 2) | U(0.6, 1.2) | U(1.2, 2.0) | U(60, 140) |
//! | headway | 20 (fixed) | U(1, 2.5) | U(0.6, 1.2) | U(1.2, 2.0) | 100 (fixed) |
//!
//! v0 straddles scenario 1's 23 m/s cutoff; T, a and b are what the robot's model
//! does not estimate (it assumes the paper's 1.5 s, 0.73 and 1.67): the mismatch
//! factors. Scenario 2 keeps v0 = 20 and the 100 m start, which its layout is built
//! around (`crate::scenario`): a faster human would overtake the robot, a different
//! start would move the lane end relative to the decision.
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

/// One human of the population: its draw (recorded in `study.json`) and its noise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Human {
    pub index: usize,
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
    /// σ of the action noise, m/s².
    pub noise_sigma: f64,
    /// ε_k per step, m/s² (not written: it is re-derived from the seed).
    #[serde(skip)]
    pub noise: Vec<f64>,
}

/// Human `index` of the study seeded `seed` (module docs); `steps` noise values.
pub fn draw(scenario: Scenario, seed: u64, index: usize, steps: usize, sigma: f64) -> Human {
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
    let noise = if sigma > 0.0 {
        gaussians(&mut stream(seed, index, Purpose::Noise), steps, sigma)
    } else {
        Vec::new()
    };
    Human {
        index,
        v0,
        time_gap,
        a_max,
        b,
        start_headway,
        noise_sigma: sigma,
        noise,
    }
}

/// Humans 0..n.
pub fn population(scenario: Scenario, seed: u64, n: usize, steps: usize, sigma: f64) -> Vec<Human> {
    (0..n)
        .map(|i| draw(scenario, seed, i, steps, sigma))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_human_does_not_depend_on_the_population_size() {
        let small = population(Scenario::Velocity, 7, 3, 100, 0.1);
        let large = population(Scenario::Velocity, 7, 10, 100, 0.1);
        assert_eq!(small[..], large[..3]);
        assert_ne!(small[0], small[1]);
        assert_ne!(draw(Scenario::Velocity, 8, 0, 100, 0.1), small[0]);
    }

    #[test]
    fn draws_stay_in_their_ranges() {
        for h in population(Scenario::Velocity, 1, 200, 0, 0.0) {
            assert!((20.0..32.0).contains(&h.v0));
            assert!((1.0..2.0).contains(&h.time_gap));
            assert!((0.6..1.2).contains(&h.a_max) && (1.2..2.0).contains(&h.b));
            assert!((60.0..140.0).contains(&h.start_headway));
        }
        for h in population(Scenario::Headway, 1, 200, 0, 0.0) {
            assert_eq!((h.v0, h.start_headway), (20.0, 100.0));
            assert!((1.0..2.5).contains(&h.time_gap));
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
