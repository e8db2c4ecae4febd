//! A plan prepared once and held by value: the HTTP route refuses it before it waits
//! for its turn on the pool, then runs that same preparation on a blocking thread when
//! the turn comes, so nothing is built or resolved a second time.
//!
//! A [`PreparedPlan`] borrows its session and request; held across an `await` and
//! sent to another thread, it must own them. [`HeldPlan`] keeps the owner (the
//! planner, the session, the request) and the preparation borrowing it in one
//! `self_cell`, a safe self-referential cell.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use self_cell::self_cell;

use super::planner::Planner;
use super::request::{Plan, PlanError, PlanInput, PlanSpec};
use super::run::PreparedPlan;
use crate::model::{Session, State};

/// What a held plan plans: `spec` from `start` on `session`'s belief.
#[derive(Debug)]
pub struct PlanOrder {
    /// The session, as it was when the plan was asked for.
    pub session: Session,
    /// The state s to plan from.
    pub start: State,
    /// The validated request.
    pub spec: PlanSpec,
}

/// The owner of a held plan: its planner and its order.
struct Owner {
    planner: Arc<Planner>,
    order: PlanOrder,
}

self_cell!(
    struct Cell {
        owner: Owner,
        #[covariant]
        dependent: PreparedPlan,
    }
);

/// A plan prepared once from its own copy of the session and request:
/// [`HeldPlan::check`] refuses it, [`HeldPlan::run`] plans it. `Send`, so it can wait
/// in a queue and run on another thread.
pub struct HeldPlan(Cell);

impl HeldPlan {
    /// Prepares `order` on `planner` ([`PreparedPlan::new`]); refuses nothing.
    pub fn new(planner: Arc<Planner>, order: PlanOrder) -> Self {
        Self(Cell::new(Owner { planner, order }, |owner| {
            let order = &owner.order;
            owner
                .planner
                .prepare(&PlanInput::of(&order.session, &order.start, &order.spec))
        }))
    }

    /// [`PreparedPlan::check`]: a plan the solver will not take or over the work
    /// budget is refused, before any work.
    pub fn check(&self) -> Result<(), PlanError> {
        self.0.borrow_dependent().check()
    }

    /// Plans it ([`Planner::plan_cancellable`], without preparing again).
    pub fn run(&self, stop: &Arc<AtomicBool>) -> Result<Plan, PlanError> {
        self.0
            .borrow_owner()
            .planner
            .run(self.0.borrow_dependent(), stop)
    }
}
