//! [`Solver`]: the searches a plan request can name, also the wire's type. A leaf:
//! the request types name it without importing the solvers ([`super::solvers`]
//! maps each to its implementation).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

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
