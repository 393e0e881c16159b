//! Rayon's workers kept awake across a short serial stretch between two parallel ones.
//!
//! A worker with nothing to do spins for some tens of microseconds, then parks. Woken again,
//! the kernel places it on an idle CPU — but in a virtual machine a halted virtual CPU counts
//! as preempted, not idle, so the worker is often queued behind the thread that woke it and
//! runs when that thread is done. A fresh `sins fit` lost its second core that way in about
//! half the runs: the unwrapped data's normal equations were summed on one thread (≈ 2.7 ms
//! against ≈ 1.7 ms on two). [`keep_awake`] bridges such a stretch: as many workers as the
//! next parallel work will use spin in a job that runs it the moment it is posted.

use std::time::{Duration, Instant};

/// Keeps `workers` of rayon's workers busy until each has run a job posted after this call, or
/// `limit` has passed. Call it as a parallel stretch ends, before serial work whose end posts
/// parallel jobs for that many workers: they are still awake then, and take those jobs without
/// being woken.
///
/// The cost is at most `limit` of spinning on `workers` cores, and next to nothing when the
/// parallel work comes; the results do not change (the jobs run as they would, just sooner).
pub(crate) fn keep_awake(workers: usize, limit: Duration) {
    for _ in 0..workers {
        rayon::spawn(move || spin_until_work(limit));
    }
}

/// Runs pending rayon jobs as soon as there are some, and returns once one has run or after
/// `limit`.
fn spin_until_work(limit: Duration) {
    let start = Instant::now();
    while start.elapsed() < limit {
        match rayon::yield_now() {
            Some(rayon::Yield::Executed) | None => return,
            Some(rayon::Yield::Idle) => std::hint::spin_loop(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn parallel_work_after_the_stretch_runs_and_the_standby_ends() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        pool.install(|| {
            keep_awake(2, Duration::from_millis(200));
            // The jobs posted after the call run (some inside the standby), exactly once each.
            let ran = AtomicUsize::new(0);
            rayon::scope(|s| {
                for _ in 0..8 {
                    s.spawn(|_| {
                        ran.fetch_add(1, Ordering::Relaxed);
                    });
                }
            });
            assert_eq!(ran.load(Ordering::Relaxed), 8);
        });
        // With no work the standby gives up after its limit: the pool is free again.
        pool.install(|| keep_awake(2, Duration::from_millis(1)));
        let start = Instant::now();
        assert_eq!(pool.install(|| rayon::join(|| 1, || 2)), (1, 2));
        assert!(start.elapsed() < Duration::from_secs(5));
    }
}
