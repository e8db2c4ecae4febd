//! What the observed actions' residuals say (`docs/model.md` §4.5–4.6): how much
//! evidence one more observation is worth (consecutive residuals of one driver are
//! correlated), and whether the model fits the recent ones.
//!
//! The residual of an observation is its normal score `z = Φ⁻¹(PIT)`, the PIT of the
//! observed action under the belief's one-step-ahead predictive
//! ([`super::predictive`]). Under the model the z are independent standard normals.

use std::collections::VecDeque;

use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

/// How the update counts the evidence of an observation (`belief.evidence`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EvidenceCounting {
    /// Each log-likelihood is multiplied by η = min(1, 1/τ̂), τ̂ the residuals'
    /// integrated autocorrelation time: n correlated residuals carry the information
    /// of n·η independent ones. The default: measured by the study, it covers the
    /// truth more often than `Independent` in every population tried
    /// (`docs/model.md` §4.6).
    #[default]
    Tempered,
    /// Every observation counts fully: the paper's recursion.
    Independent,
}

/// The model-fit test's settings (`belief.fit_window`, `belief.fit_alarm`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Residuals in the window, ≥ [`FitSettings::MIN_OBSERVATIONS`].
    pub window: usize,
    /// The alarm's p-value threshold, in (0, 1).
    pub alarm: f64,
}

impl FitSettings {
    /// 50 residuals (5 s at the default dt) and an alarm at p < 0.01.
    pub const DEFAULT: Self = Self {
        window: 50,
        alarm: 0.01,
    };
    /// Residuals needed before the test gives a p-value.
    pub const MIN_OBSERVATIONS: usize = 10;
    /// The largest window a session may ask for.
    pub const MAX_WINDOW: usize = 10_000;
}

impl Default for FitSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Residuals per batch of the overlapping batch means: 20 observations, 2 s at the
/// default dt. τ̂ cannot much exceed it (a batch's (Σz)²/B is at most its Σz²), so
/// η ≳ 1/20: tempering widens a belief by at most about √20 ≈ 4.5.
pub const BATCH: usize = 20;
/// The prior: as if one batch's worth of this many of the model's own residuals
/// (independent, unit variance) had been seen. It is in the units of the model's
/// noise, so residuals the model explains (|z| ≪ 1, as a deterministic driver the
/// model fits gives) move τ̂ little however correlated they are, while residuals it
/// does not explain (|z| ≳ 1 and persistent: a wrong model) take τ̂ to their own
/// within a few dozen observations.
pub const PRIOR_RESIDUALS: f64 = 10.0;
/// PITs are clipped to [1e-6, 1 − 1e-6] before Φ⁻¹, so that an action outside every
/// hypothesis's support has |z| = 4.75, not ∞.
pub const PIT_CLIP: f64 = 1e-6;

/// The residual state of a session.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Evidence {
    /// `Σ_t (z_{t−B+1} + … + z_t)²/B` over every t ≥ B: the overlapping batches'
    /// squared sums.
    pub batch_squares: f64,
    /// `Σ_t (z_{t−B+1}² + … + z_t²)/B` over the same batches.
    pub batch_spread: f64,
    /// The most recent residuals, oldest first: the fit window's, and at least
    /// [`BATCH`].
    pub window: VecDeque<f64>,
    /// Observed human actions outside the human action grid's cells, all told.
    pub out_of_grid: u64,
}

/// The fit test's result over the window (`docs/model.md` §4.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Residuals in the window.
    pub observations: usize,
    /// The p-value, once the window holds [`FitSettings::MIN_OBSERVATIONS`].
    pub p_value: Option<f64>,
    /// `p_value < alarm`.
    pub flagged: bool,
}

impl Evidence {
    /// The normal score of a PIT value.
    pub fn normal_score(pit: f64) -> f64 {
        Normal::standard().inverse_cdf(pit.clamp(PIT_CLIP, 1.0 - PIT_CLIP))
    }

    /// The residuals' integrated autocorrelation time τ̂ (n residuals carry the
    /// information of n/τ̂ independent ones), by overlapping batch means with the
    /// prior of [`PRIOR_RESIDUALS`] unit residuals:
    ///
    /// ```text
    /// τ̂ = (Σ_t (Σ_batch z)²/B + n₀) / (Σ_t Σ_batch z²/B + n₀)
    /// ```
    ///
    /// Independent residuals give each batch a squared sum of the mean of its squares
    /// (τ̂ ≈ 1); residuals with a persistent part, up to B times it. Before the first
    /// batch τ̂ = 1.
    pub fn autocorrelation_time(&self) -> f64 {
        (self.batch_squares + PRIOR_RESIDUALS) / (self.batch_spread + PRIOR_RESIDUALS)
    }

    /// η = min(1, 1/τ̂) when tempered, 1 when independent.
    pub fn weight(&self, counting: EvidenceCounting) -> f64 {
        match counting {
            EvidenceCounting::Independent => 1.0,
            EvidenceCounting::Tempered => (1.0 / self.autocorrelation_time()).min(1.0),
        }
    }

