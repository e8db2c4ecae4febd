//! The belief over one parameter's grid read as a distribution on the line, so that
//! its credible interval, its CDF at the truth (the PIT) and whether it covers the
//! truth are computed here, independently of the server (`estimate.intervals`
//! defines the same interval, WIRE25).
//!
//! **Cells.** Grid values g₀ < … < g_{n−1} each own the cell between the midpoints to
//! their neighbours; the end cells extend half a step beyond g₀ and g_{n−1}, never
//! below 0. On a log grid the midpoints and half steps are taken in log space
//! (√(gₖ·gₖ₊₁), g₀·√(g₀/g₁)). One grid value is a cell of zero width.
//!
//! ```text
//! edges e₀ … eₙ:  eₖ = (gₖ₋₁ + gₖ)/2,  e₀ = max(0, g₀ − (g₁ − g₀)/2),  eₙ = gₙ₋₁ + (gₙ₋₁ − gₙ₋₂)/2
//! Fₖ = p₀ + … + pₖ     (the marginal's CDF at the top of cell k)
//! interval at level ℓ: [e_k, e_{m+1}],  k the first cell with Fₖ ≥ (1 − ℓ)/2,
//!                                       m the first cell with Fₘ ≥ (1 + ℓ)/2
//! ```
//!
//! so a point mass gives exactly its cell, not a zero-width interval.
//!
//! **PIT.** Within a cell the mass is spread uniformly (in log space on a log grid):
//! `F(x) = F_{k−1} + pₖ·(x − eₖ)/(eₖ₊₁ − eₖ)` for x in cell k, 0 below e₀, 1 above eₙ.
//! If the truth is a draw from the belief, F(truth) is uniform on [0, 1].

use coax_client::wire;

/// The mass a cumulative sum may fall short of a threshold by and still reach it.
const TOLERANCE: f64 = 1e-12;

/// One parameter's grid values (ascending) and whether the grid is log-spaced.
#[derive(Debug, Clone, PartialEq)]
pub struct Cells {
    pub values: Vec<f64>,
    pub log: bool,
}

impl Cells {
    /// The n + 1 cell edges (module docs).
    pub fn edges(&self) -> Vec<f64> {
        let g = &self.values;
        let n = g.len();
        if n < 2 {
            return vec![g.first().copied().unwrap_or(0.0); 2];
        }
        let log = self.log;
        let from = |x: f64| if log { x.exp() } else { x };
        let s: Vec<f64> = g.iter().map(|&x| if log { x.ln() } else { x }).collect();
        let mut edges = Vec::with_capacity(n + 1);
        edges.push(from(s[0] - 0.5 * (s[1] - s[0])).max(0.0));
        for w in s.windows(2) {
            edges.push(from(0.5 * (w[0] + w[1])));
        }
        edges.push(from(s[n - 1] + 0.5 * (s[n - 1] - s[n - 2])));
        edges
    }

    /// The marginal of `joint` (the belief over Φ, in the order of `hypotheses`) over
    /// these cells: each hypothesis's mass goes to the grid value nearest its value of
    /// `parameter`.
    pub fn marginal(
        &self,
        joint: &[f64],
        hypotheses: &[wire::Hypothesis],
        parameter: &str,
    ) -> Vec<f64> {
        let mut out = vec![0.0; self.values.len()];
        for (h, p) in hypotheses.iter().zip(joint) {
            let Some(&x) = h.values.get(parameter) else {
                continue;
            };
            let k = (0..self.values.len())
                .min_by(|&a, &b| {
                    (self.values[a] - x)
                        .abs()
                        .total_cmp(&(self.values[b] - x).abs())
                })
                .unwrap_or(0);
            out[k] += p;
        }
        out
    }

    /// The equal-tailed credible interval of `marginal` at `level` (module docs).
    pub fn interval(&self, marginal: &[f64], level: f64) -> [f64; 2] {
        let edges = self.edges();
        let first_reaching = |q: f64| {
            let mut cumulative = 0.0;
            for (k, p) in marginal.iter().enumerate() {
                cumulative += p;
                if cumulative >= q - TOLERANCE {
                    return k;
                }
            }
            marginal.len().saturating_sub(1)
        };
        let lower = first_reaching(0.5 * (1.0 - level));
        let upper = first_reaching(0.5 * (1.0 + level));
        [edges[lower], edges[upper + 1]]
    }

