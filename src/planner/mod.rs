//! The planner of `docs/model.md` §5: probe (the paper's eq. 7) and influence
//! (eq. 10) plans over `K` stages of `hold` steps, solved by a parallel dynamic
//! program (`solvers/dp.rs`) or by enumeration (`solvers/exhaustive.rs`). No HTTP
//! here: the server calls [`Planner::plan`] from a blocking task.
//!
//! - [`request`]: the validated request ([`PlanSpec`]) and what the planner returns.
//! - [`config`]: the planner's knobs ([`PlannerConfig`]).
//! - [`planner`]: the [`Planner`], its dedicated rayon pool and pooled workspaces;
//!   [`run`]: one plan, prepared once, then search and exact re-evaluation;
//!   [`held_plan`]: a prepared plan that owns its inputs, to wait in a queue; [`scratch`]: the reusable
//!   buffers; [`budget`]: the work budget.
//! - [`plan_problem`]: what one plan works on; [`followed`]: the hypotheses it
//!   follows, exact or pruned.
//! - [`solvers`]: everything about solvers: the name a request gives ([`Solver`]),
//!   the seam a solver implements (`solvers/search.rs`), the two solvers and the
//!   list of them, which maps each name to one.
//! - [`rollout`]: the shared rollout engine (one step for many φ* at once);
//!   [`utility_rows`]: its utility rows.
//! - [`objective`], [`probe`], [`influence`], [`safety`]: the objective's terms;
//!   [`evaluate`]: the exact objective of a given plan; [`predict`]: its states.
//!
//! The modules are private: what other crates use is re-exported here by name.
//!
//! See `docs/planner.md` for the definitions, pruning rules and measurements.

mod budget;
mod config;
mod evaluate;
mod followed;
mod held_plan;
mod influence;
mod objective;
mod plan_problem;
// Named for the type it holds, so a reader finds `Planner` in `planner.rs`; private, so
// no path says `planner::planner`.
#[allow(clippy::module_inception)]
mod planner;
mod predict;
mod probe;
mod request;
mod rollout;
mod run;
mod safety;
mod scratch;
mod solvers;
mod utility_rows;

/// The work budget's constants, for benches and tests that count a plan's work.
pub use budget::{PER_BRANCH, PER_VEHICLE_PAIR};
pub use config::PlannerConfig;
pub use evaluate::Evaluation;
pub use held_plan::{HeldPlan, PlanOrder};
pub use planner::{Planner, PlannerBuildError};
pub use request::{
    EstimateKind, Feature, FeatureTerm, Information, Plan, PlanError, PlanInput, PlanMode, PlanSpec,
};
/// The safety terms, for tests that score a plan by hand.
pub use safety::{overlaps, state_cost, DEFAULT_FEASIBILITY_THRESHOLD};
pub use solvers::Solver;
