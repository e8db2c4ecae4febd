//! [`Solver`]: the name of the search a plan request asks for, also the wire's type.
//! A leaf without the list of solvers: the request types name it, the solvers read
//! the request types, so the list and everything that reads it (the names, the
//! lookups, the serde and OpenAPI forms) are in [`super`], above both.

/// The search a plan request names (`solver`, default `dp`): the wire name of one of
/// [`super::ALL`]. Made only by [`super::by_name`] (which
/// deserialising goes through) and as the constants below, which a test holds to the
/// list, so that [`super::Solvers::get`] finds every `Solver`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Solver(&'static str);

#[allow(non_upper_case_globals)]
impl Solver {
    /// `dp`, the parallel dynamic program, for callers that name it in code.
    pub const Dp: Self = Self("dp");
    /// `exhaustive`, every sequence of U^R^K, for callers that name it in code.
    pub const Exhaustive: Self = Self("exhaustive");

    /// The listed solver named `name` (`name` is its [`super::Listed::NAME`]).
    pub(super) const fn listed(name: &'static str) -> Self {
        Self(name)
    }

    /// The wire name.
    pub const fn name(self) -> &'static str {
        self.0
    }
}

impl Default for Solver {
    /// `dp`.
    fn default() -> Self {
        Self::Dp
    }
}
