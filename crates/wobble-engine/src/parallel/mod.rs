//! Running one job on several threads, for the stages that are not ECS systems.
//!
//! A stage that splits its work hands it to [`Workers`] rather than to a thread pool of its own,
//! so that an architecture runs every stage on the same threads (two pools on two cores would
//! take turns on them).

mod crew;
mod split;

pub(crate) use crew::Crew;
pub(crate) use split::{DisjointColumns, split_front};

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// How a per-point stage splits points into tasks (`par_iter`'s batches, the crew's chunks): never fewer than this many per task, so that no task
/// costs more to hand out than to run.
pub const MIN_POINTS_PER_PIECE: usize = 512;

/// Fewest points a query must hold before a stage spreads them over threads.
pub const PARALLEL_THRESHOLD: usize = 2 * MIN_POINTS_PER_PIECE;

/// Threads that run one job on every member at once.
pub trait Workers: Sync {
    /// Members, the calling thread included.
    fn members(&self) -> usize;
    /// Calls `job(member)` for every member `0..members()`, possibly at once, and returns when
    /// all have finished.
    fn run(&self, job: &(dyn Fn(usize) + Sync));
}

/// The calling thread alone.
#[derive(Clone, Copy, Debug, Default)]
pub struct OneThread;

impl Workers for OneThread {
    fn members(&self) -> usize {
        1
    }

    fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        job(0);
    }
}

/// Bevy's compute task pool as [`Workers`], for the stages of the entity-per-point architecture,
/// whose systems already run there. One member when the pool has not been built.
#[derive(Clone, Copy, Debug, Default)]
pub struct ComputePool;

impl Workers for ComputePool {
    fn members(&self) -> usize {
        bevy_tasks::ComputeTaskPool::try_get().map_or(1, |pool| pool.thread_num().max(1))
    }

    fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        let members = self.members();
        let Some(pool) = bevy_tasks::ComputeTaskPool::try_get().filter(|_| members > 1) else {
            job(0);
            return;
        };
        pool.scope(|scope| {
            for member in 1..members {
                scope.spawn(async move { job(member) });
            }
            // The calling thread takes its own share while the pool takes the others.
            job(0);
        });
    }
}

/// Calls `work(index, item)` once for every item, the members of `workers` taking the next item
/// as they finish one (so uneven items balance out). Each item is handed to exactly one call,
/// so `work` may write to it freely; which thread does which item does not change what is
/// written.
pub fn for_each_item<T: Send>(workers: &dyn Workers, items: &mut [T], work: impl Fn(usize, &mut T) + Sync) {
    if workers.members() < 2 || items.len() < 2 {
        for (index, item) in items.iter_mut().enumerate() {
            work(index, item);
        }
        return;
    }
    // One lock per item, taken once and never contended: the counter hands each index out once.
    let items: Vec<Mutex<&mut T>> = items.iter_mut().map(Mutex::new).collect();
    let next = AtomicUsize::new(0);
    workers.run(&|_| {
        loop {
            let index = next.fetch_add(1, Ordering::Relaxed);
            let Some(item) = items.get(index) else { break };
            let mut item = item.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            work(index, &mut item);
        }
    });
}

/// Two real threads, for tests of the parallel paths: member 0 on the caller, member 1 spawned.
#[cfg(test)]
pub(crate) struct TwoThreads;

#[cfg(test)]
impl Workers for TwoThreads {
    fn members(&self) -> usize {
        2
    }

    fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        std::thread::scope(|scope| {
            scope.spawn(|| job(1));
            job(0);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_is_worked_once_whatever_the_threads() {
        crate::ecs::init_thread_pool(Some(2));
        for workers in [&OneThread as &dyn Workers, &TwoThreads, &ComputePool] {
            let mut items = vec![0u32; 1000];
            for_each_item(workers, &mut items, |index, item| *item += index as u32 + 1);
            assert!(items.iter().enumerate().all(|(i, &v)| v == i as u32 + 1));
        }
    }
}
