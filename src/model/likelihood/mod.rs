//! The likelihood of one observed human action under every hypothesis at once: the
//! fast path of `docs/model.md` §3.3's
//!
//! ```text
//! log p(u | s, u_R, φ) = β·r_φ(s, u_R, u) − log Σ_{ũ ∈ U^H} exp(β·r_φ(s, u_R, ũ))
//! ```
//!
//! for all φ ∈ Φ, as one belief update (`docs/model.md` §4) needs it.
//!
//! [`HumanModel::log_likelihood`] is the definition, one hypothesis at a time; this
//! module computes the same numbers for a whole hypothesis set faster. Common to
//! every family:
//! - everything of `r_φ(ũ)` that does not depend on φ — `ũ`, `w_accel·ũ²`, the human's
//!   next speed `v'(ũ)` and gap `g'(ũ)`, `max(g', 0.1)` — is computed once per action
//!   ([`crate::model::ActionTable`]) instead of once per (φ, action), with the same
//!   floating-point operations, so on the term-by-term path every utility `r_φ(ũ)` is
//!   bit-identical to [`HumanModel::reward`]'s;
//! - each maximal run of one family's hypotheses is one call of that family's kernel
//!   (its file under `model/family/`, which says what its fast path exploits: for
//!   `features` a grid over V and the leader parameters factors, for `idm` `a_φ`
//!   depends on φ alone; both sum a Gaussian on a uniform grid as powers of one `exp`,
//!   [`crate::numerics::GaussianOnGrid`]);
//! - a run whose β differ (a `rationality` axis) is, inside that one call, split by β
//!   (`rationality.rs`: a grid's β blocks are found, and the other parameters
//!   found the same for every β, in one pass; the first β's hypotheses are copied by
//!   stride and only β is rewritten for the next) into single-β jobs, each what a
//!   run of that β alone gives, bit for bit: the other axes still factor within
//!   each β; what does not read β is kept from one β to the next where the family
//!   says so (`features`' factoring check, `idm`'s `a_φ`);
//! - the exps and logarithms of one value per hypothesis are taken in one pass over
//!   all hypotheses, with the branch-free [`crate::numerics::exp_taylor_3e16`] and
//!   [`crate::numerics::ln_in_place`], so that they vectorise instead of being one
//!   libm call each;
//! - every `exp` is `exp_taylor_3e16` (within one ulp of libm's) and every sum is
//!   taken in four interleaved partial sums ([`crate::numerics`]). These change the
//!   log-sum-exp by a few units in the last place of the utilities it sums
//!   (`tests/model_properties.rs` checks ≤ 1e-12 relative to the larger of the result
//!   and β·|r| against [`HumanModel::log_likelihood`]);
//! - the kernels run at the CPU's widest vector width ([`VectorWidth`]); every width
//!   does the same IEEE operations in the same order, so they give bit-identical
//!   results;
//! - all buffers live in a reusable [`LikelihoodScratch`] (`job.rs`): no allocation
//!   per call once it has grown to |U^H|.

mod job;
mod rationality;

pub use job::LikelihoodScratch;
pub(in crate::model) use job::{FactoredRows, Job, Peaks};

use super::human::{HumanModel, HumanParams, ResponseContext};
use crate::numerics::{VectorKernel, VectorWidth};

impl HumanModel {
    /// `log p(u | s, u_R, φ)` (`docs/model.md` §3.3) for every φ of `hypotheses`, in order,
    /// into `out`; equal to [`HumanModel::log_likelihood`] of each hypothesis within a few
    /// ulp (relative error ≤ 1e-12 is tested), computed with the φ-independent work done
    /// once (see the module documentation).
    ///
    /// Each maximal run of hypotheses of one family (one block per family in a
    /// session's model-major Φ) is one kernel call, at the widest vector width the
    /// CPU has.
    pub fn log_likelihoods_into(
        &self,
        ctx: &ResponseContext,
        hypotheses: &[HumanParams],
        u: f64,
        scratch: &mut LikelihoodScratch,
        out: &mut Vec<f64>,
    ) {
        // Every kernel writes each of its entries: a reused `out` of the right length
        // is not zeroed first.
        out.truncate(hypotheses.len());
        out.resize(hypotheses.len(), 0.0);
        scratch.prepare(self, ctx);
        let mut start = 0;
        while start < hypotheses.len() {
            let family = hypotheses[start].family;
            let end = start
                + hypotheses[start..]
                    .iter()
                    .position(|p| p.family != family)
                    .unwrap_or(hypotheses.len() - start);
            let run = &hypotheses[start..end];
            let beta = run[0].rationality;
            let job = Job {
                model: self,
                family,
                beta,
                ctx,
                hypotheses: run,
                u,
            };
            let mixed = run.iter().any(|p| p.rationality != beta);
            VectorWidth::run_widest(Kernel {
                job: &job,
                mixed,
                scratch,
                out: &mut out[start..end],
            });
            start = end;
        }
    }
}

