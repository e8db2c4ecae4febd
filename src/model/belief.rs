//! Beliefs over Φ: the Bayesian update with mixing, divergences and estimates
//! (`docs/model.md` §4).

use super::hypothesis::HypothesisSpace;
use crate::numerics::{exp_taylor_3e16, ln_in_place, VectorKernel, VectorWidth, EXP_TAYLOR_FLOOR};

/// A probability vector over Φ, in Φ's row-major order.
///
/// Invariant: entries finite, ≥ 0, summing to 1 (up to rounding).
#[derive(Debug, Clone, PartialEq)]
pub struct Belief {
    probs: Vec<f64>,
}

/// Why a belief could not be built or updated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BeliefError {
    /// A prior weight is negative or not finite, or the weights do not have a
    /// positive finite sum.
    #[error("a prior needs non-negative finite weights with a positive sum")]
    InvalidPrior,
    /// Every hypothesis with weight gives the observation zero (or non-finite)
    /// likelihood, so Bayes' rule is undefined; the belief is left as it was.
    #[error("the observation has zero likelihood under every hypothesis the belief allows")]
    ImpossibleObservation,
}

impl Belief {
    /// The uniform belief over `n ≥ 1` hypotheses.
    pub fn uniform(n: usize) -> Self {
        Self {
            probs: vec![1.0 / n as f64; n],
        }
    }

    /// `weights / Σ weights`; refused unless every weight is finite and ≥ 0 and the
    /// sum is positive.
    pub fn from_weights(weights: &[f64]) -> Result<Self, BeliefError> {
        if weights.iter().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(BeliefError::InvalidPrior);
        }
        let sum: f64 = weights.iter().sum();
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(BeliefError::InvalidPrior);
        }
        Ok(Self {
            probs: weights.iter().map(|w| w / sum).collect(),
        })
    }

    /// A belief from stored probabilities, as written by [`Belief::probs`].
    pub fn from_probs_unchecked(probs: Vec<f64>) -> Self {
        Self { probs }
    }

    /// The probabilities, one per hypothesis in Φ's order.
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// Overwrites this belief with `probs` (a normalised vector as [`Belief::probs`]
    /// returns), reusing the allocation: the planner copies beliefs in its hot loop.
    pub fn assign_probs(&mut self, probs: &[f64]) {
        self.probs.clear();
        self.probs.extend_from_slice(probs);
    }

    /// The number of hypotheses, |Φ|.
    pub fn len(&self) -> usize {
        self.probs.len()
    }

    /// Whether the belief has no entries.
    pub fn is_empty(&self) -> bool {
        self.probs.is_empty()
    }

    /// The update of `docs/model.md` §4.1 with `log_lik[φ] = log p(u_H | s, u_R, φ)`:
    ///
    /// ```text
    /// log b̃(φ) = log b(φ) + log p(u_H | s, u_R, φ)
    /// b' = b̃ / Σ b̃,   then   b' ← (1 − ε)·b' + ε/|Φ|
    /// ```
    ///
    /// Computed in log space: the largest `log b̃` is subtracted before `exp`, so the
    /// normalisation never overflows and the most likely hypothesis never underflows.
    /// `ε = mixing ∈ [0, 1)`. On [`BeliefError::ImpossibleObservation`] the belief is
    /// unchanged.
    ///
    /// `log b̃` is computed once per hypothesis (one `ln`) and held in the belief's own
    /// storage between the two passes; a hypothesis that is ruled out (b = 0 or a
    /// non-finite likelihood) holds −∞ there, whose `exp` is the 0 it gets.
    pub fn update(&mut self, log_lik: &[f64], mixing: f64) -> Result<(), BeliefError> {
        self.update_weighted(log_lik, 1.0, mixing)
    }

    /// [`Belief::update`] with the evidence counted at `weight` η ∈ (0, 1]
    /// (`docs/model.md` §4.6): `log b̃(φ) = log b(φ) + η·log p(u_H | s, u_R, φ)`. η = 1
    /// is [`Belief::update`], bit for bit.
    pub fn update_weighted(
        &mut self,
        log_lik: &[f64],
        weight: f64,
        mixing: f64,
    ) -> Result<(), BeliefError> {
        debug_assert_eq!(log_lik.len(), self.probs.len());
        let possible = |b: f64, l: f64| b > 0.0 && l.is_finite();
        if !self
            .probs
            .iter()
            .zip(log_lik)
            .any(|(&b, &l)| possible(b, l))
        {
            return Err(BeliefError::ImpossibleObservation);
        }
        // From here on the update cannot fail. Its passes run at the CPU's widest
        // vector width (bit-identical at every width, `numerics::dispatch`).
        VectorWidth::run_widest(Posterior {
            probs: &mut self.probs,
            log_lik,
            weight,
            mixing,
        });
        Ok(())
    }

    /// Shannon entropy `H(b) = −Σ b·ln b`, nats.
    pub fn entropy(&self) -> f64 {
        entropy(&self.probs)
    }

    /// The index of the most likely hypothesis (ties: lowest index).
    pub fn map_index(&self) -> usize {
        super::human::argmax_first(&self.probs)
    }

    /// The MAP estimate: the grid values of the most likely hypothesis, per axis.
    pub fn map_estimate(&self, space: &HypothesisSpace) -> Vec<f64> {
        let h = self.map_index();
        (0..space.axes().len()).map(|a| space.value(h, a)).collect()
    }

    /// The belief-weighted mean of each parameter, per axis.
    pub fn mean_estimate(&self, space: &HypothesisSpace) -> Vec<f64> {
        (0..space.axes().len())
            .map(|a| {
                self.probs
                    .iter()
                    .enumerate()
                    .map(|(h, b)| b * space.value(h, a))
                    .sum()
            })
            .collect()
    }
}

