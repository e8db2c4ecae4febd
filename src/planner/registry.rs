//! Which [`Search`] answers each [`Solver`] a request can name: registering a new
//! solver is its variant in [`super::solver`] and one arm here.

use super::dp::Dp;
use super::exhaustive::Exhaustive;
use super::search::Search;
use super::solver::Solver;

/// The implementation of `solver`.
pub fn search_for(solver: Solver) -> &'static dyn Search {
    match solver {
        Solver::Dp => &Dp,
        Solver::Exhaustive => &Exhaustive,
    }
}
