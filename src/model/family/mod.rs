//! The model families (`docs/model.md` §3), one file each, and the one place that
//! maps a [`ModelFamily`] to its file: every family-dependent operation of the model
//! is a `match` here (through `dispatch!`), with no catch-all arm, so that a new
//! variant does not compile until it is mapped.
//!
//! A family's file implements [`Family`] (`interface.rs`): its wire name, which
//! parameters it has and which must stay above 0, its utility, and optionally faster
//! forms of the utility's row over U^H and of the likelihood. The families read
//! `human`, `action_table`, `hypothesis` and `likelihood::job`; the methods here (on
//! those types) are what the rest of the crate calls.

mod features;
mod idm;
mod interface;

use strum::VariantArray;

use self::interface::Family;
use super::action_table::ActionTable;
use super::human::{HumanModel, HumanParams, ModelFamily, ResponseContext};
use super::hypothesis::Param;
use super::likelihood::{Job, LikelihoodScratch};

/// `dispatch!(family, F => expr)`: `expr` with `F` the type of `family`'s file. The
/// one list of which type implements which variant: a new family is one arm here.
macro_rules! dispatch {
    ($family:expr, $F:ident => $call:expr) => {
        match $family {
            ModelFamily::Features => {
                type $F = self::features::Features;
                $call
            }
            ModelFamily::Idm => {
                type $F = self::idm::Idm;
                $call
            }
        }
    };
}

/// How many families there are.
const COUNT: usize = <ModelFamily as VariantArray>::VARIANTS.len();

impl ModelFamily {
    /// Every family, in declaration order (the wire's enumeration of names).
    pub const ALL: &'static [ModelFamily] = <ModelFamily as VariantArray>::VARIANTS;

    /// The wire names of [`ModelFamily::ALL`], in its order.
    pub const NAMES: [&'static str; COUNT] = {
        let mut names = [""; COUNT];
        let mut i = 0;
        while i < COUNT {
            names[i] = Self::ALL[i].name();
            i += 1;
        }
        names
    };

    /// The wire name (`docs/model.md` §3).
    pub const fn name(self) -> &'static str {
        dispatch!(self, F => F::NAME)
    }

    /// The family of wire name `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// [`Family::log_likelihoods`]: `job`'s hypotheses are all of this family.
    #[inline(always)]
    pub(in crate::model) fn log_likelihoods(
        self,
        job: &Job<'_>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        dispatch!(self, F => F::log_likelihoods(job, scratch, out))
    }

    /// [`Family::log_likelihoods_by_rationality`] of this family: `job`'s hypotheses'
    /// β differ.
    #[inline(always)]
    pub(in crate::model) fn log_likelihoods_by_rationality(
        self,
        job: &Job<'_>,
        scratch: &mut LikelihoodScratch,
        out: &mut [f64],
    ) {
        dispatch!(self, F => F::log_likelihoods_by_rationality(job, scratch, out))
    }
}

impl Param {
    /// Whether the model family has this field (the table of `docs/model.md` §1.1).
    pub fn is_estimable_in(self, family: ModelFamily) -> bool {
        dispatch!(family, F => F::estimates(self))
    }

    /// Whether the family needs this field strictly above 0 (`idm`'s v0, a_max, b,
    /// which it divides by).
    pub fn must_be_positive_in(self, family: ModelFamily) -> bool {
        dispatch!(family, F => F::must_be_positive(self))
    }
}

impl HumanModel {
    /// The utility `r_φ(s, u_R, u)` of `docs/model.md` §3 for the human parameters `p` of
    /// one hypothesis: its family's (`features` on the human's next speed and gap, or
    /// `idm`'s `r = −(u − a_φ)²`, a_φ the IDM acceleration of the human in `s`).
    #[inline]
    pub fn reward(&self, ctx: &ResponseContext, p: &HumanParams, u: f64) -> f64 {
        dispatch!(p.family, F => F::reward(self, ctx, p, u))
    }

    /// `r_φ` at every point of U^H, into `out` (length |U^H|).
    pub fn rewards_on_grid(&self, ctx: &ResponseContext, p: &HumanParams, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.actions.len());
        dispatch!(p.family, F => F::rewards_on_grid(self, ctx, p, out))
    }
}

impl ActionTable {
    /// `r_φ` on U^H for the parameters `p`, into `out` (length |U^H|), from this table
    /// (filled for `human` in `ctx`): bit for bit [`HumanModel::rewards_on_grid`].
    #[inline]
    pub fn rewards(
        &self,
        human: &HumanModel,
        ctx: &ResponseContext,
        p: &HumanParams,
        out: &mut [f64],
    ) {
        dispatch!(p.family, F => F::table_rewards(self, human, ctx, p, out))
    }
}

#[cfg(test)]
mod tests {
    use std::marker::PhantomData;

    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::human::FeatureWeights;
    use super::super::idm::IdmParams;
    use super::*;
    use crate::numerics::{exp_taylor_3e16, log_sum_exp_in_place};

