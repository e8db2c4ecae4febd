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
    /// Each log-likelihood is multiplied by η = (1 − ρ̂)/(1 + ρ̂), ρ̂ the residuals'
    /// running lag-1 autocorrelation: an AR(1) series of n residuals carries the
    /// information of n·η independent ones.
    Tempered,
    /// Every observation counts fully: the paper's recursion, and the default until
    /// the study has measured `Tempered` against it (`docs/model.md` §4.6).
    #[default]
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

/// The correlation ρ̂ starts from: as if [`PRIOR_PAIRS`] pairs of residuals with this
/// correlation had been seen. Consecutive actions of a driver at 10 Hz are strongly
/// correlated, so the first observations are counted cautiously until the data say
/// otherwise.
pub const PRIOR_CORRELATION: f64 = 0.9;
/// The weight of [`PRIOR_CORRELATION`], in pairs of residuals.
pub const PRIOR_PAIRS: f64 = 10.0;
/// ρ̂ is kept in [0, 0.99], so η ∈ [0.005, 1].
pub const MAX_CORRELATION: f64 = 0.99;
/// PITs are clipped to [1e-6, 1 − 1e-6] before Φ⁻¹, so that an action outside every
/// hypothesis's support has |z| = 4.75, not ∞.
pub const PIT_CLIP: f64 = 1e-6;

/// The residual state of a session.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Evidence {
    /// The last residual, if any.
    pub last: Option<f64>,
    /// `Σ z_t·z_{t−1}` over consecutive pairs.
    pub cross: f64,
    /// `Σ z_{t−1}²` over the same pairs.
    pub lagged_squares: f64,
    /// The most recent residuals, oldest first, at most the fit window.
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

    /// ρ̂ = (Σ z_t·z_{t−1} + n₀·ρ₀)/(Σ z_{t−1}² + n₀), clamped to [0, 0.99].
    pub fn correlation(&self) -> f64 {
        let rho =
            (self.cross + PRIOR_PAIRS * PRIOR_CORRELATION) / (self.lagged_squares + PRIOR_PAIRS);
        rho.clamp(0.0, MAX_CORRELATION)
    }

    /// η: (1 − ρ̂)/(1 + ρ̂) when tempered, 1 when independent.
    pub fn weight(&self, counting: EvidenceCounting) -> f64 {
        match counting {
            EvidenceCounting::Independent => 1.0,
            EvidenceCounting::Tempered => {
                let rho = self.correlation();
                (1.0 - rho) / (1.0 + rho)
            }
        }
    }

    /// Adds the residual `z` of the observation just made; the window keeps the last
    /// `window` residuals.
    pub fn record(&mut self, z: f64, window: usize) {
        if let Some(last) = self.last {
            self.cross += z * last;
            self.lagged_squares += last * last;
        }
        self.last = Some(z);
        self.window.push_back(z);
        while self.window.len() > window {
            self.window.pop_front();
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
        let n = self.window.len();
        if n < FitSettings::MIN_OBSERVATIONS {
            return Fit {
                observations: n,
                p_value: None,
                flagged: false,
            };
        }
        let squares: f64 = self.window.iter().map(|z| z * z).sum();
        let sum: f64 = self.window.iter().sum();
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

    #[test]
    fn white_residuals_drive_the_weight_towards_one_and_a_constant_bias_towards_its_floor() {
        let mut white = Evidence::default();
        // A deterministic sequence with no lag-1 correlation: +1, +1, −1, −1, …
        for t in 0..400 {
            white.record(if (t / 2) % 2 == 0 { 1.0 } else { -1.0 }, 50);
        }
        assert!(white.weight(EvidenceCounting::Tempered) > 0.9);
        let mut biased = Evidence::default();
        for _ in 0..400 {
            biased.record(0.8, 50);
        }
        let floor = (1.0 - MAX_CORRELATION) / (1.0 + MAX_CORRELATION);
        assert!((biased.weight(EvidenceCounting::Tempered) - floor).abs() < 1e-12);
        assert_eq!(biased.weight(EvidenceCounting::Independent), 1.0);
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
