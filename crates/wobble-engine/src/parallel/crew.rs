//! A crew of worker threads that stay awake between the stages of a frame, for the packed
//! architecture's per-point stages.
//!
//! Why not a general pool: on the machines this engine is measured on, a sleeping thread takes
//! 0.1-0.5 ms to wake (a virtual CPU halts when idle), and a step at n = 32 is about 0.6 ms in
//! three parallel stages. Handing each stage to a sleeping pool made two threads barely faster
//! than one (`rayon::join` per stage was slower than running both halves serially). The crew's
//! workers spin for a short while after each job, so the next stage reaches them in
//! microseconds, and sleep only when no job comes (between frames, when the application does
//! other work).
//!
//! The crew belongs to one simulation, so no other work is queued on its threads: a job runs on
//! every member at once and nothing inside a job waits on anything but the job's own data.

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bevy_ecs::prelude::Resource;

/// How long an idle worker spins for the next job before it sleeps.
const SPIN_BEFORE_SLEEP: Duration = Duration::from_micros(300);
/// Spins between looks at the clock.
const SPINS_PER_CLOCK_READ: u32 = 64;

thread_local! {
    /// Whether this thread is running a crew job now.
    static IN_JOB: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with [`IN_JOB`] set.
fn in_job<R>(f: impl FnOnce() -> R) -> R {
    struct Reset(bool);
    impl Drop for Reset {
        fn drop(&mut self) {
            IN_JOB.set(self.0);
        }
    }
    let _reset = Reset(IN_JOB.replace(true));
    f()
}

/// A job as the workers see it: its lifetime erased (see [`Crew::run`] for why that is sound).
type Job = *const (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped (Release) after `job` is written; a worker runs the job of each new epoch once.
    epoch: AtomicU64,
    job: std::cell::UnsafeCell<Option<Job>>,
    /// Workers that have not finished the current job.
    running: AtomicUsize,
    /// Set when a worker's share of the current job panicked.
    panicked: AtomicBool,
    stop: AtomicBool,
    /// Workers asleep on `wake`, counted under `sleep`.
    sleepers: AtomicUsize,
    sleep: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is written only by the dispatching thread while no worker reads it (between jobs:
// `running` is zero and the epoch not yet bumped) and read by workers only after they observed
// the new epoch with Acquire ordering, which orders the write before the read.
unsafe impl Sync for Shared {}
// SAFETY: the raw job pointer is only dereferenced under the protocol above.
unsafe impl Send for Shared {}

/// Worker threads plus the calling thread, running one job on every member at once.
#[derive(Resource)]
pub(crate) struct Crew {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    /// Serialises dispatches from different threads (one job at a time).
    dispatch: Mutex<()>,
}

impl crate::parallel::Workers for Crew {
    fn members(&self) -> usize {
        Crew::members(self)
    }

    fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        Crew::run(self, job);
    }
}

impl Crew {
    /// A crew of `members` (at least one: the calling thread; `members - 1` workers are started).
    pub fn new(members: usize) -> Self {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: std::cell::UnsafeCell::new(None),
            running: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            sleepers: AtomicUsize::new(0),
            sleep: Mutex::new(()),
            wake: Condvar::new(),
        });
        let mut crew = Self {
            shared,
            workers: Vec::with_capacity(members.saturating_sub(1)),
            dispatch: Mutex::new(()),
        };
        for member in 1..members.max(1) {
            let shared = Arc::clone(&crew.shared);
            // On failure the crew built so far is dropped, which stops the workers already started.
            let worker = std::thread::Builder::new()
                .name(format!("wobble-crew-{member}"))
                .spawn(move || work(&shared, member))
                .expect("the operating system refused to start a worker thread");
            crew.workers.push(worker);
        }
        crew
    }

    /// Members, the calling thread included.
    pub fn members(&self) -> usize {
        self.workers.len() + 1
    }

    /// Runs `job(member)` for every member `0..members()` at once (member 0 on the calling
    /// thread) and returns when all have finished. A panic in any member is raised here after
    /// every member has stopped touching the job's data.
    ///
    /// A job that itself calls `run` (on any crew) gets its members run one after another on
    /// its own thread: the crew is busy with the outer job.
    pub fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        if self.workers.is_empty() || IN_JOB.get() {
            for member in 0..self.members() {
                job(member);
            }
            return;
        }
        let _one_at_a_time = self.dispatch.lock().unwrap_or_else(PoisonError::into_inner);
        let shared = &*self.shared;
        // SAFETY: the lifetime is erased only for the workers' view; this function does not
        // return (or unwind) before `running` is back to zero, that is before every worker has
        // finished calling the job, so the borrow outlives every use.
        let erased: Job = unsafe { std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), Job>(job) };
        // SAFETY: no worker reads `job` now: the previous job's `running` reached zero and the
        // epoch has not moved since.
        unsafe { *shared.job.get() = Some(erased) };
        shared.running.store(self.workers.len(), Ordering::Relaxed);
        shared.epoch.fetch_add(1, Ordering::SeqCst);
        if shared.sleepers.load(Ordering::SeqCst) > 0 {
            let _guard = shared.sleep.lock().unwrap_or_else(PoisonError::into_inner);
            shared.wake.notify_all();
        }
        let own = catch_unwind(AssertUnwindSafe(|| in_job(|| job(0))));
        let finished = || shared.running.load(Ordering::Acquire) == 0;
        if !spin_until(finished) {
            // A worker is late (the machine is oversubscribed): let it have the processor.
            while !finished() {
                std::thread::yield_now();
            }
        }
        // Read (and clear) the workers' flag before raising member 0's own panic, so that a
        // panic in both does not leave the flag set for the next job.
        let worker_panicked = shared.panicked.swap(false, Ordering::Relaxed);
        if let Err(payload) = own {
            resume_unwind(payload);
        }
        if worker_panicked {
            panic!("a crew worker panicked in a parallel stage");
        }
    }
}

