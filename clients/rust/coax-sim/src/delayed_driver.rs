//! A driver of neither of the robot's model families: a constant-acceleration
//! approach to its desired speed and a linear constant-time-gap follower, both acting
//! on what it saw a reaction delay ago.
//!
//! ```text
//! (v, g, v_l) = the driver's speed, gap and leader speed τ ago (the state at the
//!               step ⌊τ/dt + ½⌋ steps back; before that, the first state seen)
//! u_free   = clamp((v0 − v)/τ_v, −b, a)                    constant a until near v0
//! u_follow = k_g·(g − s0 − T·v) + k_v·(v_l − v)            (no leader: +∞)
//! u        = clamp(min(u_free, u_follow), −b_max, a)
//! ```
//!
//! with τ_v = [`SPEED_TIME_S`], k_g = [`GAP_GAIN`], k_v = [`SPEED_GAIN`]. Unlike IDM
//! there is no (v/v0)^δ easing and no √(a·b) braking term; unlike `features` the
//! action is not a one-step utility's optimum, and neither model has a delay. With
//! τ ≤ 1 s these gains keep the follower stable (phase margin ≈ 40° at τ = 1 s: the
//! loop `(k_v·s + k_g)·e^{−sτ}/s²` crosses unity near 0.62 rad/s).

use std::collections::VecDeque;

use crate::idm::Lead;

/// τ_v, s: how fast the driver closes the last of the gap to its desired speed.
pub const SPEED_TIME_S: f64 = 2.0;
/// k_g, 1/s²: acceleration per metre of gap beyond the desired one.
pub const GAP_GAIN: f64 = 0.1;
/// k_v, 1/s: acceleration per m/s the leader is faster.
pub const SPEED_GAIN: f64 = 0.6;

/// One delayed driver (module docs) and the states it has seen.
#[derive(Debug, Clone, PartialEq)]
pub struct DelayedDriver {
    /// v0, m/s.
    pub v0: f64,
    /// T, s.
    pub time_gap: f64,
    /// s0, m.
    pub min_gap: f64,
    /// a: the constant acceleration of the approach, m/s².
    pub accel: f64,
    /// b: the hardest deceleration toward v0 on a free road, m/s².
    pub decel: f64,
    /// b_max: the hardest braking, m/s².
    pub b_max: f64,
    /// The reaction delay in steps.
    pub delay_steps: usize,
    seen: VecDeque<(f64, Option<Lead>)>,
}

impl DelayedDriver {
    /// A driver with reaction delay `delay_s` at step length `dt`.
    #[allow(clippy::too_many_arguments)] // each is one of the model's parameters
    pub fn new(
        v0: f64,
        time_gap: f64,
        min_gap: f64,
        accel: f64,
        decel: f64,
        b_max: f64,
        delay_s: f64,
        dt: f64,
    ) -> Self {
        Self {
            v0,
            time_gap,
            min_gap,
            accel,
            decel,
            b_max,
            delay_steps: (delay_s / dt + 0.5).floor().max(0.0) as usize,
            seen: VecDeque::new(),
        }
    }

    /// The acceleration of this step, given the speed and leader now (module docs).
    pub fn acceleration(&mut self, v: f64, lead: Option<Lead>) -> f64 {
        self.seen.push_back((v, lead));
        while self.seen.len() > self.delay_steps + 1 {
            self.seen.pop_front();
        }
        let (v, lead) = self.seen[0];
        let free = ((self.v0 - v) / SPEED_TIME_S).clamp(-self.decel, self.accel);
        let follow = lead.map_or(f64::INFINITY, |l| {
            GAP_GAIN * (l.gap - self.min_gap - self.time_gap * v) + SPEED_GAIN * (l.v - v)
        });
        free.min(follow).clamp(-self.b_max, self.accel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn driver(delay_s: f64) -> DelayedDriver {
        DelayedDriver::new(30.0, 1.5, 2.0, 1.0, 1.5, 9.0, delay_s, 0.1)
    }

    #[test]
    fn on_a_free_road_it_approaches_v0_at_constant_acceleration() {
        let mut d = driver(0.0);
        assert_eq!(d.acceleration(20.0, None), 1.0);
        assert_eq!(d.acceleration(28.0, None), 1.0);
        assert!((d.acceleration(29.5, None) - 0.25).abs() < 1e-12);
        assert_eq!(d.acceleration(30.0, None), 0.0);
        assert_eq!(d.acceleration(40.0, None), -1.5);
    }

    #[test]
    fn it_follows_at_its_time_gap_and_acts_on_what_it_saw_a_delay_ago() {
        let mut d = driver(0.0);
        // At the desired gap s0 + T·v behind an equally fast leader: no correction.
        let at = |gap: f64| Some(Lead { gap, v: 20.0 });
        assert!(d.acceleration(20.0, at(32.0)).abs() < 1e-12);
        // 10 m short: k_g·(−10) = −1.
        assert!((d.acceleration(20.0, at(22.0)) + 1.0).abs() < 1e-12);
        // A stopped obstacle close ahead: the hardest braking.
        assert_eq!(d.acceleration(20.0, Some(Lead { gap: 5.0, v: 0.0 })), -9.0);
        // With 0.5 s of delay, steps 0…5 answer the first state seen (step k the
        // state of step k − 5), step 6 the second.
        let mut d = driver(0.5);
        assert_eq!(d.delay_steps, 5);
        assert_eq!(d.acceleration(20.0, None), 1.0);
        for _ in 0..5 {
            assert_eq!(d.acceleration(30.0, Some(Lead { gap: 5.0, v: 0.0 })), 1.0);
        }
        assert_eq!(d.acceleration(30.0, None), -9.0);
    }

    #[test]
    fn a_delayed_follower_settles_behind_a_braking_leader_without_touching_it() {
        // Leader at 20 m/s brakes at 3 m/s² for 3 s, then holds 11 m/s; the driver,
        // 32 m behind at 20 m/s with a 1 s delay, ends at its time gap.
        let dt = 0.1;
        let mut d = DelayedDriver::new(30.0, 1.5, 2.0, 1.2, 2.0, 9.0, 1.0, dt);
        let (mut x, mut v) = (0.0, 20.0);
        let (mut xl, mut vl) = (37.0, 20.0);
        let mut least = f64::INFINITY;
        for k in 0..1200 {
            let al = if k < 30 { -3.0 } else { 0.0 };
            let gap = xl - 5.0 - x;
            least = least.min(gap);
            let a = d.acceleration(v, Some(Lead { gap, v: vl }));
            v = (v + a * dt).max(0.0);
            x += v * dt;
            vl = (vl + al * dt).max(0.0);
            xl += vl * dt;
        }
        assert!(least > 5.0, "closest {least} m");
        assert!((v - 11.0).abs() < 0.05, "speed {v}");
        assert!((xl - 5.0 - x - (2.0 + 1.5 * 11.0)).abs() < 0.5);
    }
}
