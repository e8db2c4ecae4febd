//! The planner's reusable scratch memory: each pool thread's buffers
//! ([`ThreadScratch`]) and the buffers of one plan in flight ([`Workspace`]).
//!
//! Every buffer is overwritten before it is read, so nothing a plan leaves behind,
//! not even a plan that panicked half-way, reaches the next one. That is why a lock
//! poisoned by such a panic is simply taken over ([`ThreadScratches::lock`]): refusing
//! it would only turn every later plan on that thread into an error.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use super::rollout::{RolloutSet, StepScratch};

/// One pool thread's buffers.
#[derive(Debug, Default)]
pub struct ThreadScratch {
    /// The buffers of [`super::rollout::step`], with this thread's counters.
    pub step: StepScratch,
    /// The scratch set of [`super::rollout::expand`].
    pub tmp: RolloutSet,
    /// Sets reused along one sequence: the exhaustive solver's depth-first stack
    /// (one per stage), the exact evaluation's current and next stage.
    pub stack: Vec<RolloutSet>,
    /// Test only: the next exact evaluation on this scratch panics while it holds
    /// the lock, as a bug would.
    #[cfg(test)]
    pub panic_once: bool,
}

/// One [`ThreadScratch`] per thread of the planner's pool, indexed by rayon's
/// thread index.
#[derive(Debug, Default)]
pub struct ThreadScratches(Vec<Mutex<ThreadScratch>>);

impl ThreadScratches {
    /// Grows to at least `threads` scratches.
    pub fn ensure(&mut self, threads: usize) {
        if self.0.len() < threads {
            self.0.resize_with(threads, Default::default);
        }
    }

    /// The scratch of pool thread `t`, also when a panicking plan poisoned its lock
    /// (see the module's doc).
    pub fn lock(&self, t: usize) -> MutexGuard<'_, ThreadScratch> {
        self.0[t].lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Whether a panic poisoned the lock of thread `t`'s scratch.
    #[cfg(test)]
    pub fn is_poisoned(&self, t: usize) -> bool {
        self.0[t].is_poisoned()
    }

    /// The scratch of the calling pool thread (thread 0 outside a pool).
    pub fn current(&self) -> MutexGuard<'_, ThreadScratch> {
        self.lock(rayon::current_thread_index().unwrap_or(0))
    }

    /// Utility rows computed so far on all threads ([`StepScratch::rows_computed`]).
    pub fn rows_computed(&mut self) -> u64 {
        self.each().map(|t| t.step.rows_computed).sum()
    }

    /// Branch steps taken so far on all threads ([`StepScratch::branch_steps`]).
    pub fn branch_steps(&mut self) -> u64 {
        self.each().map(|t| t.step.branch_steps).sum()
    }

    /// Makes every thread's rollouts watch `stop` (`None`: watch nothing).
    pub fn watch(&mut self, stop: Option<&Arc<AtomicBool>>) {
        for t in self.each() {
            t.step.stop = stop.cloned();
        }
    }

    fn each(&mut self) -> impl Iterator<Item = &mut ThreadScratch> {
        self.0
            .iter_mut()
            .map(|m| m.get_mut().unwrap_or_else(PoisonError::into_inner))
    }
}

/// The buffers of one plan in flight that every solver shares, reused by the next
/// (a solver's own buffers are its own).
#[derive(Debug, Default)]
pub struct Workspace {
    /// One scratch per thread of the planner's pool.
    pub threads: ThreadScratches,
    /// The root of the exact rollouts.
    pub exact_root: RolloutSet,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lock_poisoned_by_a_panic_is_taken_over() {
        let mut scratches = ThreadScratches::default();
        scratches.ensure(1);
        let poisoned = std::thread::scope(|s| {
            s.spawn(|| {
                let _held = scratches.lock(0);
                panic!("a plan panics holding its scratch");
            })
            .join()
            .is_err()
        });
        assert!(poisoned && scratches.is_poisoned(0));
        scratches.lock(0).step.rows_computed += 1;
        assert_eq!(scratches.rows_computed(), 1);
    }
}
