//! A small persistent worker pool for MPPI's rollouts: threads are spawned once, when the
//! controller is built, and each tick hands them one borrowed closure, so a tick neither
//! spawns nor allocates.
//!
//! Idle workers spin for a short while (a tick follows the last one within 1 ms) and then
//! park; [`WorkerPool::run`] wakes them, runs its share on the calling thread, and waits until
//! every worker has finished. `rayon` would do the same work, but its `install`/`scope` entry
//! points make no promise about allocating per call, which `tests/mppi_alloc.rs` forbids.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::thread::{self, JoinHandle, Thread};

/// Spin iterations (about 20-50 us) before an idle worker parks.
const SPIN: u32 = 20_000;

/// The job of one [`WorkerPool::run`], lifetime erased; only dereferenced while `run` waits.
type Job = *const (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped once per job; workers run each generation once.
    generation: AtomicU64,
    /// Workers still running the current job.
    remaining: AtomicUsize,
    /// Set when a worker's job panicked (re-raised by `run`).
    panicked: AtomicBool,
    stop: AtomicBool,
    job: UnsafeCell<Option<Job>>,
}

// SAFETY: `job` is written by `run` only while no worker reads it (before the generation is
// published with Release, after every worker has reported done with Release), and read by
// workers only between those two points (after an Acquire of the generation).
unsafe impl Sync for Shared {}
// SAFETY: as above; the raw pointer inside is only a borrowed `Sync` closure.
unsafe impl Send for Shared {}

/// A fixed set of worker threads that run one closure at a time together with the caller.
pub struct WorkerPool {
    shared: Arc<Shared>,
    threads: Vec<Thread>,
    handles: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for WorkerPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WorkerPool")
            .field("workers", &self.threads.len())
            .finish()
    }
}

impl WorkerPool {
    /// A pool of `workers` threads besides the caller (`run` runs `workers + 1` shares).
    ///
    /// # Panics
    /// If the operating system cannot spawn a thread.
    pub fn new(workers: usize) -> Self {
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            remaining: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            job: UnsafeCell::new(None),
        });
        let handles: Vec<JoinHandle<()>> = (1..=workers)
            .map(|index| {
                let shared = Arc::clone(&shared);
                thread::Builder::new()
                    .name(format!("mppi-worker-{index}"))
                    .spawn(move || worker(&shared, index))
                    .expect("spawn an MPPI worker thread")
            })
            .collect();
        let threads = handles.iter().map(|h| h.thread().clone()).collect();
        Self {
            shared,
            threads,
            handles,
        }
    }

    /// Threads that run a job, the caller included.
    pub fn threads(&self) -> usize {
        self.threads.len() + 1
    }

    /// Runs `job(0)` on the calling thread and `job(1)` ... `job(workers)` on the workers, and
    /// returns when all have returned.
    ///
    /// # Panics
    /// If `job` panicked on a worker (after all have finished).
    pub fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        let s = &*self.shared;
        // SAFETY: no worker reads `job` now: the previous run waited for all of them. The
        // lifetime is erased, but the pointer is used only until the wait below ends.
        unsafe {
            *s.job.get() = Some(
                std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), Job>(job as *const _),
            );
        }
        s.remaining.store(self.threads.len(), Ordering::Relaxed);
        s.generation.fetch_add(1, Ordering::Release);
        for t in &self.threads {
            t.unpark();
        }
        let own = catch_unwind(AssertUnwindSafe(|| job(0)));
        while s.remaining.load(Ordering::Acquire) != 0 {
            std::hint::spin_loop();
        }
        // SAFETY: every worker is done with the job.
        unsafe { *s.job.get() = None };
        if let Err(payload) = own {
            std::panic::resume_unwind(payload);
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            panic!("an MPPI worker thread panicked");
        }
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.generation.fetch_add(1, Ordering::Release);
        for t in &self.threads {
            t.unpark();
        }
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

fn worker(shared: &Shared, index: usize) {
    let mut seen = 0;
    loop {
        let mut spins = 0;
        loop {
            let g = shared.generation.load(Ordering::Acquire);
            if g != seen {
                seen = g;
                break;
            }
            if spins < SPIN {
                spins += 1;
                std::hint::spin_loop();
            } else {
                // A spurious or early unpark only loops back to the check.
                thread::park();
            }
        }
        if shared.stop.load(Ordering::Acquire) {
            return;
        }
        // SAFETY: `run` published the job before the generation we acquired and keeps it
        // alive until `remaining` reaches 0.
        let job = unsafe { (*shared.job.get()).expect("a job is published with its generation") };
        // SAFETY: as above, the closure outlives this call.
        if catch_unwind(AssertUnwindSafe(|| unsafe { (*job)(index) })).is_err() {
            shared.panicked.store(true, Ordering::Relaxed);
        }
        shared.remaining.fetch_sub(1, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_share_runs_once_per_job() {
        let pool = WorkerPool::new(3);
        assert_eq!(pool.threads(), 4);
        let counts: Vec<AtomicUsize> = (0..4).map(|_| AtomicUsize::new(0)).collect();
        for _ in 0..1000 {
            pool.run(&|i| {
                counts[i].fetch_add(1, Ordering::Relaxed);
            });
        }
        for c in &counts {
            assert_eq!(c.load(Ordering::Relaxed), 1000);
        }
    }

    #[test]
    fn a_worker_panic_reaches_the_caller_and_the_pool_survives() {
        let pool = WorkerPool::new(1);
        let result = catch_unwind(AssertUnwindSafe(|| {
            pool.run(&|i| {
                if i == 1 {
                    panic!("boom");
                }
            })
        }));
        assert!(result.is_err());
        let ran = AtomicUsize::new(0);
        pool.run(&|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
