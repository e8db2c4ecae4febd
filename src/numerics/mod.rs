//! The vector math under the likelihoods, the belief update and the planner's search:
//! `exp`, `ln`, log-sum-exp, reductions in lanes and Gaussian sums on a grid.
//!
//! Each function has a scalar reference beside its fast path: libm's `exp` and `ln`
//! and the sequential [`log_sum_exp_reference`] are what the fast paths are tested
//! against. The fast paths are branch-free and written in [`LANES`] independent
//! partial results so that the compiler vectorises them; they are `#[inline(always)]`
//! so that they compile into whichever kernel calls them, at that kernel's vector
//! width. The choice of width is made in one place, [`VectorWidth`]: a kernel that
//! implements [`VectorKernel`] runs compiled for AVX2 where the CPU has it.
//!
//! Nothing here knows about the model: the model and the planner import this module,
//! never the other way round.

mod dispatch;
mod exp;
mod gaussian_on_grid;
mod lanes;
mod ln;
mod log_sum_exp;

pub use dispatch::{VectorKernel, VectorWidth};
pub use exp::{exp_signed, exp_taylor_3e16, EXP_TAYLOR_FLOOR};
pub use gaussian_on_grid::GaussianOnGrid;
pub use lanes::{
    dot_in_lanes, exp_shifted_by_max, geometric_dot, geometric_fill, max_scaled_in_lanes,
    sum_in_lanes, LANES,
};
pub use ln::{ln_in_place, ln_normal};
pub use log_sum_exp::{
    log_sum_exp_in_lanes, log_sum_exp_in_place, log_sum_exp_reference, shifted_sum_exp_in_place,
};
