//! The planner of `docs/model.md` §5: probe (the paper's eq. 7) and influence
//! (eq. 10) plans over `K` stages of `hold` steps, solved by a parallel dynamic
//! program ([`solvers::dp`]) or by enumeration ([`solvers::exhaustive`]). No HTTP here: the server
//! calls [`Planner::plan`] from a blocking task.
//!
//! - [`request`]: the validated request ([`PlanSpec`]) and what the planner returns.
//! - [`config`]: the planner's knobs ([`PlannerConfig`]).
//! - [`pool`]: the [`Planner`], its dedicated rayon pool and pooled workspaces;
//!   [`run`]: one plan, search then exact re-evaluation; [`scratch`]: the reusable
//!   buffers; [`budget`]: the work budget.
//! - [`problem`]: what one plan works on; [`followed`]: the hypotheses it follows,
//!   exact or pruned.
//! - [`search`]: the solver seam ([`search::Search`]); [`solvers`]: the two
//!   solvers and their list, which maps each [`Solver`], the name a request gives
//!   ([`solver`]), to one.
//! - [`rollout`]: the shared rollout engine (one step for many φ* at once);
//!   [`kernel`]: its utility rows.
//! - [`objective`], [`probe`], [`influence`], [`safety`]: the objective's terms;
//!   [`evaluate`]: the exact objective of a given plan; [`predict`]: its states.
//!
//! See `docs/planner.md` for the definitions, pruning rules and measurements.

pub mod budget;
pub mod config;
pub mod evaluate;
pub mod followed;
pub mod influence;
pub mod kernel;
pub mod objective;
pub mod pool;
pub mod predict;
pub mod probe;
pub mod problem;
pub mod request;
pub mod rollout;
pub mod run;
pub mod safety;
pub mod scratch;
pub mod search;
pub mod solver;
pub mod solvers;

pub use config::PlannerConfig;
pub use evaluate::Evaluation;
pub use pool::{Planner, PlannerBuildError};
pub use request::{
    EstimateKind, Feature, FeatureTerm, Information, Plan, PlanError, PlanInput, PlanMode, PlanSpec,
};
pub use solver::Solver;