    #[test]
    fn every_family_has_a_distinct_name_that_maps_back_to_it() {
        for (&family, name) in ModelFamily::ALL.iter().zip(ModelFamily::NAMES) {
            assert_eq!(family.name(), name);
            assert_eq!(ModelFamily::from_name(name), Some(family));
        }
        assert_eq!(ModelFamily::NAMES, ["features", "idm"]);
        assert_eq!(ModelFamily::from_name("Features"), None);
    }

    /// A family that states only what `Family` requires, with `F`'s utility: what a
    /// new family gets from the defaults.
    struct Plain<F>(PhantomData<F>);

    impl<F: Family> Family for Plain<F> {
        const NAME: &'static str = "plain";
        fn estimates(param: Param) -> bool {
            F::estimates(param)
        }
        fn must_be_positive(param: Param) -> bool {
            F::must_be_positive(param)
        }
        fn reward(model: &HumanModel, ctx: &ResponseContext, p: &HumanParams, u: f64) -> f64 {
            F::reward(model, ctx, p, u)
        }
        type Kept = ();
        fn keep(_: &Job<'_>, _: &mut LikelihoodScratch) {}
        /// Term by term from the defaults' rows and `reward`, keeping nothing.
        fn score(job: &Job<'_>, _: &(), scratch: &mut LikelihoodScratch, out: &mut [f64]) {
            let (model, ctx, u, beta) = (job.model, job.ctx, job.u, job.beta);
            for (l, p) in out.iter_mut().zip(job.hypotheses) {
                Self::table_rewards(&scratch.table, model, ctx, p, &mut scratch.rewards);
                let lse = log_sum_exp_in_place(&mut scratch.rewards, beta, exp_taylor_3e16);
                *l = beta * Self::reward(model, ctx, p, u) - lse;
            }
        }
    }

    /// `F`'s own forms against the defaults on its utility: rows bit for bit,
    /// likelihoods within 1e-12 (the kernels' tolerance).
    fn defaults_agree_with<F: Family>(family: ModelFamily) {
        let car = |role, lane, x| Vehicle {
            role,
            lane,
            x,
            v: 20.0,
            length: 5.0,
        };
        let model = HumanModel {
            families: vec![family],
            weights: FeatureWeights {
                headway: 0.3,
                ..FeatureWeights::DEFAULT
            },
            params: HumanParams {
                family,
                rationality: 1.7,
                ..HumanParams::default()
            },
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        };
        // A 6 × 5 grid over V × T_h (the factored path), with and without a leader.
        let hypotheses: Vec<HumanParams> = (0..30)
            .map(|i| HumanParams {
                family,
                desired_velocity: 1.0 + 5.0 * (i / 5) as f64,
                time_gap: 0.5 + 0.5 * (i % 5) as f64,
                ..model.params
            })
            .collect();
        for robot_lane in [0, 1] {
            let s = State::new(vec![
                car(Role::Robot, robot_lane, 40.0),
                car(Role::Human, 0, 0.0),
            ])
            .unwrap();
            let ctx = ResponseContext::new(&s, 0.5, &IdmParams::default(), 0.1);
            let mut scratch = LikelihoodScratch::default();
            scratch.prepare(&model, &ctx);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for p in &hypotheses {
                let (mut a, mut b) = (vec![0.0; 25], vec![0.0; 25]);
                F::rewards_on_grid(&model, &ctx, p, &mut a);
                Plain::<F>::rewards_on_grid(&model, &ctx, p, &mut b);
                assert_eq!(bits(&a), bits(&b));
                F::table_rewards(&scratch.table, &model, &ctx, p, &mut a);
                assert_eq!(bits(&a), bits(&b));
            }
            let job = Job {
                model: &model,
                family,
                beta: model.params.rationality,
                ctx: &ctx,
                hypotheses: &hypotheses,
                u: 0.31,
            };
            let (mut fast, mut plain) = (vec![0.0; 30], vec![0.0; 30]);
            F::log_likelihoods(&job, &mut scratch, &mut fast);
            Plain::<F>::log_likelihoods(&job, &mut scratch, &mut plain);
            for ((f, l), p) in fast.iter().zip(&plain).zip(&hypotheses) {
                let scale = l
                    .abs()
                    .max(p.rationality * F::reward(&model, &ctx, p, 0.31).abs());
                assert!(
                    (f - l).abs() <= 1e-12 * scale.max(1.0),
                    "{family:?}: {f} vs {l}"
                );
            }
        }
    }

    #[test]
    fn the_defaults_of_a_family_agree_with_each_familys_fast_paths() {
        defaults_agree_with::<features::Features>(ModelFamily::Features);
        defaults_agree_with::<idm::Idm>(ModelFamily::Idm);
    }
}
