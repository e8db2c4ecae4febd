//! Credible intervals and spreads of the estimated parameters (`docs/model.md` §4.4):
//! each parameter's marginal over its grid, with the grid read as cells.

use super::grid::Grid;
use super::hypothesis::HypothesisSpace;

/// The default credible level of the intervals: 0.9.
pub const DEFAULT_LEVEL: f64 = 0.9;

/// An equal-tailed credible interval of one parameter, in its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The lower edge of the cell where the marginal CDF first reaches (1 − level)/2.
    pub lower: f64,
    /// The upper edge of the cell where the marginal CDF first reaches (1 + level)/2.
    pub upper: f64,
}

/// The marginal of axis `axis`: `m[k] = Σ_{φ: θ_axis(φ) = value k} b(φ)`, over every
/// family's copy of the grid.
pub fn marginal(space: &HypothesisSpace, probs: &[f64], axis: usize) -> Vec<f64> {
    let mut m = vec![0.0; space.axes()[axis].grid.len()];
    for (h, &p) in probs.iter().enumerate() {
        m[space.index_on_axis(h, axis)] += p;
    }
    m
}

/// The equal-tailed interval at `level` ∈ (0, 1) of the marginal `m` over `grid`,
/// rounded outwards to whole cells ([`Grid::cell`], cut at 0 below: every estimable
/// parameter is ≥ 0), so that it holds at least `level` of the mass and a point mass
/// gives exactly its cell:
///
/// ```text
/// F_k = Σ_{j ≤ k} m_j,   k_lo = min{k: F_k ≥ (1 − level)/2},   k_hi = min{k: F_k ≥ (1 + level)/2}
/// interval = [lower edge of cell k_lo, upper edge of cell k_hi]
/// ```
///
/// The CDF is compared with a tolerance of 1e-12 (the marginal sums to 1 only up
/// to rounding), and `k_hi` is the last cell if rounding leaves F below the bound.
pub fn credible_interval(grid: &Grid, m: &[f64], level: f64) -> Interval {
    const TOLERANCE: f64 = 1e-12;
    let total: f64 = m.iter().sum();
    let (lo_mass, hi_mass) = (0.5 * (1.0 - level) * total, 0.5 * (1.0 + level) * total);
    let mut cdf = 0.0;
    let (mut k_lo, mut k_hi) = (None, None);
    for (k, &p) in m.iter().enumerate() {
        cdf += p;
        if k_lo.is_none() && cdf >= lo_mass - TOLERANCE {
            k_lo = Some(k);
        }
        if cdf >= hi_mass - TOLERANCE {
            k_hi = Some(k);
            break;
        }
    }
    let last = m.len() - 1;
    let (lower, _) = grid.cell(k_lo.unwrap_or(last), 0.0);
    let (_, upper) = grid.cell(k_hi.unwrap_or(last), 0.0);
    Interval { lower, upper }
}

/// The marginal's standard deviation of the grid values, `√(Σ m_k·(θ_k − mean)²)`.
pub fn standard_deviation(grid: &Grid, m: &[f64]) -> f64 {
    let mean: f64 = m.iter().zip(grid.values()).map(|(p, v)| p * v).sum();
    let var: f64 = m
        .iter()
        .zip(grid.values())
        .map(|(p, v)| p * (v - mean) * (v - mean))
        .sum();
    var.max(0.0).sqrt()
}

/// The marginal CDF at `x` with the mass of each cell spread uniformly over it: the
/// probability integral transform of a true value `x` (`docs/model.md` §4.4).
pub fn cdf_at(grid: &Grid, m: &[f64], x: f64) -> f64 {
    let mut cdf = 0.0;
    for (k, &p) in m.iter().enumerate() {
        let (lo, hi) = grid.cell(k, 0.0);
        cdf += if x >= hi {
            p
        } else if x <= lo {
            0.0
        } else {
            p * (x - lo) / (hi - lo)
        };
    }
    cdf
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_mass_gives_exactly_its_cell() {
        let g = Grid::new(0.0, 36.0, 30).unwrap();
        let mut m = vec![0.0; 30];
        m[19] = 1.0;
        let step = 36.0 / 29.0;
        let i = credible_interval(&g, &m, 0.9);
        assert!((i.lower - (g.value(19) - step / 2.0)).abs() < 1e-12);
        assert!((i.upper - (g.value(19) + step / 2.0)).abs() < 1e-12);
        assert_eq!(standard_deviation(&g, &m), 0.0);
    }

    #[test]
    fn the_interval_takes_whole_cells_from_either_tail() {
        // 4 % in cell 0, 6 % in cell 1, 80 % in cell 2, 10 % in cell 3: the 5 % quantile
        // lies in cell 1, the 95 % quantile in cell 3.
        let g = Grid::new(10.0, 40.0, 4).unwrap();
        let i = credible_interval(&g, &[0.04, 0.06, 0.8, 0.1], 0.9);
        assert_eq!((i.lower, i.upper), (15.0, 45.0));
    }

    #[test]
    fn the_lowest_cell_of_a_uniform_grid_stops_at_zero_and_log_cells_are_geometric() {
        let g = Grid::new(0.0, 36.0, 30).unwrap();
        assert_eq!(g.cell(0, 0.0).0, 0.0);
        let log = Grid::log_spaced(0.1, 10.0, 3).unwrap();
        let (lo, hi) = log.cell(1, 0.0);
        assert!((lo - 0.1f64.sqrt()).abs() < 1e-12 && (hi - 10f64.sqrt()).abs() < 1e-12);
        let (lo0, _) = log.cell(0, 0.0);
        assert!((lo0 - 0.1 / 10f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_cdf_at_a_cell_edge_is_the_mass_below_it() {
        let g = Grid::new(10.0, 40.0, 4).unwrap();
        let m = [0.1, 0.2, 0.3, 0.4];
        assert!((cdf_at(&g, &m, 15.0) - 0.1).abs() < 1e-15);
        assert!((cdf_at(&g, &m, 20.0) - 0.2).abs() < 1e-15);
        assert_eq!(cdf_at(&g, &m, 100.0), 1.0);
    }
}
