//! Estimated parameters and the hypothesis set Φ (`docs/model.md` §1), over one or several
//! model families (`docs/model.md` §1.4).

use super::grid::Grid;
use super::human::{HumanParams, ModelFamily};

/// A scalar of the human model that a session can estimate; which families have it
/// is theirs to say (`Param::is_estimable_in`, `Param::must_be_positive_in`).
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
    /// The Boltzmann rationality β (every family; always > 0).
    Rationality,
}

impl Param {
    /// The wire name (`docs/model.md` §1.1).
    pub fn name(self) -> &'static str {
        match self {
            Param::DesiredVelocity => "desired_velocity",
            Param::DesiredHeadway => "desired_headway",
            Param::TimeGap => "time_gap",
            Param::MinGap => "min_gap",
            Param::AMax => "a_max",
            Param::B => "b",
            Param::Rationality => "rationality",
        }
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
            Param::Rationality => p.rationality,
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
            Param::Rationality => &mut p.rationality,
        };
        *field = value;
    }
}

/// One estimated parameter and its grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// The estimated parameter.
    pub param: Param,
    /// Its values, in the parameter's unit (`docs/model.md` §1.2).
    pub grid: Grid,
}

/// The hypothesis set Φ: for each listed model family, the Cartesian product of the
/// axes' grids, enumerated row-major (the first axis varies slowest); the families
/// one after the other (model-major). Hypothesis `h` is family `h / G` at grid point
/// `h mod G`, G the product of the grid counts.
///
/// Requirements (checked by the wire layer): at least one axis, no parameter twice,
/// at least one family, no family twice.
#[derive(Debug, Clone, PartialEq)]
pub struct HypothesisSpace {
    axes: Vec<Axis>,
    families: Vec<ModelFamily>,
    /// G: hypotheses per family.
    grid_len: usize,
}

impl HypothesisSpace {
    /// `axes` must be non-empty, with distinct parameters; `families` non-empty and
    /// distinct.
    pub fn new(axes: Vec<Axis>, families: Vec<ModelFamily>) -> Self {
        debug_assert!(!axes.is_empty() && !families.is_empty());
        let grid_len = axes.iter().map(|a| a.grid.len()).product();
        Self {
            axes,
            families,
            grid_len,
        }
    }

    /// The estimated parameters with their grids, in the order listed (the first
    /// varies slowest in Φ).
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The listed families, in Φ's order.
    pub fn families(&self) -> &[ModelFamily] {
        &self.families
    }

    /// |Φ| = (number of families) · G.
    pub fn len(&self) -> usize {
        self.families.len() * self.grid_len
    }

    /// G: the hypotheses of one family (the product of the grid counts).
    pub fn grid_len(&self) -> usize {
        self.grid_len
    }

    /// The index in [`HypothesisSpace::families`] of hypothesis `h`'s family.
    pub fn family_index(&self, h: usize) -> usize {
        h / self.grid_len
    }

    /// The family of hypothesis `h`.
    pub fn family(&self, h: usize) -> ModelFamily {
        self.families[self.family_index(h)]
    }

    /// The belief's total mass on each family's hypotheses, in
    /// [`HypothesisSpace::families`]' order: the posterior of each model.
    pub fn family_masses(&self, probs: &[f64]) -> Vec<f64> {
        debug_assert_eq!(probs.len(), self.len());
        probs
            .chunks(self.grid_len)
            .map(|block| block.iter().sum())
            .collect()
    }

    /// Whether Φ is empty: never for the non-empty axes and families that
    /// [`HypothesisSpace::new`] requires, since every grid has at least one value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid index along `axis` of hypothesis `h` (row-major decoding; the family
    /// blocks repeat the grid, and the modulo below drops the family).
    pub fn index_on_axis(&self, h: usize, axis: usize) -> usize {
        let stride: usize = self.axes[axis + 1..].iter().map(|a| a.grid.len()).product();
        (h / stride) % self.axes[axis].grid.len()
    }

    /// The value of `axis` under hypothesis `h`.
    pub fn value(&self, h: usize, axis: usize) -> f64 {
        self.axes[axis].grid.value(self.index_on_axis(h, axis))
    }

    /// The human under hypothesis `h`: `base` with its family and the estimated fields
    /// set.
    pub fn apply(&self, h: usize, base: &HumanParams) -> HumanParams {
        let mut p = *base;
        p.family = self.family(h);
        for (axis, a) in self.axes.iter().enumerate() {
            a.param.set(&mut p, self.value(h, axis));
        }
        p
    }

    /// The human parameters of every hypothesis, in Φ's order.
    pub fn all_params(&self, base: &HumanParams) -> Vec<HumanParams> {
        (0..self.len()).map(|h| self.apply(h, base)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_grids_are_enumerated_row_major_with_the_first_axis_slowest() {
        let space = HypothesisSpace::new(
            vec![
                Axis {
                    param: Param::DesiredVelocity,
                    grid: Grid::new(10.0, 30.0, 3).unwrap(),
                },
                Axis {
                    param: Param::TimeGap,
                    grid: Grid::new(0.5, 2.5, 3).unwrap(),
                },
            ],
            vec![ModelFamily::Features],
        );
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
    fn several_families_repeat_the_grid_model_major() {
        let space = HypothesisSpace::new(
            vec![Axis {
                param: Param::DesiredVelocity,
                grid: Grid::new(10.0, 30.0, 3).unwrap(),
            }],
            vec![ModelFamily::Idm, ModelFamily::Features],
        );
        assert_eq!((space.len(), space.grid_len()), (6, 3));
        let all = space.all_params(&HumanParams::default());
        let seen: Vec<(ModelFamily, f64)> =
            all.iter().map(|p| (p.family, p.desired_velocity)).collect();
        assert_eq!(
            seen,
            [
                (ModelFamily::Idm, 10.0),
                (ModelFamily::Idm, 20.0),
                (ModelFamily::Idm, 30.0),
                (ModelFamily::Features, 10.0),
                (ModelFamily::Features, 20.0),
                (ModelFamily::Features, 30.0),
            ]
        );
        let masses = space.family_masses(&[0.1, 0.2, 0.3, 0.0, 0.25, 0.15]);
        assert!((masses[0] - 0.6).abs() < 1e-15 && (masses[1] - 0.4).abs() < 1e-15);
    }
}
