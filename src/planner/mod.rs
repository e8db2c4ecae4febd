//! The planner of SPEC §5: probe (the paper's eq. 7) and influence (eq. 10) plans
//! over `K` stages of `hold` steps, solved by a parallel dynamic program ([`dp`]) or
//! by enumeration ([`exhaustive`]). No HTTP here: the server calls [`Planner::plan`]
//! from a blocking task.
//!
//! - [`request`]: the validated request ([`PlanSpec`]) and what the planner returns.
//! - [`rollout`]: the shared rollout engine (one step for many φ* at once).
//! - [`probe`], [`influence`], [`safety`]: the objective's terms.
//! - [`dp`], [`exhaustive`]: the two solvers; [`pool`]: the dedicated rayon pool and
//!   per-thread scratch; [`budget`]: the work budget.
//!
//! See `docs/planner.md` for the definitions, pruning rules and measurements.

pub mod budget;
pub mod dp;
pub mod exhaustive;
pub mod influence;
pub mod kernel;
pub mod objective;
pub mod pool;
pub mod probe;
pub mod request;
pub mod rollout;
pub mod safety;

pub use pool::{Planner, PlannerConfig};
pub use request::{
    Estimate, FeatureTerm, InfluenceFeature, Information, Mode, Plan, PlanError, PlanInput,
    PlanSpec, Solver,
};