/// `H(b) = −Σ_{b > 0} b·ln b`, nats.
pub fn entropy(b: &[f64]) -> f64 {
    -b.iter()
        .filter(|&&p| p > 0.0)
        .map(|&p| p * p.ln())
        .sum::<f64>()
}

/// `JSD(a, b) = ½·KL(a‖m) + ½·KL(b‖m)`, `m = (a + b)/2`, nats; in `[0, ln 2]`.
///
/// Summed in one pass without materialising `m`, with `p/m` written `2p/(p + q)`:
/// the same number for normal `p + q` (halving is exact there), and no division by a
/// zero `m` when `p + q` is the smallest subnormal, whose half rounds to 0 (which made
/// the JSD +∞).
pub fn jsd(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut total = 0.0;
    for (&p, &q) in a.iter().zip(b) {
        let sum = p + q;
        if p > 0.0 {
            total += p * (2.0 * p / sum).ln();
        }
        if q > 0.0 {
            total += q * (2.0 * q / sum).ln();
        }
    }
    0.5 * total
}

/// The passes of [`Belief::update`] after its check that the observation is possible,
/// as a [`VectorKernel`]: `probs` becomes the updated belief.
struct Posterior<'a> {
    probs: &'a mut [f64],
    log_lik: &'a [f64],
    weight: f64,
    mixing: f64,
}

