//! The solvers a request can name ([`Solver`], also the wire's) and which
//! [`Search`] answers each: registering a new solver is one variant and one arm here.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::dp::Dp;
use super::exhaustive::Exhaustive;
use super::search::Search;

/// The search a plan request names (`solver`, default `dp`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// The parallel dynamic program.
    #[default]
    Dp,
    /// Every sequence of U^R^K, for checking; refused past a configured size.
    Exhaustive,
}

/// The implementation of `solver`.
pub fn search_for(solver: Solver) -> &'static dyn Search {
    match solver {
        Solver::Dp => &Dp,
        Solver::Exhaustive => &Exhaustive,
    }
}
