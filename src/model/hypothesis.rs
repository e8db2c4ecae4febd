//! Estimated parameters and the hypothesis set Φ (SPEC §1).

use super::grid::Grid;
use super::human::{HumanModelKind, HumanParams};

/// A scalar of the human model that a session can estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Param {
    /// V, or IDM's v0, m/s.
    DesiredVelocity,
    /// G, the bumper-to-bumper gap wanted behind the leader, m (`features` only).
    DesiredHeadway,
    /// T_h, or IDM's T, s.
    TimeGap,
    /// s0_h, or IDM's s0, m.
    MinGap,
    /// IDM's maximum acceleration, m/s² (`idm` only).
    AMax,
    /// IDM's comfortable deceleration, m/s² (`idm` only).
    B,
}

impl Param {
    pub const ALL: [Param; 6] = [
        Param::DesiredVelocity,
        Param::DesiredHeadway,
        Param::TimeGap,
        Param::MinGap,
        Param::AMax,
        Param::B,
    ];

    /// The wire name of SPEC §1.
    pub fn name(self) -> &'static str {
        match self {
            Param::DesiredVelocity => "desired_velocity",
            Param::DesiredHeadway => "desired_headway",
            Param::TimeGap => "time_gap",
            Param::MinGap => "min_gap",
            Param::AMax => "a_max",
            Param::B => "b",
        }
    }

    pub fn from_name(name: &str) -> Option<Param> {
        Param::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Whether the model family has this field (SPEC §1's table).
    pub fn is_estimable_in(self, kind: &HumanModelKind) -> bool {
        matches!(
            (self, kind),
            (Param::DesiredVelocity | Param::TimeGap | Param::MinGap, _)
                | (Param::DesiredHeadway, HumanModelKind::Features(_))
                | (Param::AMax | Param::B, HumanModelKind::Idm)
        )
    }

    /// Reads this field of `p`.
    pub fn get(self, p: &HumanParams) -> f64 {
        match self {
            Param::DesiredVelocity => p.desired_velocity,
            Param::DesiredHeadway => p.desired_headway,
            Param::TimeGap => p.time_gap,
            Param::MinGap => p.min_gap,
            Param::AMax => p.a_max,
            Param::B => p.b,
        }
    }

    /// Sets this field of `p` to `value`.
    pub fn set(self, p: &mut HumanParams, value: f64) {
        let field = match self {
            Param::DesiredVelocity => &mut p.desired_velocity,
            Param::DesiredHeadway => &mut p.desired_headway,
            Param::TimeGap => &mut p.time_gap,
            Param::MinGap => &mut p.min_gap,
            Param::AMax => &mut p.a_max,
            Param::B => &mut p.b,
        };
        *field = value;
    }
}

/// One estimated parameter and its grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    pub param: Param,
    pub grid: Grid,
}

/// The hypothesis set Φ: the Cartesian product of the axes' grids, enumerated
/// row-major (the first axis varies slowest).
///
/// Requirements (checked by the wire layer): at least one axis, no parameter twice.
#[derive(Debug, Clone, PartialEq)]
pub struct HypothesisSpace {
    axes: Vec<Axis>,
    len: usize,
}

impl HypothesisSpace {
    /// `axes` must be non-empty, with distinct parameters.
    pub fn new(axes: Vec<Axis>) -> Self {
        debug_assert!(!axes.is_empty());
        let len = axes.iter().map(|a| a.grid.len()).product();
        Self { axes, len }
    }

    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// |Φ|.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The grid index along `axis` of hypothesis `h` (row-major decoding).
    pub fn index_on_axis(&self, h: usize, axis: usize) -> usize {
        let stride: usize = self.axes[axis + 1..].iter().map(|a| a.grid.len()).product();
        (h / stride) % self.axes[axis].grid.len()
    }

    /// The value of `axis` under hypothesis `h`.
    pub fn value(&self, h: usize, axis: usize) -> f64 {
        self.axes[axis].grid.value(self.index_on_axis(h, axis))
    }

    /// The human parameters under hypothesis `h`: `base` with the estimated fields set.
    pub fn apply(&self, h: usize, base: &HumanParams) -> HumanParams {
        let mut p = *base;
        for (axis, a) in self.axes.iter().enumerate() {
            a.param.set(&mut p, self.value(h, axis));
        }
        p
    }

    /// The human parameters of every hypothesis, in Φ's order.
    pub fn all_params(&self, base: &HumanParams) -> Vec<HumanParams> {
        (0..self.len).map(|h| self.apply(h, base)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_grids_are_enumerated_row_major_with_the_first_axis_slowest() {
        let space = HypothesisSpace::new(vec![
            Axis {
                param: Param::DesiredVelocity,
                grid: Grid::new(10.0, 30.0, 3).unwrap(),
            },
            Axis {
                param: Param::TimeGap,
                grid: Grid::new(0.5, 2.5, 3).unwrap(),
            },
        ]);
        assert_eq!(space.len(), 9);
        let pairs: Vec<(f64, f64)> = (0..9)
            .map(|h| (space.value(h, 0), space.value(h, 1)))
            .collect();
        assert_eq!(pairs[0], (10.0, 0.5));
        assert_eq!(pairs[1], (10.0, 1.5));
        assert_eq!(pairs[3], (20.0, 0.5));
        assert_eq!(pairs[8], (30.0, 2.5));
        let p = space.apply(5, &HumanParams::default());
        assert_eq!((p.desired_velocity, p.time_gap), (20.0, 2.5));
    }

    #[test]
    fn parameter_names_round_trip() {
        for p in Param::ALL {
            assert_eq!(Param::from_name(p.name()), Some(p));
        }
        assert_eq!(Param::from_name("speed"), None);
    }
}
