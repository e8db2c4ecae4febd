//! Treiber's Intelligent Driver Model (`docs/model.md` §2.4), as the robot models the
//! human and drives itself. The simulator keeps its own copy (coax-sim's `idm.rs`)
//! on purpose: its world is the ground truth and must not move when this model
//! does; a test there holds the two together on a grid of states.

/// IDM parameters. Requirements: `a_max > 0`, `b > 0`, `v0 > 0`, `delta > 0`,
/// `b_max ≥ 0`, `time_gap ≥ 0`, `min_gap ≥ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdmParams {
    /// Maximum acceleration a_max, m/s².
    pub a_max: f64,
    /// Comfortable deceleration b, m/s².
    pub b: f64,
    /// Desired speed v0, m/s.
    pub v0: f64,
    /// Desired time headway T, s.
    pub time_gap: f64,
    /// Standstill gap s0, m.
    pub min_gap: f64,
    /// Acceleration exponent δ.
    pub delta: f64,
    /// Hardest braking b_max, m/s²: the acceleration is clamped to ≥ −b_max.
    pub b_max: f64,
}

impl Default for IdmParams {
    /// [`IdmParams::PAPER`].
    fn default() -> Self {
        Self::PAPER
    }
}

impl IdmParams {
    /// The paper's IDM driver: the default of every background vehicle and of the
    /// human's IDM fields (`docs/model.md` §2.4).
    pub const PAPER: Self = Self {
        a_max: 0.73,
        b: 1.67,
        v0: 25.0,
        time_gap: 1.5,
        min_gap: 2.0,
        delta: 4.0,
        b_max: 9.0,
    };

    /// The IDM acceleration (m/s²) at speed `v` with `lead = (gap, v_lead)`:
    ///
    /// ```text
    /// a = a_max·[1 − (v/v0)^δ − (s*/g)²],  s* = s0 + max(0, v·T + v·(v − v_lead)/(2·√(a_max·b)))
    /// no leader: a = a_max·[1 − (v/v0)^δ];   g ≤ 0: a = −b_max;   then a ← max(a, −b_max)
    /// ```
    #[inline]
    pub fn acceleration(&self, v: f64, lead: Option<(f64, f64)>) -> f64 {
        self.acceleration_with_free_term(self.free_term(v), v, lead)
    }

    /// The free-road term `1 − (v/v0)^δ` of [`IdmParams::acceleration`]; it depends on
    /// `v0` and `δ` only, so callers that evaluate many parameter sets sharing them
    /// (a hypothesis grid over `time_gap`, say) compute its `powf` once.
    #[inline]
    pub fn free_term(&self, v: f64) -> f64 {
        let r = v / self.v0;
        // Treiber's δ = 4 by two squarings: within 2 ulp of `powf`, and cheaper.
        let power = if self.delta == 4.0 {
            let r2 = r * r;
            r2 * r2
        } else {
            r.powf(self.delta)
        };
        1.0 - power
    }

    /// [`IdmParams::acceleration`] given `free = self.free_term(v)`: the same number.
    #[inline]
    pub fn acceleration_with_free_term(&self, free: f64, v: f64, lead: Option<(f64, f64)>) -> f64 {
        let a = match lead {
            None => self.a_max * free,
            Some((gap, _)) if gap <= 0.0 => -self.b_max,
            Some((gap, v_lead)) => {
                let dynamic =
                    v * self.time_gap + v * (v - v_lead) / (2.0 * (self.a_max * self.b).sqrt());
                let s_star = self.min_gap + dynamic.max(0.0);
                let ratio = s_star / gap;
                self.a_max * (free - ratio * ratio)
            }
        };
        a.max(-self.b_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_a_free_road_idm_accelerates_by_the_free_term() {
        let p = IdmParams::default();
        let a = p.acceleration(20.0, None);
        assert!((a - 0.73 * (1.0 - (0.8f64).powi(4))).abs() < 1e-12);
        assert!(p.acceleration(25.0, None).abs() < 1e-12);
    }

    #[test]
    fn at_the_equilibrium_gap_idm_does_not_accelerate() {
        // s_e = (s0 + v·T) / √(1 − (v/v0)^δ) with equal speeds.
        let p = IdmParams::default();
        let v = 20.0;
        let s_e = (p.min_gap + v * p.time_gap) / (1.0 - (v / p.v0).powi(4)).sqrt();
        assert!(p.acceleration(v, Some((s_e, v))).abs() < 1e-12);
    }

    #[test]
    fn approaching_a_slower_leader_brakes_by_treibers_sign() {
        // Treiber: the velocity-difference term grows s* when closing in (v > v_lead).
        let p = IdmParams::default();
        let closing = p.acceleration(20.0, Some((40.0, 15.0)));
        let opening = p.acceleration(20.0, Some((40.0, 25.0)));
        assert!(closing < opening);
        let s_star = 2.0 + 20.0 * 1.5 + 20.0 * 5.0 / (2.0 * (0.73f64 * 1.67).sqrt());
        let expected = 0.73 * (1.0 - 0.8f64.powi(4) - (s_star / 40.0).powi(2));
        assert!((closing - expected.max(-9.0)).abs() < 1e-12);
    }

    #[test]
    fn a_non_positive_gap_brakes_hardest_and_braking_is_clamped() {
        let p = IdmParams::default();
        assert_eq!(p.acceleration(10.0, Some((0.0, 10.0))), -9.0);
        assert_eq!(p.acceleration(30.0, Some((0.5, 0.0))), -9.0);
    }
}
