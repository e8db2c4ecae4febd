//! What the rollouts compute per state and hypothesis: the utility rows
//! `r_φ(s, u_R, ·)` on U^H ([`ActionTable`], the model's own, bit for bit) and, for
//! the search, their log-sum-exps in one vectorised pass ([`row_log_sums`]).

pub use crate::model::ActionTable;
use crate::numerics::{
    exp_taylor_3e16, ln_in_place, shifted_sum_exp_in_place, VectorKernel, VectorWidth,
};

/// `lse[j] = log Σ_k exp(β_j·r_jk)` of every row `j` of `rows` (`n` utilities each)
/// with `wanted[j]`, `β_j = betas[j]` (each hypothesis's rationality), at the widest
/// vector width; `rows` is left as it is (the
/// rollouts take its argmax afterwards), `sums` and `terms` are scratch.
///
/// Each row is copied and summed in place with the branch-free
/// [`exp_taylor_3e16`] (within 3e-16 of libm's), so the exp loop vectorises: four
/// lanes with AVX2, where a table-driven exp stays scalar; the logarithms of all the
/// sums are then one [`ln_in_place`] pass instead of a libm call per row.
pub fn row_log_sums(
    rows: &[f64],
    n: usize,
    wanted: &[bool],
    betas: &[f64],
    lse: &mut [f64],
    scratch: &mut RowScratch,
) {
    scratch.terms.resize(n, 0.0);
    scratch.sums.resize(wanted.len(), 1.0);
    VectorWidth::run_widest(RowLogSums {
        rows,
        n,
        wanted,
        betas,
        lse,
        terms: &mut scratch.terms,
        sums: &mut scratch.sums,
    })
}

/// [`row_log_sums`]' buffers: one row's terms, and each row's sum.
#[derive(Debug, Default)]
pub struct RowScratch {
    terms: Vec<f64>,
    sums: Vec<f64>,
}

/// [`row_log_sums`] as a [`VectorKernel`].
struct RowLogSums<'a> {
    rows: &'a [f64],
    n: usize,
    wanted: &'a [bool],
    betas: &'a [f64],
    lse: &'a mut [f64],
    terms: &'a mut [f64],
    sums: &'a mut [f64],
}

impl VectorKernel for RowLogSums<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let rows = self.rows.chunks_exact(self.n);
        let each = rows.zip(self.lse.iter_mut()).zip(self.sums.iter_mut());
        for ((((row, l), sum), &wanted), &beta) in each.zip(self.wanted).zip(self.betas) {
            if wanted {
                self.terms.copy_from_slice(row);
                (*l, *sum) = shifted_sum_exp_in_place(self.terms, beta, exp_taylor_3e16);
            } else {
                *sum = 1.0;
            }
        }
        // m + ln Σ: every sum is ≥ 1 (its largest term is exp(0)), so all are normal.
        ln_in_place(self.sums);
        for ((l, &ln_sum), &wanted) in self.lse.iter_mut().zip(&*self.sums).zip(self.wanted) {
            if wanted {
                *l += ln_sum;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_row_normalisers_match_the_reference_to_1e_15() {
        let r: Vec<f64> = (0..25)
            .map(|k| -((k as f64 - 9.3) * 0.37).powi(2) - 3.0)
            .collect();
        for beta in [0.5, 1.0, 3.0] {
            for n in [1, 3, 4, 13, 25] {
                let rows: Vec<f64> = (0..3).flat_map(|_| r[..n].iter().copied()).collect();
                let wanted = [true, false, true];
                let mut lse = [f64::NAN; 3];
                let betas = [beta; 3];
                super::row_log_sums(&rows, n, &wanted, &betas, &mut lse, &mut Default::default());
                let b = crate::numerics::log_sum_exp_reference(&r[..n], beta);
                for j in [0, 2] {
                    assert!(
                        (lse[j] - b).abs() <= 1e-15 * b.abs().max(1.0),
                        "{beta} {n}: {} vs {b}",
                        lse[j]
                    );
                }
                assert!(lse[1].is_nan(), "a row not wanted is left as it was");
                assert_eq!(&rows[..n], &r[..n], "the rows are left as they are");
            }
        }
    }
}