    /// The lag-1 correlation of an AR(1) series with the same τ̂ (τ = (1 + ρ)/(1 − ρ)),
    /// in [0, 1): what `estimate.evidence.correlation` reports.
    pub fn correlation(&self) -> f64 {
        let tau = self.autocorrelation_time().max(1.0);
        (tau - 1.0) / (tau + 1.0)
    }

    /// Adds the residual `z` of the observation just made; the window keeps the last
    /// max(`window`, [`BATCH`]) residuals.
    pub fn record(&mut self, z: f64, window: usize) {
        self.window.push_back(z);
        while self.window.len() > window.max(BATCH) {
            self.window.pop_front();
        }
        if self.window.len() >= BATCH {
            let batch = || self.window.iter().rev().take(BATCH);
            let sum: f64 = batch().sum();
            let squares: f64 = batch().map(|z| z * z).sum();
            self.batch_squares += sum * sum / BATCH as f64;
            self.batch_spread += squares / BATCH as f64;
        }
    }

    /// The fit test over the window's n residuals: under the model Σz² ~ χ²_n and
    /// Σz/√n ~ N(0, 1), so
    ///
    /// ```text
    /// p = min(1, 2·min(P(χ²_n ≥ Σz²), 2·(1 − Φ(|Σz|/√n))))
    /// ```
    ///
    /// (Bonferroni over the two: a spread the model does not expect, or a bias, each
    /// flag it, and P(p < α) ≤ α under the model).
    pub fn fit(&self, settings: &FitSettings) -> Fit {
        let recent = || self.window.iter().rev().take(settings.window);
        let n = recent().count();
        if n < FitSettings::MIN_OBSERVATIONS {
            return Fit {
                observations: n,
                p_value: None,
                flagged: false,
            };
        }
        let squares: f64 = recent().map(|z| z * z).sum();
        let sum: f64 = recent().sum();
        let spread = ChiSquared::new(n as f64)
            .map(|c| c.sf(squares))
            .unwrap_or(1.0);
        let bias = 2.0 * Normal::standard().sf(sum.abs() / (n as f64).sqrt());
        let p = (2.0 * spread.min(bias)).min(1.0);
        Fit {
            observations: n,
            p_value: Some(p),
            flagged: p < settings.alarm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recorded(z: &dyn Fn(usize) -> f64, n: usize) -> Evidence {
        let mut e = Evidence::default();
        for t in 0..n {
            e.record(z(t), FitSettings::DEFAULT.window);
        }
        e
    }

    #[test]
    fn white_residuals_are_counted_fully_and_a_steady_bias_at_one_batchs_worth() {
        // A deterministic sequence with no correlation at any lag: +1, +1, −1, −1, …
        let white = recorded(&|t| if (t / 2) % 2 == 0 { 1.0 } else { -1.0 }, 400);
        assert_eq!(white.weight(EvidenceCounting::Tempered), 1.0);
        // A wrong model: a steady bias of 1.5 σ. Each batch is worth one residual.
        let biased = recorded(&|_| 1.5, 400);
        let eta = biased.weight(EvidenceCounting::Tempered);
        assert!((eta - 1.0 / BATCH as f64).abs() < 0.01, "{eta}");
        assert_eq!(biased.weight(EvidenceCounting::Independent), 1.0);
        assert!(biased.correlation() > 0.85);
    }

    #[test]
    fn residuals_the_model_explains_count_more_than_residuals_it_does_not() {
        // 10 s at 10 Hz of the same persistent shape, at 0.05 σ and at 1 σ.
        let explained = recorded(&|_| 0.05, 100).weight(EvidenceCounting::Tempered);
        let unexplained = recorded(&|_| 1.0, 100).weight(EvidenceCounting::Tempered);
        assert!(
            explained > 0.5 && unexplained < 0.1,
            "{explained} {unexplained}"
        );
    }

    #[test]
    fn the_fit_test_reads_only_its_window() {
        let mut e = recorded(&|_| 3.0, 30);
        for _ in 0..10 {
            e.record(0.0, 10);
        }
        let fit = e.fit(&FitSettings {
            window: 10,
            alarm: 0.01,
        });
        assert_eq!(fit.observations, 10);
        assert!(!fit.flagged);
    }

    #[test]
    fn the_fit_test_flags_a_bias_and_an_excess_spread_but_not_small_residuals() {
        let s = FitSettings::DEFAULT;
        let run = |z: &dyn Fn(usize) -> f64| {
            let mut e = Evidence::default();
            for t in 0..50 {
                e.record(z(t), s.window);
            }
            e.fit(&s)
        };
        assert!(run(&|_| 0.8).flagged, "a steady bias of 0.8 σ");
        assert!(
            run(&|t| if t % 2 == 0 { 2.5 } else { -2.5 }).flagged,
            "too wide"
        );
        let quiet = run(&|t| if t % 2 == 0 { 0.3 } else { -0.3 });
        assert!(!quiet.flagged && quiet.p_value.unwrap() > 0.5);
        let mut short = Evidence::default();
        short.record(4.0, 50);
        assert_eq!(short.fit(&s).p_value, None);
    }
}
