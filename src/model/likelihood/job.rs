//! What one likelihood kernel call is given: the hypotheses of one family with their
//! context ([`Job`]) and reusable memory ([`LikelihoodScratch`]). Below the families,
//! which read both, and the dispatch that runs them.

use super::rationality::RationalitySplit;
use crate::model::action_table::ActionTable;
use crate::model::human::{HumanModel, HumanParams, ModelFamily, ResponseContext};

/// Reusable memory for [`HumanModel::log_likelihoods_into`]: the φ-independent
/// per-action values of one `(s, u_R)` and one row of utilities, and the buffers of
/// the families' fast paths (a fast path that needs another adds it here).
#[derive(Debug, Clone, Default)]
pub struct LikelihoodScratch {
    /// The per-action values of the context at hand.
    pub(in crate::model) table: ActionTable,
    /// `r_φ(ũ_k)` of the hypothesis at hand.
    pub(in crate::model) rewards: Vec<f64>,
    /// A factored `features` set's rows.
    pub(in crate::model) rows: FactoredRows,
    /// `G_j` of a [`crate::numerics::GaussianOnGrid`].
    pub(in crate::model) shape: Vec<f64>,
    /// Per Gaussian peak: its grid index, its `d`, its `q`.
    pub(in crate::model) peaks: Peaks,
    /// Per hypothesis: what its log-sum-exp's logarithm is subtracted from.
    pub(in crate::model) offsets: Vec<f64>,
    /// Per hypothesis: `idm`'s `a_φ`.
    pub(in crate::model) targets: Vec<f64>,
    /// A run whose β varies, grouped by β.
    pub(in crate::model) split: RationalitySplit,
}

/// A factored `features` set's rows: one `A_V` at a time, and every `B_L` (|U^H|
/// values each) with the observed action's `β·b_L(u) − m_L`; `G·B_L` from either end
/// when the speed rows are Gaussian.
#[derive(Debug, Clone, Default)]
pub(in crate::model) struct FactoredRows {
    pub(in crate::model) speed: Vec<f64>,
    pub(in crate::model) leader: Vec<f64>,
    pub(in crate::model) shaped_leader: Vec<f64>,
    pub(in crate::model) leader_offsets: Vec<f64>,
}

/// Per peak of a [`crate::numerics::GaussianOnGrid`] row: its grid index, its
/// distance `d` from the nearest grid point and its ratio `q` toward the other end.
#[derive(Debug, Clone, Default)]
pub(in crate::model) struct Peaks {
    pub(in crate::model) at: Vec<usize>,
    pub(in crate::model) d: Vec<f64>,
    pub(in crate::model) q: Vec<f64>,
}

impl Peaks {
    pub(in crate::model) fn clear(&mut self) {
        self.at.clear();
        self.d.clear();
        self.q.clear();
    }

    /// For a peak `i` at an end of a row of `n`, where the shaped half that starts
    /// at that end begins (0 the low end, `n` the high end).
    pub(in crate::model) fn end_half(&self, i: usize, n: usize) -> Option<usize> {
        match self.at.get(i) {
            Some(0) => Some(0),
            Some(&end) if end == n - 1 => Some(n),
            _ => None,
        }
    }

    pub(in crate::model) fn push(&mut self, at: usize, d: f64, q: f64) {
        self.at.push(at);
        self.d.push(d);
        self.q.push(q);
    }
}

impl LikelihoodScratch {
    /// Fills the per-action values of `model` in context `ctx`.
    pub(in crate::model) fn prepare(&mut self, model: &HumanModel, ctx: &ResponseContext) {
        self.table.fill(model, ctx);
        self.rewards.clear();
        self.rewards.resize(model.actions.len(), 0.0);
    }
}

/// One kernel call's inputs: hypotheses of one family and one rationality.
pub(in crate::model) struct Job<'a> {
    pub(in crate::model) model: &'a HumanModel,
    pub(in crate::model) family: ModelFamily,
    /// β of every hypothesis of the job.
    pub(in crate::model) beta: f64,
    pub(in crate::model) ctx: &'a ResponseContext,
    pub(in crate::model) hypotheses: &'a [HumanParams],
    /// The observed action, m/s².
    pub(in crate::model) u: f64,
}
