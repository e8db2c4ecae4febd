//! Which [`Search`] answers each [`Solver`] a request can name: registering a new
//! solver is one arm here.

use super::dp::Dp;
use super::exhaustive::Exhaustive;
use super::request::Solver;
use super::search::Search;

/// The implementation of `solver`.
pub fn search_for(solver: Solver) -> &'static dyn Search {
    match solver {
        Solver::Dp => &Dp,
        Solver::Exhaustive => &Exhaustive,
    }
}