impl VectorKernel for Posterior<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let Posterior {
            probs,
            log_lik,
            weight,
            mixing,
        } = self;
        // The belief's storage holds log b̃ between the passes. The logarithms in one
        // vectorised pass (`ln_in_place`, within 1 ulp of libm's).
        ln_in_place(probs);
        let mut max = f64::NEG_INFINITY;
        for (b, &l) in probs.iter_mut().zip(log_lik) {
            // ln b > −∞ ⇔ b > 0; ln of a negative or NaN b is NaN, excluded too.
            *b = if *b > f64::NEG_INFINITY && l.is_finite() {
                *b + weight * l
            } else {
                f64::NEG_INFINITY
            };
            max = max.max(*b);
        }
        // exp(log b̃ − max) ≤ 1: the vectorisable `exp_taylor_3e16` unless a term lies
        // below its range (e^−708), where it gives 0 and libm a subnormal.
        if probs
            .iter()
            .all(|&b| b - max >= EXP_TAYLOR_FLOOR || b == f64::NEG_INFINITY)
        {
            for b in probs.iter_mut() {
                *b = exp_taylor_3e16(*b - max);
            }
        } else {
            for b in probs.iter_mut() {
                *b = (*b - max).exp();
            }
        }
        let mut sum = 0.0;
        for &b in probs.iter() {
            sum += b;
        }
        let floor = mixing / probs.len() as f64;
        for b in probs.iter_mut() {
            *b = (1.0 - mixing) * (*b / sum) + floor;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `b'` of a two-hypothesis update from the log-space formula, done by hand.
    fn two_hypotheses(b: [f64; 2], l: [f64; 2]) -> [f64; 2] {
        let r = (b[1].ln() + l[1] - b[0].ln() - l[0]).exp();
        [1.0 / (1.0 + r), r / (1.0 + r)]
    }

    #[test]
    fn the_update_agrees_with_the_log_space_formula_where_linear_space_underflows() {
        // In the second, b·exp(Δlog p) would be subnormal (2e-313) though the
        // posterior is 2e-13: a linear-space update would lose digits there.
        for (b, l) in [
            ([0.25, 0.75], [-1.5, -3.0]),
            ([1e-300, 1.0 - 1e-300], [0.0, -720.0]),
        ] {
            let mut belief = Belief::from_weights(&b).unwrap();
            belief.update(&l, 0.0).unwrap();
            for (&got, want) in belief.probs().iter().zip(two_hypotheses(b, l)) {
                assert!(
                    ((got - want) / want).abs() < 1e-12,
                    "{b:?} {l:?}: {got:e} vs {want:e}"
                );
            }
        }
    }

    #[test]
    fn jsd_of_disjoint_beliefs_is_ln_2() {
        assert!((jsd(&[1.0, 0.0], &[0.0, 1.0]) - std::f64::consts::LN_2).abs() < 1e-15);
        assert_eq!(jsd(&[0.3, 0.7], &[0.3, 0.7]), 0.0);
    }

    #[test]
    fn jsd_stays_finite_on_the_smallest_subnormal() {
        let tiny = f64::from_bits(1);
        let d = jsd(&[1.0 - tiny, tiny], &[1.0, 0.0]);
        assert!(d.is_finite() && d >= 0.0, "{d}");
    }

    #[test]
    fn an_update_that_underflows_in_linear_space_stays_finite() {
        let mut b = Belief::uniform(3);
        b.update(&[-2000.0, -2001.0, -5000.0], 0.0).unwrap();
        let e = 1f64.exp();
        assert!((b.probs()[0] - e / (e + 1.0)).abs() < 1e-12);
        assert_eq!(b.probs()[2], 0.0);
    }

    #[test]
    fn mixing_keeps_every_hypothesis_alive() {
        let mut b = Belief::uniform(4);
        for _ in 0..100 {
            b.update(&[0.0, -800.0, -800.0, -800.0], 0.01).unwrap();
        }
        assert!(b.probs().iter().all(|&p| p >= 0.01 / 4.0));
    }

    #[test]
    fn an_observation_no_hypothesis_allows_leaves_the_belief_unchanged() {
        let mut b = Belief::from_weights(&[1.0, 0.0]).unwrap();
        let before = b.clone();
        assert_eq!(
            b.update(&[f64::NEG_INFINITY, 0.0], 0.0),
            Err(BeliefError::ImpossibleObservation)
        );
        assert_eq!(b, before);
    }

    #[test]
    fn priors_are_normalised_and_invalid_ones_refused() {
        let b = Belief::from_weights(&[1.0, 3.0]).unwrap();
        assert_eq!(b.probs(), &[0.25, 0.75]);
        assert!(Belief::from_weights(&[0.0, 0.0]).is_err());
        assert!(Belief::from_weights(&[-1.0, 2.0]).is_err());
    }

    #[test]
    fn the_update_is_bit_identical_at_every_vector_width() {
        // 901 hypotheses: not a multiple of any width; one ruled out by b = 0, one by
        // a non-finite likelihood.
        let n = 901;
        let prior: Vec<f64> = (0..n)
            .map(|i| if i == 7 { 0.0 } else { 1.0 + (i % 13) as f64 })
            .collect();
        let log_lik: Vec<f64> = (0..n)
            .map(|i| {
                if i == 11 {
                    f64::NEG_INFINITY
                } else {
                    -0.37 * (i % 29) as f64 - 1.5
                }
            })
            .collect();
        let start = Belief::from_weights(&prior).unwrap();
        let updated: Vec<Vec<u64>> = VectorWidth::available()
            .into_iter()
            .map(|width| {
                let mut probs = start.probs().to_vec();
                width.run(Posterior {
                    probs: &mut probs,
                    log_lik: &log_lik,
                    weight: 1.0,
                    mixing: 0.01,
                });
                probs.iter().map(|p| p.to_bits()).collect()
            })
            .collect();
        let mut via_update = start.clone();
        via_update.update(&log_lik, 0.01).unwrap();
        let bits: Vec<u64> = via_update.probs().iter().map(|p| p.to_bits()).collect();
        for u in &updated {
            assert_eq!(u, &bits);
        }
    }
}
