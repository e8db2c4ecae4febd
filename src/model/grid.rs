//! Uniform grids of scalar values (`docs/model.md` §1.2).

/// A uniform grid `min + k·(max − min)/(count − 1)`, `k = 0..count−1`.
///
/// Requirements (checked by [`Grid::new`]): `min` and `max` finite, `min ≤ max`,
/// `count ≥ 1`. With `count = 1` the grid is the single value `min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    min: f64,
    max: f64,
    count: usize,
}

/// Why a grid was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GridError {
    /// `count` is 0.
    #[error("count must be at least 1")]
    EmptyGrid,
    /// `min` or `max` is NaN or infinite.
    #[error("min and max must be finite numbers")]
    NotFinite,
    /// `min > max`.
    #[error("min must not exceed max")]
    Reversed,
}

impl Grid {
    /// The grid of `count` values from `min` to `max`, in the unit of the quantity it
    /// spans; refused unless `count ≥ 1`, both ends are finite and `min ≤ max`.
    pub fn new(min: f64, max: f64, count: usize) -> Result<Self, GridError> {
        if count == 0 {
            return Err(GridError::EmptyGrid);
        }
        if !min.is_finite() || !max.is_finite() {
            return Err(GridError::NotFinite);
        }
        if min > max {
            return Err(GridError::Reversed);
        }
        Ok(Self { min, max, count })
    }

    /// A grid written in the source, such as a default: [`Grid::new`]'s checks, made
    /// when the constant is evaluated (an invalid one does not compile).
    pub const fn constant(min: f64, max: f64, count: usize) -> Self {
        assert!(count >= 1, "count must be at least 1");
        assert!(
            min.is_finite() && max.is_finite(),
            "min and max must be finite"
        );
        assert!(min <= max, "min must not exceed max");
        Self { min, max, count }
    }

    /// The lower end, the first value.
    pub const fn min(&self) -> f64 {
        self.min
    }

    /// The upper end as given: the last value, unless `count = 1` (then the only
    /// value is `min`).
    pub const fn max(&self) -> f64 {
        self.max
    }

    /// The number of values, `count` (≥ 1).
    pub const fn len(&self) -> usize {
        self.count
    }

    /// Always false: a grid has at least one value.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The k-th value, `min + k·(max − min)/(count − 1)`.
    pub fn value(&self, k: usize) -> f64 {
        debug_assert!(k < self.count);
        if self.count == 1 {
            self.min
        } else {
            self.min + k as f64 * (self.max - self.min) / (self.count - 1) as f64
        }
    }

    /// Every value in order, [`Grid::value`] of `0 … count − 1`.
    pub fn values(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        (0..self.count).map(|k| self.value(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_values_are_evenly_spaced_and_end_at_max() {
        let g = Grid::new(0.0, 36.0, 30).unwrap();
        assert_eq!(g.value(0), 0.0);
        assert!((g.value(16) - 19.862_068_965_517_24).abs() < 1e-12);
        assert!((g.value(29) - 36.0).abs() < 1e-12);
    }

    #[test]
    fn a_single_point_grid_is_its_min() {
        let g = Grid::new(3.0, 7.0, 1).unwrap();
        assert_eq!(g.values().collect::<Vec<_>>(), vec![3.0]);
    }

    #[test]
    fn invalid_grids_are_refused() {
        assert_eq!(Grid::new(0.0, 1.0, 0), Err(GridError::EmptyGrid));
        assert_eq!(Grid::new(2.0, 1.0, 3), Err(GridError::Reversed));
        assert_eq!(Grid::new(f64::NAN, 1.0, 3), Err(GridError::NotFinite));
    }
}
