//! The belief's posterior predictive of the human's next action, and where an observed
//! action falls in it (`docs/model.md` §4.5): the residual the model-fit test and the
//! evidence weight are built on.

use super::action_table::ActionTable;
use super::human::{HumanModel, HumanParams, ResponseContext};
use crate::numerics::{exp_taylor_3e16, shifted_sum_exp_in_place};

/// How many strata of the belief's mass stand for it in the predictive.
pub const STRATA: usize = 64;

/// Where the observed action `u` falls in the posterior predictive of the belief
/// `probs` over `hypotheses`: its predictive CDF (the probability integral transform),
/// in [0, 1].
///
/// Under hypothesis φ the action is a point of U^H with its Boltzmann probability
/// `p_φ(ũ_k) = exp(β·r_φ(ũ_k) − LSE_φ)` (§3.3), spread uniformly over the point's cell
/// of U^H (`Grid::cell`, the end cells half a step past the ends), so that
/// `F_φ(u) = Σ_k p_φ(ũ_k)·clamp((u − lo_k)/(hi_k − lo_k), 0, 1)`: an action below
/// U^H's lowest cell has F = 0, above its highest F = 1. The predictive mixes the
/// hypotheses by the belief, represented by [`STRATA`] systematic strata: stratum
/// i ∈ 0..64 is the first hypothesis (in Φ's order) at which the cumulative belief
/// reaches (i + ½)/64, each with weight 1/64, so that the work does not grow with |Φ|.
pub fn probability_integral_transform(
    model: &HumanModel,
    ctx: &ResponseContext,
    hypotheses: &[HumanParams],
    probs: &[f64],
    u: f64,
) -> f64 {
    // The shares depend on u and U^H alone, the table on (s, u_R): both computed once,
    // not once per stratum; the table's rows are bit for bit `rewards_on_grid`'s.
    let shares = cell_shares(model, u);
    let mut table = ActionTable::default();
    table.fill(model, ctx);
    let total: f64 = probs.iter().sum();
    let mut pit = 0.0;
    let mut cumulative = 0.0;
    let mut h = 0;
    let mut stratum = 0;
    let mut row = vec![0.0; shares.len()];
    while stratum < STRATA && h < probs.len() {
        cumulative += probs[h];
        let mut count = 0usize;
        while stratum < STRATA && cumulative >= total * (stratum as f64 + 0.5) / STRATA as f64 {
            count += 1;
            stratum += 1;
        }
        if count > 0 {
            pit += count as f64
                * hypothesis_cdf(&table, model, ctx, &hypotheses[h], &shares, &mut row);
        }
        h += 1;
    }
    // Rounding can leave the last strata unassigned: they go to the last hypothesis
    // with mass.
    if stratum < STRATA {
        if let Some(last) = probs.iter().rposition(|&p| p > 0.0) {
            let rest = (STRATA - stratum) as f64;
            pit += rest * hypothesis_cdf(&table, model, ctx, &hypotheses[last], &shares, &mut row);
        }
    }
    (pit / STRATA as f64).clamp(0.0, 1.0)
}

/// The span of U^H's cells, `(lower edge of the lowest, upper edge of the highest)`,
/// m/s²: where an observed action is inside the grid.
pub fn action_span(model: &HumanModel) -> (f64, f64) {
    let grid = &model.actions;
    let (lo, _) = grid.cell(0, f64::NEG_INFINITY);
    let (_, hi) = grid.cell(grid.len() - 1, f64::NEG_INFINITY);
    (lo, hi)
}

/// Whether the observed action `u` lies outside [`action_span`].
pub fn is_out_of_grid(model: &HumanModel, u: f64) -> bool {
    let (lo, hi) = action_span(model);
    !(lo..=hi).contains(&u)
}

/// Per action ũ_k of U^H, the share of its cell at or below `u`:
/// `clamp((u − lo_k)/(hi_k − lo_k), 0, 1)`.
fn cell_shares(model: &HumanModel, u: f64) -> Vec<f64> {
    let grid = &model.actions;
    (0..grid.len())
        .map(|k| {
            let (lo, hi) = grid.cell(k, f64::NEG_INFINITY);
            if u >= hi {
                1.0
            } else if u <= lo {
                0.0
            } else {
                (u - lo) / (hi - lo)
            }
        })
        .collect()
}

