//! Grids of scalar values, uniform or log-spaced (`docs/model.md` §1.2).

/// A grid of `count` values from `min` to `max`: uniform, `min + k·(max − min)/(count − 1)`,
/// or log-spaced, `min·(max/min)^(k/(count − 1))`, `k = 0..count−1`.
///
/// Requirements (checked by [`Grid::new`] and [`Grid::log_spaced`]): `min` and `max`
/// finite, `min ≤ max`, `count ≥ 1`, and `min > 0` when log-spaced. With `count = 1`
/// the grid is the single value `min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    min: f64,
    max: f64,
    count: usize,
    log: bool,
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
    /// A log-spaced grid with `min ≤ 0`.
    #[error("a log-spaced grid needs min > 0")]
    LogOfNonPositive,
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
        Ok(Self {
            min,
            max,
            count,
            log: false,
        })
    }

    /// The log-spaced grid of `count` values from `min` to `max`: [`Grid::new`]'s
    /// checks, and `min > 0`.
    pub fn log_spaced(min: f64, max: f64, count: usize) -> Result<Self, GridError> {
        let linear = Self::new(min, max, count)?;
        if min <= 0.0 {
            return Err(GridError::LogOfNonPositive);
        }
        Ok(Self {
            log: true,
            ..linear
        })
    }

    /// Whether the values are log-spaced (else uniform).
    pub const fn is_log(&self) -> bool {
        self.log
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
        Self {
            min,
            max,
            count,
            log: false,
        }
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

    /// The k-th value: `min + k·(max − min)/(count − 1)`, or log-spaced
    /// `min·(max/min)^(k/(count − 1))` with both ends exact.
    pub fn value(&self, k: usize) -> f64 {
        debug_assert!(k < self.count);
        if self.count == 1 {
            self.min
        } else if self.log {
            if k + 1 == self.count {
                self.max
            } else {
                self.min * (self.max / self.min).powf(k as f64 / (self.count - 1) as f64)
            }
        } else {
            self.min + k as f64 * (self.max - self.min) / (self.count - 1) as f64
        }
    }

    /// The cell of the k-th value, `(lower, upper)`: from the midpoint with the value
    /// before it to the midpoint with the value after it (geometric midpoints on a
    /// log-spaced grid); the end cells reach as far past the ends, half a step, and a
    /// uniform grid's lowest cell is cut at `floor` (`docs/model.md` §4.4). With one
    /// value the cell is that value alone.
    pub fn cell(&self, k: usize, floor: f64) -> (f64, f64) {
        debug_assert!(k < self.count);
        if self.count == 1 {
            return (self.min, self.min);
        }
        let mid = |a: f64, b: f64| {
            if self.log {
                (a * b).sqrt()
            } else {
                0.5 * (a + b)
            }
        };
        let v = self.value(k);
        let lower = if k == 0 {
            let next = self.value(1);
            if self.log {
                v * (v / next).sqrt()
            } else {
                (v - 0.5 * (next - v)).max(floor)
            }
        } else {
            mid(self.value(k - 1), v)
        };
        let upper = if k + 1 == self.count {
            let prev = self.value(k - 1);
            if self.log {
                v * (v / prev).sqrt()
            } else {
                v + 0.5 * (v - prev)
            }
        } else {
            mid(v, self.value(k + 1))
        };
        (lower, upper)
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