/// [`kernel`] as a [`VectorKernel`], so that it runs at the widest vector width.
struct Kernel<'j, 's> {
    job: &'j Job<'j>,
    /// Whether the hypotheses' β differ.
    mixed: bool,
    scratch: &'s mut LikelihoodScratch,
    out: &'s mut [f64],
}

impl VectorKernel for Kernel<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        if self.mixed {
            let family = self.job.family;
            family.log_likelihoods_by_rationality(self.job, self.scratch, self.out)
        } else {
            kernel(self.job, self.scratch, self.out)
        }
    }
}

/// The per-hypothesis loop of [`HumanModel::log_likelihoods_into`]: the family's
/// kernel; `scratch` has been prepared for `job`'s context and `out` has one entry
/// per hypothesis.
#[inline(always)]
fn kernel(job: &Job<'_>, scratch: &mut LikelihoodScratch, out: &mut [f64]) {
    job.family.log_likelihoods(job, scratch, out)
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::human::{FeatureWeights, ModelFamily};
    use super::super::idm::IdmParams;
    use super::*;

    fn context() -> ResponseContext {
        let car = |role, x| Vehicle {
            role,
            lane: 0,
            x,
            v: 20.0,
            length: 5.0,
        };
        let s = State::new(vec![car(Role::Robot, 40.0), car(Role::Human, 0.0)]).unwrap();
        ResponseContext::new(&s, 0.5, &IdmParams::default(), 0.1)
    }

    fn model() -> HumanModel {
        HumanModel {
            families: ModelFamily::ALL.to_vec(),
            weights: FeatureWeights {
                speed: 1.0,
                accel: 1.0,
                headway: 0.3,
                safety: 1.0,
                following: 1.0,
            },
            params: HumanParams {
                rationality: 1.7,
                ..HumanParams::default()
            },
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        }
    }

    /// A list that is no grid, and a 6 × 5 grid over V × T_h (factored), of `family`.
    fn hypothesis_sets(family: ModelFamily) -> [Vec<HumanParams>; 2] {
        let list = (0..40)
            .map(|i| HumanParams {
                family,
                desired_velocity: 1.0 + i as f64,
                time_gap: 0.5 + 0.05 * i as f64,
                ..HumanParams::default()
            })
            .collect();
        let grid = (0..30)
            .map(|i| HumanParams {
                family,
                desired_velocity: 5.0 * (i / 5) as f64,
                time_gap: 0.5 + 0.5 * (i % 5) as f64,
                ..HumanParams::default()
            })
            .collect();
        [list, grid]
    }

    #[test]
    fn every_vector_width_gives_bit_identical_likelihoods() {
        let ctx = context();
        let model = model();
        for (family, hyps) in ModelFamily::ALL
            .iter()
            .copied()
            .flat_map(|f| hypothesis_sets(f).map(|h| (f, h)))
        {
            let job = Job {
                model: &model,
                family,
                beta: 1.7,
                ctx: &ctx,
                hypotheses: &hyps,
                u: 0.31,
            };
            let mut scratch = LikelihoodScratch::default();
            scratch.prepare(&model, &ctx);
            let mut baseline = vec![0.0; hyps.len()];
            kernel(&job, &mut scratch, &mut baseline);
            for width in VectorWidth::available() {
                let mut wide = vec![0.0; hyps.len()];
                width.run(Kernel {
                    job: &job,
                    mixed: false,
                    scratch: &mut scratch,
                    out: &mut wide,
                });
                assert_eq!(bits(&wide), bits(&baseline), "{width:?}");
            }
        }
    }

    #[test]
    fn several_families_are_each_scored_by_their_own_kernel() {
        let ctx = context();
        let model = model();
        let [_, features] = hypothesis_sets(ModelFamily::Features);
        let [_, idm] = hypothesis_sets(ModelFamily::Idm);
        let mut scratch = LikelihoodScratch::default();
        let (mut f, mut i, mut both) = (Vec::new(), Vec::new(), Vec::new());
        model.log_likelihoods_into(&ctx, &features, 0.31, &mut scratch, &mut f);
        model.log_likelihoods_into(&ctx, &idm, 0.31, &mut scratch, &mut i);
        let joined: Vec<HumanParams> = features.iter().chain(&idm).copied().collect();
        model.log_likelihoods_into(&ctx, &joined, 0.31, &mut scratch, &mut both);
        f.extend(&i);
        assert_eq!(bits(&both), bits(&f));
        assert_ne!(bits(&both[..30]), bits(&both[30..]), "the families differ");
    }

    /// A family's run whose β differ gives each hypothesis, bit for bit, what a run
    /// of its β alone gives it, whichever axis β is (last, first, between the
    /// others) or in no grid order, when β cycles as a grid's but the other
    /// parameters do not, and with a β too large for the Gaussian sums.
    #[test]
    fn a_run_of_several_beta_scores_each_hypothesis_as_its_beta_alone() {
        let ctx = context();
        let model = model();
        let betas = [0.1, 0.3, 1.0, 3.0, 10.0, 500.0];
        let with = |p: &HumanParams, rationality| HumanParams { rationality, ..*p };
        for &family in ModelFamily::ALL {
            let [list, grid] = hypothesis_sets(family);
            let grid = &grid;
            // `grid` is 6 speeds × 5 time gaps.
            let orders: [Vec<HumanParams>; 7] = [
                grid.iter()
                    .flat_map(|p| betas.iter().map(move |&b| with(p, b)))
                    .collect(),
                betas
                    .iter()
                    .flat_map(|&b| grid.iter().map(move |p| with(p, b)))
                    .collect(),
                (0..6)
                    .flat_map(|i| {
                        betas.iter().flat_map(move |&b| {
                            grid[5 * i..5 * i + 5].iter().map(move |p| with(p, b))
                        })
                    })
                    .collect(),
                list.iter()
                    .enumerate()
                    .map(|(i, p)| with(p, betas[(i * i) % betas.len()]))
                    .collect(),
                // Periodic, but a β twice in one period.
                grid.iter()
                    .enumerate()
                    .map(|(i, p)| with(p, betas[[0, 1, 1][i % 3]]))
                    .collect(),
                // A grid's β, but other parameters that differ from one β to the next.
                list.iter()
                    .enumerate()
                    .map(|(i, p)| with(p, betas[i % 5]))
                    .collect(),
                // A grid, but for one hypothesis of the last β in the last cycle.
                {
                    let mut h: Vec<HumanParams> = grid
                        .iter()
                        .flat_map(|p| betas.iter().map(move |&b| with(p, b)))
                        .collect();
                    let n = h.len();
                    h[n - 1].time_gap += 0.25;
                    h
                },
            ];
            for hyps in orders {
                let mut scratch = LikelihoodScratch::default();
                let mut mixed = Vec::new();
                model.log_likelihoods_into(&ctx, &hyps, 0.31, &mut scratch, &mut mixed);
                for b in betas {
                    let alone: Vec<HumanParams> = hyps
                        .iter()
                        .filter(|p| p.rationality == b)
                        .copied()
                        .collect();
                    let mut each = Vec::new();
                    model.log_likelihoods_into(&ctx, &alone, 0.31, &mut scratch, &mut each);
                    let got: Vec<f64> = hyps
                        .iter()
                        .zip(&mixed)
                        .filter(|(p, _)| p.rationality == b)
                        .map(|(_, &l)| l)
                        .collect();
                    assert_eq!(bits(&got), bits(&each), "{family:?}, β {b}");
                }
            }
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }
}