impl Drop for Crew {
    fn drop(&mut self) {
        let shared = &*self.shared;
        shared.stop.store(true, Ordering::SeqCst);
        shared.epoch.fetch_add(1, Ordering::SeqCst);
        {
            let _guard = shared.sleep.lock().unwrap_or_else(PoisonError::into_inner);
            shared.wake.notify_all();
        }
        for worker in self.workers.drain(..) {
            let _ = worker.join();
        }
    }
}

impl std::fmt::Debug for Crew {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Crew").field("members", &self.members()).finish()
    }
}

/// A worker's loop: wait for a new epoch, run its share of the job, report it done.
fn work(shared: &Shared, member: usize) {
    let mut seen = 0;
    loop {
        let mut epoch = seen;
        let arrived = spin_until(|| {
            epoch = shared.epoch.load(Ordering::Acquire);
            epoch != seen
        });
        if !arrived {
            // The spin ran out: sleep until the next dispatch.
            let mut guard = shared.sleep.lock().unwrap_or_else(PoisonError::into_inner);
            shared.sleepers.fetch_add(1, Ordering::SeqCst);
            while shared.epoch.load(Ordering::SeqCst) == seen {
                guard = shared.wake.wait(guard).unwrap_or_else(PoisonError::into_inner);
            }
            shared.sleepers.fetch_sub(1, Ordering::SeqCst);
            drop(guard);
            epoch = shared.epoch.load(Ordering::Acquire);
        }
        seen = epoch;
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        // SAFETY: the new epoch was observed with Acquire, so the dispatcher's write of `job`
        // is visible, and the dispatcher keeps the job alive until `running` reaches zero.
        let job = unsafe { (*shared.job.get()).expect("a job is set before its epoch") };
        // SAFETY: as above; the pointer is valid for the whole call.
        if catch_unwind(AssertUnwindSafe(|| in_job(|| unsafe { (*job)(member) }))).is_err() {
            shared.panicked.store(true, Ordering::Relaxed);
        }
        shared.running.fetch_sub(1, Ordering::Release);
    }
}

/// Spins until `done()`, for at most [`SPIN_BEFORE_SLEEP`]; returns whether it came true.
fn spin_until(mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    loop {
        for _ in 0..SPINS_PER_CLOCK_READ {
            if done() {
                return true;
            }
            std::hint::spin_loop();
        }
        if start.elapsed() > SPIN_BEFORE_SLEEP {
            return false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::DisjointColumns;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_member_runs_each_job_once_and_sees_its_data() {
        for members in [1, 2, 3, 5] {
            let crew = Crew::new(members);
            assert_eq!(crew.members(), members);
            for round in 0..200u32 {
                let mut data = vec![0u32; members];
                let cells: Vec<AtomicU32> = data.iter().map(|_| AtomicU32::new(0)).collect();
                crew.run(&|m| {
                    cells[m].fetch_add(round + m as u32, Ordering::Relaxed);
                });
                for (d, c) in data.iter_mut().zip(&cells) {
                    *d = c.load(Ordering::Relaxed);
                }
                assert_eq!(data, (0..members as u32).map(|m| round + m).collect::<Vec<_>>());
            }
        }
    }

    #[test]
    fn sleeping_workers_wake_for_the_next_job() {
        let crew = Crew::new(2);
        let count = AtomicU32::new(0);
        for _ in 0..3 {
            std::thread::sleep(SPIN_BEFORE_SLEEP * 4);
            crew.run(&|_| {
                count.fetch_add(1, Ordering::Relaxed);
            });
        }
        assert_eq!(count.load(Ordering::Relaxed), 6);
    }

    #[test]
    fn a_panicking_member_is_reported_after_all_have_stopped() {
        let crew = Crew::new(2);
        let result = catch_unwind(AssertUnwindSafe(|| crew.run(&|m| assert_ne!(m, 1, "member one fails"))));
        assert!(result.is_err());
        // The crew still works afterwards.
        let count = AtomicU32::new(0);
        crew.run(&|_| {
            count.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(count.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn disjoint_chunks_write_every_element_once() {
        let crew = Crew::new(3);
        let (mut a, mut b) = (vec![0.0f32; 1000], vec![0.0f32; 1000]);
        let columns = DisjointColumns::new([&mut a, &mut b]);
        let chunk = 1000usize.div_ceil(crew.members());
        crew.run(&|m| {
            // SAFETY: member m alone gets chunk m.
            let [x, y] = unsafe { columns.cut(m * chunk..(m + 1) * chunk) };
            for (k, (x, y)) in x.iter_mut().zip(y).enumerate() {
                *x += (m * chunk + k) as f32;
                *y += 1.0;
            }
        });
        assert!(a.iter().enumerate().all(|(i, &x)| x == i as f32));
        assert!(b.iter().all(|&y| y == 1.0));
    }

    #[test]
    fn a_job_that_runs_a_job_runs_it_serially_instead_of_waiting_for_itself() {
        let crew = Crew::new(2);
        let count = AtomicU32::new(0);
        crew.run(&|_| {
            crew.run(&|_| {
                count.fetch_add(1, Ordering::Relaxed);
            });
        });
        assert_eq!(count.load(Ordering::Relaxed), 4);
    }

    #[test]
    fn a_panic_in_every_member_leaves_the_next_job_clean() {
        let crew = Crew::new(2);
        assert!(catch_unwind(AssertUnwindSafe(|| crew.run(&|_| panic!("every member fails")))).is_err());
        crew.run(&|_| {});
    }
}
