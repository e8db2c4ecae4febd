//! [`PlanQueue`]: the planner's pool, one plan at a time, in turns shared fairly
//! between tenants.
//!
//! Plans sharing the pool do not share it fairly: rayon's workers take the tasks of
//! the plans already running before a newly injected plan's, so each parallel
//! section of a plan waits behind one of every plan in the pool, and six 7 s plans
//! kept a 120 ms plan of another tenant waiting past its request timeout. So one
//! plan at a time has the pool (and all its threads), and the plans waiting for it
//! are served round-robin by tenant: a tenant that starts waiting joins the back of
//! the ring, and the tenant whose plan ends rejoins it at the back if it has more
//! waiting. A plan therefore waits for at most the plan running and one plan of
//! each tenant ahead of it in the ring, however many those tenants send. Each tenant holds at most `--max-plans-per-tenant` plans admitted,
//! running or waiting, so that no tenant fills `--max-queued-plans` alone.

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use parking_lot::Mutex;
use tokio::sync::oneshot;

use crate::server::Tenant;

/// The plans admitted, which of them has the pool, and the order of the rest.
#[derive(Debug)]
pub(crate) struct PlanQueue {
    inner: Mutex<Inner>,
    per_tenant: usize,
}

#[derive(Debug, Default)]
struct Inner {
    /// The tenant whose plan has the pool now.
    running: Option<Tenant>,
    /// Tenants with plans waiting, next first; never the running plan's tenant.
    ring: VecDeque<Tenant>,
    /// Tenants with plans admitted: how many, and those waiting in arrival order.
    tenants: HashMap<Tenant, Admitted>,
    /// The next plan's ticket.
    next_ticket: u64,
}

#[derive(Debug, Default)]
struct Admitted {
    /// Running or waiting.
    plans: usize,
    waiting: VecDeque<Waiter>,
}

#[derive(Debug)]
struct Waiter {
    ticket: u64,
    /// Told when the plan gets the pool.
    wake: oneshot::Sender<()>,
}

/// A tenant holds its limit of admitted plans (the limit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct TenantFull(pub(crate) usize);

impl PlanQueue {
    /// A queue that admits at most `per_tenant` plans of each tenant (at least one).
    pub(crate) fn new(per_tenant: usize) -> Self {
        Self {
            inner: Mutex::default(),
            per_tenant: per_tenant.max(1),
        }
    }

    /// Admits a plan of `tenant`, or refuses it when the tenant holds its limit.
    /// The plan waits for the pool in [`Admission::turn`]; dropping the admission
    /// leaves the queue (or gives the pool to the next plan).
    pub(crate) fn admit(self: &Arc<Self>, tenant: &Tenant) -> Result<Admission, TenantFull> {
        let mut inner = self.inner.lock();
        let inner = &mut *inner;
        let admitted = inner.tenants.entry(tenant.clone()).or_default();
        if admitted.plans >= self.per_tenant {
            return Err(TenantFull(self.per_tenant));
        }
        admitted.plans += 1;
        let ticket = inner.next_ticket;
        inner.next_ticket += 1;
        let wake = if inner.running.is_none() && inner.ring.is_empty() {
            inner.running = Some(tenant.clone());
            None
        } else {
            let (wake, woken) = oneshot::channel();
            let joins = admitted.waiting.is_empty() && inner.running.as_ref() != Some(tenant);
            admitted.waiting.push_back(Waiter { ticket, wake });
            if joins {
                inner.ring.push_back(tenant.clone());
            }
            Some(woken)
        };
        Ok(Admission {
            queue: Arc::clone(self),
            tenant: tenant.clone(),
            ticket,
            wake,
        })
    }

    /// Plans waiting for the pool, all tenants.
    #[cfg(test)]
    fn waiting(&self) -> usize {
        let inner = self.inner.lock();
        inner.tenants.values().map(|a| a.waiting.len()).sum()
    }

    /// Gives the pool to the next tenant of the ring, if any.
    fn dispatch(inner: &mut Inner) {
        debug_assert!(inner.running.is_none());
        let Some(tenant) = inner.ring.pop_front() else {
            return;
        };
        let waiter = inner
            .tenants
            .get_mut(&tenant)
            .and_then(|a| a.waiting.pop_front())
            .expect("a tenant in the ring has a plan waiting");
        inner.running = Some(tenant);
        // The receiver lives as long as its admission, which leaves the queue
        // before it goes: the send cannot fail.
        let _ = waiter.wake.send(());
    }
}

/// One admitted plan: waiting for the pool, then holding it until dropped.
#[derive(Debug)]
pub(crate) struct Admission {
    queue: Arc<PlanQueue>,
    tenant: Tenant,
    ticket: u64,
    wake: Option<oneshot::Receiver<()>>,
}

impl Admission {
    /// Waits until this plan has the pool. Cancel-safe: dropped while waiting, the
    /// admission still leaves the queue (or passes on the pool) when it is dropped.
    pub(crate) async fn turn(&mut self) {
        if let Some(woken) = self.wake.as_mut() {
            // An error would mean the queue dropped the waiter without a turn.
            let _ = woken.await;
            self.wake = None;
        }
    }
}

