//! [`Followed`]: the hypotheses a search or an evaluation follows, exactly or pruned
//! for `dp`'s search (`docs/planner.md`, "Solvers").

use super::request::PlanInput;
use super::rollout::Member;
use crate::model::HumanParams;

/// The largest total prior mass of φ* an exact evaluation leaves out (its least
/// likely ones); see [`Followed::exact`].
pub const EXACT_TAIL_MASS: f64 = 1e-12;

/// The `belief` and `robust` influence estimates follow the most likely hypotheses
/// until the mass left out is at most this ([`Followed::belief`]).
pub const BELIEF_TAIL_MASS: f64 = 1e-3;

/// … and at most this many of them in the objective.
pub const MAX_BELIEF_HYPOTHESES: usize = 64;

/// The tolerance of the credible set's mass comparison (the belief sums to 1 only
/// up to rounding), as for the credible intervals (`docs/model.md` §4.4).
const CREDIBLE_TOLERANCE: f64 = 1e-12;

/// How a search prunes the hypotheses it follows ([`Followed::pruned`]). Thresholds
/// are on the start belief b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pruning {
    /// The objective follows the φ* with b(φ*) ≥ this only (capped at max b, so that
    /// the MAP is always followed); the others above the feasibility threshold are
    /// followed for feasibility only, so feasibility in the search is exact.
    pub follow_threshold: f64,
    /// At most this many followed φ* (representatives of equal-mass strata).
    pub max_followed: usize,
    /// The belief is tracked over the hypotheses with b ≥ this only (renormalised).
    pub support_threshold: f64,
    /// At most this many tracked hypotheses (representatives of equal-mass strata).
    pub max_tracked: usize,
}

/// The hypotheses one search follows: parameters (the first `tracked` are the
/// beliefs' support), start belief over them and members, in a compact order.
pub struct Followed {
    /// The human parameters the rollouts use: the support first (the first
    /// `tracked`), then, when pruned, one entry per followed φ*.
    pub params: Vec<HumanParams>,
    /// |S|: the first `tracked` of `params` are the beliefs' support.
    pub tracked: usize,
    /// The start belief over the support.
    pub prior: Vec<f64>,
    /// The followed φ*, each with its weight and whether it guards feasibility.
    pub members: Vec<Member>,
}

/// At most `cap` representatives of the hypotheses `idx` (in Φ order): all of them
/// with their own weight if they fit, else one per stratum of equal belief mass (the
/// most likely of the stratum, carrying the stratum's mass).
fn representatives(idx: &[usize], probs: &[f64], cap: usize) -> Vec<(usize, f64)> {
    let cap = cap.max(1);
    if idx.len() <= cap {
        return idx.iter().map(|&j| (j, probs[j])).collect();
    }
    let total: f64 = idx.iter().map(|&j| probs[j]).sum();
    let width = total / cap as f64;
    let mut out: Vec<(usize, f64, usize, f64)> = Vec::with_capacity(cap); // (best, mass, stratum, best b)
    let mut cum = 0.0;
    for &j in idx {
        let b = probs[j];
        let stratum = (((cum + 0.5 * b) / width) as usize).min(cap - 1);
        cum += b;
        match out.last_mut() {
            Some(last) if last.2 == stratum => {
                last.1 += b;
                if b > last.3 {
                    last.0 = j;
                    last.3 = b;
                }
            }
            _ => out.push((j, b, stratum, b)),
        }
    }
    out.into_iter().map(|(j, mass, _, _)| (j, mass)).collect()
}

impl Followed {
    /// Every hypothesis tracked, every φ* with b(φ*) > 0 followed except the least
    /// likely ones whose total mass is at most [`EXACT_TAIL_MASS`]: the exact rollouts.
    /// Leaving out mass m changes `info_gain` by at most `m·ln 2` (JSD ≤ ln 2) and the
    /// safety cost by `m` times a rollout's: below 10⁻¹² nats, under any tolerance a
    /// client can check, and it makes the joint grids' long tails of ~10⁻³⁰⁰ weights free.
    pub fn exact(input: &PlanInput, threshold: f64) -> Self {
        let probs = input.belief.probs();
        let mut ascending: Vec<usize> = (0..probs.len()).filter(|&j| probs[j] > 0.0).collect();
        ascending.sort_by(|&a, &b| probs[a].total_cmp(&probs[b]).then(a.cmp(&b)));
        let mut tail = 0.0;
        let mut skip = vec![false; probs.len()];
        for &j in &ascending {
            if tail + probs[j] > EXACT_TAIL_MASS || probs[j] > threshold {
                break;
            }
            tail += probs[j];
            skip[j] = true;
        }
        Self {
            params: input.hypotheses.to_vec(),
            tracked: probs.len(),
            prior: probs.to_vec(),
            members: probs
                .iter()
                .enumerate()
                .filter(|&(j, &b)| b > 0.0 && !skip[j])
                .map(|(j, &b)| Member::new(j, b, b > threshold))
                .collect(),
        }
    }

