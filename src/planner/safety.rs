//! The safety cost and the feasibility rule of `docs/model.md` §5.
//!
//! Both look at the *watched pairs* of a state: every vehicle and its leader
//! (`docs/model.md` §2) where the robot or the human is one of the two. Pairs of background vehicles are
//! left out: the robot cannot be blamed for them, and an overlap there (already in the
//! start state, say) must not make every plan infeasible.

use crate::model::{IdmParams, Role, State};

/// Feasibility threshold on b(φ*): an overlap in the rollout of a hypothesis whose
/// prior weight is above it makes the plan infeasible.
pub const DEFAULT_FEASIBILITY_THRESHOLD: f64 = 1e-3;

/// The safety cost of one state `s_n`, m²:
///
/// ```text
/// c(s_n) = Σ_{watched pairs (follower i, leader j)} max(0, s0 + T·v_i − g_i)²
/// ```
///
/// with the *background* IDM's `s0` (`min_gap`) and `T` (`time_gap`): the session's
/// notion of a safe gap for everyone on the road, independent of the hypotheses.
/// A rollout's safety cost is `Σ_{n=1}^{K·hold} c(s_n)·dt` (m²·s); a probe plan's is
/// its b(φ*)-weighted mean over φ*. It is 0 whenever every watched gap stays above
/// `s0 + T·v`.
pub fn state_cost(s: &State, background: &IdmParams) -> f64 {
    let mut cost = 0.0;
    for_watched_pairs(s, |follower, gap| {
        let wanted = background.min_gap + background.time_gap * s.vehicles()[follower].v;
        let short = (wanted - gap).max(0.0);
        cost += short * short;
    });
    cost
}

/// Whether two vehicles of a watched pair overlap (gap < 0) in `s`.
pub fn overlaps(s: &State) -> bool {
    let mut any = false;
    for_watched_pairs(s, |_, gap| any |= gap < 0.0);
    any
}

fn for_watched_pairs(s: &State, mut f: impl FnMut(usize, f64)) {
    let vehicles = s.vehicles();
    for i in 0..vehicles.len() {
        if let Some(j) = s.leader(i) {
            let watched =
                vehicles[i].role != Role::Background || vehicles[j].role != Role::Background;
            if watched {
                f(i, s.gap_to(i, j));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Vehicle;

    fn car(role: Role, lane: i64, x: f64, v: f64) -> Vehicle {
        Vehicle {
            role,
            lane,
            x,
            v,
            length: 5.0,
        }
    }

    #[test]
    fn gaps_above_the_safe_gap_cost_nothing() {
        let s = State::new(vec![
            car(Role::Robot, 0, 100.0, 20.0),
            car(Role::Human, 0, 0.0, 20.0),
        ])
        .unwrap();
        assert_eq!(state_cost(&s, &IdmParams::default()), 0.0);
        assert!(!overlaps(&s));
    }

    #[test]
    fn a_short_gap_costs_its_squared_shortfall_and_background_pairs_are_ignored() {
        // Human gap 20 m at 20 m/s: wanted 2 + 1.5·20 = 32, short 12.
        let s = State::new(vec![
            car(Role::Robot, 0, 25.0, 20.0),
            car(Role::Human, 0, 0.0, 20.0),
            car(Role::Background, 1, 0.0, 20.0),
            car(Role::Background, 1, 3.0, 20.0),
        ])
        .unwrap();
        assert!((state_cost(&s, &IdmParams::default()) - 144.0).abs() < 1e-12);
        assert!(
            !overlaps(&s),
            "the overlapping pair is two background vehicles"
        );
        let crash = State::new(vec![
            car(Role::Robot, 0, 4.0, 20.0),
            car(Role::Human, 0, 0.0, 20.0),
        ])
        .unwrap();
        assert!(overlaps(&crash));
    }
}
