//! The influence objective of `docs/model.md` §5 (the paper's eq. 10).

use super::request::{Feature, FeatureTerm};
use crate::model::State;

/// One step's term of the influence objective, for the state `s_n` reached by the
/// robot action `u_r` (m/s²):
///
/// ```text
/// r(s_n) = −Σ_f weight_f·(feature_f(s_n) − target_f)²
/// ```
///
/// A gap feature whose vehicle has no leader in `s_n` contributes 0. The plan's
/// objective is `Σ_{n=1}^{K·hold} r(s_n) − λ·safety_cost`.
pub fn step_reward(terms: &[FeatureTerm], s: &State, u_r: f64) -> f64 {
    let mut r = 0.0;
    for t in terms {
        let value = match t.feature {
            Feature::RobotSpeed => s.robot().v,
            Feature::HumanSpeed => s.human().v,
            Feature::RobotX => s.robot().x,
            Feature::RobotAccel => u_r,
            Feature::HumanGap => match s.gap(s.human_index()) {
                Some(g) => g,
                None => continue,
            },
            Feature::RobotGap => match s.gap(s.robot_index()) {
                Some(g) => g,
                None => continue,
            },
        };
        let d = value - t.target;
        r -= t.weight * d * d;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Role, Vehicle};

    #[test]
    fn each_feature_adds_its_weighted_squared_error_and_a_missing_gap_adds_nothing() {
        let s = State::new(vec![
            Vehicle {
                role: Role::Robot,
                lane: 0,
                x: 50.0,
                v: 18.0,
                length: 5.0,
            },
            Vehicle {
                role: Role::Human,
                lane: 0,
                x: 0.0,
                v: 21.0,
                length: 5.0,
            },
        ])
        .unwrap();
        let term = |feature, target, weight| FeatureTerm {
            feature,
            target,
            weight,
        };
        let terms = [
            term(Feature::RobotSpeed, 17.0, 2.0),
            term(Feature::HumanGap, 40.0, 0.5),
            term(Feature::RobotGap, 0.0, 100.0),
            term(Feature::RobotAccel, 1.0, 1.0),
        ];
        // 2·1² + 0.5·5² + (robot has no leader) + 1·(−1 − 1)² = 2 + 12.5 + 4.
        assert!((step_reward(&terms, &s, -1.0) + 18.5).abs() < 1e-12);
    }
}