    /// The pruned rollouts of `dp`'s search (see [`Pruning`]): the support is
    /// `{b ≥ min(t_support, max b)}`, at most `max_tracked` representatives; the
    /// followed φ* are `{b ≥ min(t_follow, max b)}`, at most `max_followed`
    /// representatives; every other φ* with b above `threshold` (the feasibility
    /// threshold) is followed with weight 0, for feasibility only.
    pub fn pruned(input: &PlanInput, pruning: &Pruning, threshold: f64) -> Self {
        let probs = input.belief.probs();
        let max_b = probs.iter().cloned().fold(0.0, f64::max);
        let above = |t: f64| -> Vec<usize> {
            let t = t.min(max_b);
            (0..probs.len())
                .filter(|&j| probs[j] > 0.0 && probs[j] >= t)
                .collect()
        };
        let tracked = representatives(
            &above(pruning.support_threshold),
            probs,
            pruning.max_tracked,
        );
        let mass: f64 = tracked.iter().map(|&(_, m)| m).sum();
        let mut params: Vec<HumanParams> =
            tracked.iter().map(|&(j, _)| input.hypotheses[j]).collect();
        let prior = tracked.iter().map(|&(_, m)| m / mass).collect();
        let followed = representatives(
            &above(pruning.follow_threshold),
            probs,
            pruning.max_followed,
        );
        let mut members = Vec::new();
        for &(j, m) in &followed {
            params.push(input.hypotheses[j]);
            members.push(Member::new(params.len() - 1, m, probs[j] > threshold));
        }
        for (j, &b) in probs.iter().enumerate() {
            if b > threshold && !followed.iter().any(|&(f, _)| f == j) {
                params.push(input.hypotheses[j]);
                members.push(Member::new(params.len() - 1, 0.0, true));
            }
        }
        Self {
            params,
            tracked: tracked.len(),
            prior,
            members,
        }
    }

    /// The rollouts of an influence plan over the belief (`estimate` `belief` or
    /// `robust`, `docs/model.md` §5.5), no belief tracked. With the hypotheses with
    /// b > 0 in order of mass (ties to Φ's order):
    ///
    /// - the objective follows the first ones until the mass left out is at most
    ///   [`BELIEF_TAIL_MASS`], at most [`MAX_BELIEF_HYPOTHESES`] of them, each with its
    ///   mass renormalised over them, `w(φ) = b(φ)/Σ_followed b`;
    /// - with `credible = Some(level)` (`robust`), the credible set is the shortest
    ///   prefix whose mass reaches `level` (every hypothesis with b > 0 if rounding
    ///   leaves it short); its members are marked ([`Member::credible`]), those beyond
    ///   the objective's followed with weight 0;
    /// - every other hypothesis with b above `threshold` (the feasibility threshold) is
    ///   followed with weight 0, for feasibility only, as for probe.
    ///
    /// A point-mass belief gives exactly [`Followed::single`] of its hypothesis.
    pub fn belief(input: &PlanInput, threshold: f64, credible: Option<f64>) -> Self {
        let probs = input.belief.probs();
        let mut order: Vec<usize> = (0..probs.len()).filter(|&j| probs[j] > 0.0).collect();
        order.sort_by(|&a, &b| probs[b].total_cmp(&probs[a]).then(a.cmp(&b)));
        let total: f64 = order.iter().map(|&j| probs[j]).sum();
        let mut objective = 0;
        let mut kept = 0.0;
        while objective < order.len().min(MAX_BELIEF_HYPOTHESES.max(1)) {
            kept += probs[order[objective]];
            objective += 1;
            if total - kept <= BELIEF_TAIL_MASS {
                break;
            }
        }
        let credible_len = match credible {
            None => 0,
            Some(level) => {
                let mut mass = 0.0;
                order
                    .iter()
                    .position(|&j| {
                        mass += probs[j];
                        mass >= level * total - CREDIBLE_TOLERANCE
                    })
                    .map_or(order.len(), |k| k + 1)
            }
        };
        let mut params = Vec::new();
        let mut members = Vec::new();
        for (rank, &j) in order.iter().enumerate() {
            let weight = if rank < objective {
                probs[j] / kept
            } else {
                0.0
            };
            let in_credible = rank < credible_len;
            let guard = probs[j] > threshold;
            if rank < objective || in_credible || guard {
                params.push(input.hypotheses[j]);
                let member = Member::new(params.len() - 1, weight, guard);
                members.push(if in_credible {
                    member.in_credible_set()
                } else {
                    member
                });
            }
        }
        Self {
            params,
            tracked: 1,
            prior: vec![1.0],
            members,
        }
    }

    /// One rollout, of the human acting by `params`, no belief.
    pub fn single(params: HumanParams) -> Self {
        Self {
            params: vec![params],
            tracked: 1,
            prior: vec![1.0],
            members: vec![Member::new(0, 1.0, true)],
        }
    }
}