impl Drop for Admission {
    fn drop(&mut self) {
        let mut inner = self.queue.inner.lock();
        let inner = &mut *inner;
        let Some(admitted) = inner.tenants.get_mut(&self.tenant) else {
            debug_assert!(false, "an admitted plan's tenant is counted");
            return;
        };
        admitted.plans -= 1;
        let position = admitted
            .waiting
            .iter()
            .position(|w| w.ticket == self.ticket);
        let had_pool = match position {
            Some(i) => {
                admitted.waiting.remove(i);
                if admitted.waiting.is_empty() {
                    inner.ring.retain(|t| t != &self.tenant);
                }
                false
            }
            None => true,
        };
        let more = !admitted.waiting.is_empty();
        if admitted.plans == 0 {
            inner.tenants.remove(&self.tenant);
        }
        if had_pool {
            inner.running = None;
            if more {
                inner.ring.push_back(self.tenant.clone());
            }
            PlanQueue::dispatch(inner);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether `admission` has the pool now.
    fn has_turn(admission: &mut Admission) -> bool {
        match admission.wake.as_mut() {
            None => true,
            Some(woken) => match woken.try_recv() {
                Ok(()) => {
                    admission.wake = None;
                    true
                }
                Err(_) => false,
            },
        }
    }

    /// The order in which `admissions` get the pool, each dropped (its plan done)
    /// as soon as it has it.
    fn order(mut admissions: Vec<(&'static str, Admission)>) -> Vec<&'static str> {
        let mut served = Vec::new();
        while !admissions.is_empty() {
            let i = admissions
                .iter_mut()
                .position(|(_, a)| has_turn(a))
                .expect("one plan has the pool");
            let (name, admission) = admissions.remove(i);
            served.push(name);
            drop(admission);
        }
        served
    }

    #[test]
    fn a_tenant_waits_for_at_most_one_plan_of_each_other_tenant() {
        let queue = Arc::new(PlanQueue::new(16));
        let (a, b, c) = (Tenant::new("a"), Tenant::new("b"), Tenant::new("c"));
        let mut admissions = Vec::new();
        for name in ["a1", "a2", "a3", "a4", "a5", "a6"] {
            admissions.push((name, queue.admit(&a).unwrap()));
        }
        admissions.push(("c1", queue.admit(&c).unwrap()));
        admissions.push(("b1", queue.admit(&b).unwrap()));
        admissions.push(("c2", queue.admit(&c).unwrap()));
        assert_eq!(queue.waiting(), 8, "one plan has the pool");
        assert_eq!(
            order(admissions),
            ["a1", "c1", "b1", "a2", "c2", "a3", "a4", "a5", "a6"]
        );
        assert_eq!(queue.inner.lock().tenants.len(), 0, "nothing is left held");
    }

    #[test]
    fn a_tenant_that_comes_back_joins_the_back_of_the_ring() {
        let queue = Arc::new(PlanQueue::new(16));
        let (a, b, c) = (Tenant::new("a"), Tenant::new("b"), Tenant::new("c"));
        let mut a1 = queue.admit(&a).unwrap();
        let a2 = queue.admit(&a).unwrap();
        let mut c1 = queue.admit(&c).unwrap();
        let mut b1 = queue.admit(&b).unwrap();
        assert!(has_turn(&mut a1));
        drop(a1);
        // c1 has the pool; b is next, then a. b sends another plan while its first
        // runs: that one waits behind a.
        assert!(has_turn(&mut c1));
        drop(c1);
        assert!(has_turn(&mut b1));
        let b2 = queue.admit(&b).unwrap();
        drop(b1);
        assert_eq!(order(vec![("a2", a2), ("b2", b2)]), ["a2", "b2"]);
    }

    #[test]
    fn a_plan_that_gives_up_waiting_leaves_the_queue_and_one_with_the_pool_passes_it_on() {
        let queue = Arc::new(PlanQueue::new(16));
        let (a, b) = (Tenant::new("a"), Tenant::new("b"));
        let a1 = queue.admit(&a).unwrap();
        let b1 = queue.admit(&b).unwrap();
        let mut a2 = queue.admit(&a).unwrap();
        drop(b1);
        assert_eq!(queue.waiting(), 1);
        assert!(
            queue.inner.lock().ring.is_empty(),
            "a is running: not in the ring"
        );
        drop(a1);
        assert!(has_turn(&mut a2));
        drop(a2);
        let inner = queue.inner.lock();
        assert!(inner.running.is_none() && inner.ring.is_empty() && inner.tenants.is_empty());
    }

    #[test]
    fn a_tenant_holds_at_most_its_limit_of_plans_and_others_are_still_admitted() {
        let queue = Arc::new(PlanQueue::new(2));
        let (a, b) = (Tenant::new("a"), Tenant::new("b"));
        let a1 = queue.admit(&a).unwrap();
        let _a2 = queue.admit(&a).unwrap();
        assert_eq!(queue.admit(&a).unwrap_err(), TenantFull(2));
        let _b1 = queue.admit(&b).expect("another tenant is admitted");
        drop(a1);
        let _a3 = queue.admit(&a).expect("a place was freed");
    }
}