    /// The marginal's CDF at `x`, piecewise uniform within the cells (module docs).
    pub fn cdf(&self, marginal: &[f64], x: f64) -> f64 {
        let edges = self.edges();
        let scale = |v: f64| {
            if self.log {
                v.max(f64::MIN_POSITIVE).ln()
            } else {
                v
            }
        };
        let mut below = 0.0;
        for (k, &p) in marginal.iter().enumerate() {
            let (lo, hi) = (edges[k], edges[k + 1]);
            if x < lo {
                return below;
            }
            if x < hi {
                let share = (scale(x) - scale(lo)) / (scale(hi) - scale(lo));
                return below + p * share;
            }
            if x == hi && hi == lo {
                // A zero-width cell (one grid value) holding the truth: half its mass.
                return below + 0.5 * p;
            }
            below += p;
        }
        below.min(1.0)
    }
}

/// Whether `[lower, upper]` holds `x` (to 1e-9, the grid values' rounding).
pub fn covers(interval: [f64; 2], x: f64) -> bool {
    interval[0] - 1e-9 <= x && x <= interval[1] + 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    fn linear() -> Cells {
        Cells {
            values: vec![1.0, 2.0, 3.0, 4.0],
            log: false,
        }
    }

    #[test]
    fn cells_end_half_a_step_out_and_never_below_zero() {
        assert_eq!(linear().edges(), vec![0.5, 1.5, 2.5, 3.5, 4.5]);
        let from_zero = Cells {
            values: vec![0.0, 2.0, 4.0],
            log: false,
        };
        assert_eq!(from_zero.edges(), vec![0.0, 1.0, 3.0, 5.0]);
        // Log grid 0.1, 1, 10: midpoints √(0.1·1) and √(1·10), ends a half decade out.
        let log = Cells {
            values: vec![0.1, 1.0, 10.0],
            log: true,
        };
        let e = log.edges();
        let expected = [
            0.1 / 10f64.sqrt(),
            0.1f64.sqrt(),
            10f64.sqrt(),
            10.0 * 10f64.sqrt(),
        ];
        for (a, b) in e.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12 * b.max(1.0), "{e:?}");
        }
    }

    #[test]
    fn a_point_mass_gives_its_cell_and_a_spread_belief_its_tails() {
        let c = linear();
        assert_eq!(c.interval(&[0.0, 1.0, 0.0, 0.0], 0.9), [1.5, 2.5]);
        // F = 0.1, 0.6, 0.9, 1.0: 0.05 is reached in cell 0, 0.95 in cell 3.
        assert_eq!(c.interval(&[0.1, 0.5, 0.3, 0.1], 0.9), [0.5, 4.5]);
        // F = 0.04, 0.5, 0.96, 1: the 5 % tail ends in cell 1, the 95 % in cell 2.
        assert_eq!(c.interval(&[0.04, 0.46, 0.46, 0.04], 0.9), [1.5, 3.5]);
        // Exactly reaching a threshold counts (0.05 + 0.9 = 0.95 in cell 1).
        assert_eq!(c.interval(&[0.05, 0.9, 0.05, 0.0], 0.9), [0.5, 2.5]);
        let one = Cells {
            values: vec![7.0],
            log: false,
        };
        assert_eq!(one.interval(&[1.0], 0.9), [7.0, 7.0]);
    }

    #[test]
    fn the_pit_is_piecewise_uniform_within_cells() {
        let c = linear();
        let p = [0.1, 0.5, 0.3, 0.1];
        assert!(close(c.cdf(&p, 0.0), 0.0));
        assert!(close(c.cdf(&p, 0.5), 0.0));
        assert!(close(c.cdf(&p, 1.0), 0.05));
        assert!(close(c.cdf(&p, 1.5), 0.1));
        // A quarter into cell 1: 0.1 + 0.5/4.
        assert!(close(c.cdf(&p, 1.75), 0.225));
        assert!(close(c.cdf(&p, 3.0), 0.75));
        assert!(close(c.cdf(&p, 4.5), 1.0));
        assert!(close(c.cdf(&p, 9.0), 1.0));
        // Log grid: halfway in log space from √0.1 to √10 is 1, the middle cell's value.
        let log = Cells {
            values: vec![0.1, 1.0, 10.0],
            log: true,
        };
        assert!((log.cdf(&[0.2, 0.6, 0.2], 1.0) - 0.5).abs() < 1e-12);
        assert!(covers([1.5, 2.5], 2.5) && !covers([1.5, 2.5], 2.6));
    }
}
