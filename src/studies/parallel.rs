//! A parallel map over independent jobs on the available cores (scoped threads pulling
//! job indices from a shared counter), used by the validation ladders and the sweeps.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Applies `f` to every job on up to `available_parallelism` threads; results come back in
/// job order.
pub fn map<J: Sync, R: Send>(jobs: &[J], f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    map_on(cores(), jobs, f)
}

/// The cores of this machine (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// The same on up to `threads` threads.
pub fn map_on<J: Sync, R: Send>(threads: usize, jobs: &[J], f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let threads = threads.max(1).min(jobs.len().max(1));
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::with_capacity(jobs.len()));
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(job) = jobs.get(j) else { break };
                let r = f(job);
                results.lock().expect("no panics while locked").push((j, r));
            });
        }
    });
    let mut v = results.into_inner().expect("threads joined");
    v.sort_by_key(|(j, _)| *j);
    v.into_iter().map(|(_, r)| r).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_come_back_in_job_order() {
        let jobs: Vec<u64> = (0..50).collect();
        assert_eq!(super::map(&jobs, |j| j * j), jobs.iter().map(|j| j * j).collect::<Vec<_>>());
    }
}
