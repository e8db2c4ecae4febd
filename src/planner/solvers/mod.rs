//! The solvers, one file each, and which [`Search`] answers each [`Solver`] a
//! request can name: a new solver is its file, its `mod` line and arm here, and its
//! variant in [`crate::planner::solver`] (which the request types name, so it stays
//! a leaf below the solvers, which read the request).

pub mod dp;
pub mod exhaustive;

use self::dp::Dp;
use self::exhaustive::Exhaustive;
use crate::planner::search::Search;
use crate::planner::solver::Solver;

/// The implementation of `solver`.
pub fn search_for(solver: Solver) -> &'static dyn Search {
    match solver {
        Solver::Dp => &Dp,
        Solver::Exhaustive => &Exhaustive,
    }
}
