//! The robot speed band of `docs/model.md` §5.4: where a plan may take the robot.

/// A band `[min, max]` of robot speeds, m/s (`max` may be +∞: no upper bound).
///
/// A plan is infeasible when, for some step n of its rollout, with v_n the robot's
/// speed after step n (which depends on the plan alone):
///
/// ```text
/// v_n > max + 10⁻⁹  and  v_n > v_{n−1},   or   v_n < min − 10⁻⁹  and  v_n < v_{n−1}
/// ```
///
/// So a plan may neither leave the band nor move further outside it, and a robot
/// that starts outside can always come back. The 10⁻⁹ m/s tolerance lets a plan ride
/// exactly on an edge despite rounding. Requirements (checked by the wire layer):
/// `0 ≤ min ≤ max`, both finite except `max = +∞`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedBand {
    /// m/s.
    pub min: f64,
    /// m/s; +∞ for none.
    pub max: f64,
}

impl SpeedBand {
    /// The tolerance on the band's edges, m/s.
    pub const TOLERANCE: f64 = 1e-9;

    /// `min` 0, no `max`: every plan is allowed (speeds are never negative).
    pub const UNBOUNDED: SpeedBand = SpeedBand {
        min: 0.0,
        max: f64::INFINITY,
    };

    /// Whether one step from speed `before` to `after` (m/s) keeps to the band.
    #[inline]
    pub fn allows(&self, before: f64, after: f64) -> bool {
        !((after > self.max + Self::TOLERANCE && after > before)
            || (after < self.min - Self::TOLERANCE && after < before))
    }

    /// Whether the band can forbid anything at all (`min` above 0 or a finite `max`).
    #[inline]
    pub fn binds_ever(&self) -> bool {
        self.min > 0.0 || self.max.is_finite()
    }
}

impl Default for SpeedBand {
    fn default() -> Self {
        Self::UNBOUNDED
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BAND: SpeedBand = SpeedBand {
        min: 15.0,
        max: 33.0,
    };

    #[test]
    fn inside_the_band_everything_is_allowed() {
        assert!(BAND.allows(20.0, 20.2));
        assert!(BAND.allows(20.0, 19.8));
        assert!(BAND.allows(33.0, 33.0 + 0.5e-9), "the tolerance");
    }

    #[test]
    fn leaving_the_band_is_refused_on_either_side() {
        assert!(!BAND.allows(32.95, 33.05));
        assert!(!BAND.allows(15.05, 14.95));
        assert!(!BAND.allows(0.2, 0.0), "stopping below min");
    }

    #[test]
    fn outside_the_band_only_moving_further_out_is_refused() {
        assert!(BAND.allows(35.0, 34.8), "coming back down");
        assert!(BAND.allows(35.0, 35.0), "holding");
        assert!(!BAND.allows(35.0, 35.1));
        assert!(BAND.allows(10.0, 10.3), "coming back up");
        assert!(!BAND.allows(10.0, 9.9));
    }

    #[test]
    fn the_default_band_never_binds() {
        let band = SpeedBand::default();
        assert!(!band.binds_ever());
        assert!(band.allows(0.3, 0.0) && band.allows(80.0, 90.0));
    }
}