/// `F_φ(u) = Σ_k share_k·e_k / Σ_k e_k` of one hypothesis, `e_k = exp(β·r_φ(ũ_k) − m)`
/// shifted by the largest term (the same softmax as §3.3's `exp(β·r − LSE)`, with
/// each term's exponential taken once), its rewards from `table` (filled for `ctx`);
/// `row` has length |U^H|.
fn hypothesis_cdf(
    table: &ActionTable,
    model: &HumanModel,
    ctx: &ResponseContext,
    p: &HumanParams,
    shares: &[f64],
    row: &mut [f64],
) -> f64 {
    table.rewards(model, ctx, p, row);
    let (_, total) = shifted_sum_exp_in_place(row, p.rationality, exp_taylor_3e16);
    let below: f64 = shares.iter().zip(row.iter()).map(|(s, e)| s * e).sum();
    below / total
}

#[cfg(test)]
mod tests {
    use super::super::dynamics::{Role, State, Vehicle};
    use super::super::grid::Grid;
    use super::super::human::{FeatureWeights, ModelFamily};
    use super::super::idm::IdmParams;
    use super::*;

    fn setup() -> (HumanModel, ResponseContext, Vec<HumanParams>) {
        let car = |role, x| Vehicle {
            role,
            lane: 0,
            x,
            v: 20.0,
            length: 5.0,
        };
        let s = State::new(vec![car(Role::Robot, 100.0), car(Role::Human, 0.0)]).unwrap();
        let ctx = ResponseContext::new(&s, 0.0, &IdmParams::default(), 0.1);
        let params = HumanParams {
            family: ModelFamily::Idm,
            ..HumanParams::default()
        };
        let model = HumanModel {
            families: vec![ModelFamily::Idm],
            weights: FeatureWeights::DEFAULT,
            params,
            actions: Grid::new(-4.0, 2.0, 25).unwrap(),
        };
        let hyps = (0..3)
            .map(|i| HumanParams {
                desired_velocity: 18.0 + 4.0 * i as f64,
                ..params
            })
            .collect();
        (model, ctx, hyps)
    }

    #[test]
    fn the_transform_runs_from_0_below_the_grid_to_1_above_it() {
        let (model, ctx, hyps) = setup();
        let b = [0.2, 0.5, 0.3];
        let pit = |u| probability_integral_transform(&model, &ctx, &hyps, &b, u);
        assert_eq!(pit(-4.2), 0.0);
        assert!((pit(2.2) - 1.0).abs() < 1e-12);
        let (a, c) = (pit(-0.5), pit(0.5));
        assert!(0.0 < a && a < c && c < 1.0);
        assert!(is_out_of_grid(&model, 2.2) && !is_out_of_grid(&model, 2.1));
    }

    #[test]
    fn a_point_mass_belief_gives_its_hypothesis_own_cdf() {
        let (model, ctx, hyps) = setup();
        let mut row = vec![0.0; 25];
        let mut table = ActionTable::default();
        table.fill(&model, &ctx);
        let shares = cell_shares(&model, 0.1);
        let own = hypothesis_cdf(&table, &model, &ctx, &hyps[1], &shares, &mut row);
        let pit = probability_integral_transform(&model, &ctx, &hyps, &[0.0, 1.0, 0.0], 0.1);
        assert!((pit - own).abs() < 1e-15);
    }

    #[test]
    fn each_hypothesis_cdf_is_the_definition_with_libm() {
        // F_φ(u) = Σ_k exp(β·r_k − LSE)·share_k, summed in order with libm's exp.
        let (model, ctx, hyps) = setup();
        let mut row = vec![0.0; model.actions.len()];
        let mut table = ActionTable::default();
        table.fill(&model, &ctx);
        let every_family = ModelFamily::ALL
            .iter()
            .flat_map(|&family| hyps.iter().map(move |h| HumanParams { family, ..*h }));
        for p in every_family {
            let p = &p;
            for u in [-2.0, -0.37, 0.0, 0.31, 1.9] {
                let shares = cell_shares(&model, u);
                model.rewards_on_grid(&ctx, p, &mut row);
                let beta = p.rationality;
                let lse = crate::numerics::log_sum_exp_reference(&row, beta);
                let defined: f64 = row
                    .iter()
                    .zip(&shares)
                    .map(|(r, s)| s * (beta * r - lse).exp())
                    .sum();
                let fast = hypothesis_cdf(&table, &model, &ctx, p, &shares, &mut row);
                assert!((fast - defined).abs() < 1e-14, "{fast} against {defined}");
            }
        }
    }
}
