//! Sums of a Gaussian over a uniform grid with one `exp` per centre instead of one per
//! point: the `idm` utility `−(ũ − a_φ)²` on U^H, and the `features` speed term
//! `−w_speed·(v' − V)²` on the grid of next speeds (docs/model.md §3.1–3.2).

use super::exp::exp_taylor_3e16;
use super::lanes::geometric_fill;

/// `Σ_k exp(−c·(x_k − μ)²)` over a uniform grid `x_k = x_0 + k·δ` (the `idm`
/// utility `r = −(ũ − a_φ)²` on U^H, with c = β), with one `exp` per μ instead of
/// one per point.
///
/// With `k*` the grid point nearest μ and `d = x_{k*} − μ`, the term `j` points
/// above or below `k*`, relative to the one at `k*`, is
///
/// ```text
/// exp(−c·((d ± jδ)² − d²)) = q_±^j · G_j,   q_± = exp(∓2c·d·δ),   G_j = exp(−c·δ²·j²),
/// ```
///
/// so the sum is `exp(−c·d²) · (1 + Σ_{j≥1} q_+^j·G_j + Σ_{j≥1} q_−^j·G_j)`: `G` is
/// computed once per call and `q^j` by multiplication. On a side that extends past
/// the peak every factor is ≤ 1; on the other `q^j ≤ exp(c·δ²·j)`, which
/// [`GaussianOnGrid::new`] keeps far from overflow (else the caller takes the
/// term-by-term path). The grid's own rounding (`x_k` is not exactly `x_0 + k·δ`)
/// moves a term by ~1e-16·2c·|x_k − μ| relative, within the rounding of utilities of
/// that size.
pub struct GaussianOnGrid<'a> {
    /// c, the curvature (β for `idm`, β·w_speed for the `features` speed term).
    pub c: f64,
    /// δ, the grid's spacing.
    pub step: f64,
    /// `G_j = exp(−c·δ²·j²)`, j = 0…n−1.
    pub shape: &'a [f64],
}

impl<'a> GaussianOnGrid<'a> {
    /// `shape` receives `G_j`; `None` when the grid is too coarse for `c` (the
    /// powers could overflow) or has fewer than two points.
    pub fn new(c: f64, x: &[f64], shape: &'a mut Vec<f64>) -> Option<Self> {
        let n = x.len();
        if n < 2 {
            return None;
        }
        let step = (x[n - 1] - x[0]) / (n - 1) as f64;
        let curvature = c * step * step;
        // q^j ≤ exp(c·δ²·j) ≤ e^300 on the growing side: no overflow, even times G_j.
        if !(step > 0.0 && curvature * n as f64 <= 300.0) {
            return None;
        }
        shape.clear();
        shape.extend((0..n).map(|j| exp_taylor_3e16(-curvature * (j * j) as f64)));
        Some(Self {
            c,
            step,
            shape: shape.as_slice(),
        })
    }

    /// `(k*, d)` for μ; `None` for a non-finite μ.
    #[inline(always)]
    pub fn nearest(&self, mu: f64, x: &[f64]) -> Option<(usize, f64)> {
        if !mu.is_finite() {
            return None;
        }
        let last = (x.len() - 1) as f64;
        let nearest = ((mu - x[0]) / self.step).round().clamp(0.0, last) as usize;
        Some((nearest, x[nearest] - mu))
    }

    /// `(k*, d, q_+)` for μ; `None` for a non-finite μ.
    #[inline(always)]
    fn peak(&self, mu: f64, x: &[f64]) -> Option<(usize, f64, f64)> {
        let (nearest, d) = self.nearest(mu, x)?;
        Some((nearest, d, (-2.0 * self.c * d * self.step).exp()))
    }
}

impl GaussianOnGrid<'_> {
    /// `row[k] = exp(−c·(x_k − μ)² − m)` with `m = −c·d²` the shift it returns (the
    /// largest term is 1); `None` for a non-finite μ.
    pub fn fill_row(&self, mu: f64, x: &[f64], row: &mut [f64]) -> Option<f64> {
        let (nearest, d, up) = self.peak(mu, x)?;
        row[nearest] = 1.0;
        geometric_fill(up, &self.shape[1..], &mut row[nearest + 1..]);
        let below = &mut row[..nearest];
        geometric_fill(1.0 / up, &self.shape[1..], below);
        below.reverse();
        Some(self.c * (-d * d))
    }
}
