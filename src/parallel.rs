//! Work done once for many threads, without deadlocking rayon's pool.
//!
//! A value behind a `OnceLock` whose initialiser uses rayon (the built-in hand's surface nets, a
//! demo's interface, a pair's files loaded side by side) can hang the process when it is asked
//! for from rayon's workers: the initialising worker, waiting for its own parallel work, steals
//! another job, and that job waits for the same `OnceLock` on the same thread (or every worker
//! ends up waiting for it while its parallel work sits in the queue). [`isolated`] runs the
//! initialiser on a thread and a pool of its own, which take no other job, while the caller
//! blocks without stealing: every waiter then only waits for work that is running.

/// The cores this process may use (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|c| c.get()).unwrap_or(1)
}

/// A thread count of 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("must be at least 1")]
pub struct NoThreads;

/// The worker threads to start when `requested` are asked for on `cores` cores: at most one a
/// core. More only slow the work down (thousands of them make no progress at all), and results
/// never depend on the count. `Err` for 0.
pub fn useful_threads(requested: usize, cores: usize) -> Result<usize, NoThreads> {
    match requested {
        0 => Err(NoThreads),
        n => Ok(n.min(cores.max(1))),
    }
}

/// `f()` on a new thread in a new rayon pool as large as the caller's, the caller blocked until
/// it returns (a panic in `f` goes on in the caller).
pub fn isolated<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    let threads = rayon::current_num_threads();
    let result = std::thread::scope(|s| {
        s.spawn(move || match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(pool) => pool.install(f),
            // No pool (threads could not be spawned): run it here, on one thread.
            Err(_) => match rayon::ThreadPoolBuilder::new().num_threads(1).use_current_thread().build() {
                Ok(pool) => pool.install(f),
                Err(_) => f(),
            },
        })
        .join()
    });
    result.unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

#[cfg(test)]
mod tests {
    use super::isolated;
    use std::sync::{mpsc, Arc, OnceLock};
    use std::time::Duration;

    /// The hang CI met: a worker initialising a value waits for half of its parallel work, which
    /// another worker stole, and meanwhile takes a job that asks for the same value; with the
    /// initialiser run in place that job waits forever on its own thread. Timed with sleeps so
    /// that the steal and the job arrive in that order; isolated, it finishes.
    #[test]
    fn a_worker_that_initialises_takes_no_job_that_waits_for_it() {
        let ms = |n| std::thread::sleep(Duration::from_millis(n));
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let pool = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap());
            let cell = Arc::new(OnceLock::<u32>::new());
            let init = || {
                isolated(|| {
                    rayon::join(|| ms(10), || ms(150));
                    1
                })
            };
            // A job queued from outside the pool while the value is being initialised.
            let (pool2, cell2) = (pool.clone(), cell.clone());
            let late = std::thread::spawn(move || {
                ms(40);
                let (t, r) = mpsc::channel();
                pool2.spawn(move || t.send(*cell2.get_or_init(|| 2)).unwrap_or(()));
                r.recv().ok()
            });
            let got = pool.install(|| rayon::join(|| *cell.get_or_init(init), || ms(5)).0);
            tx.send((got, late.join().ok().flatten())).unwrap_or(());
        });
        let got = rx.recv_timeout(Duration::from_secs(30)).expect("deadlocked: a job waited for its own worker");
        assert_eq!(got, (1, Some(1)));
    }

    #[test]
    fn a_panic_in_the_initialiser_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| isolated(|| -> u32 { panic!("bad input") }));
        assert!(r.is_err());
    }

    #[test]
    fn threads_are_capped_at_the_cores() {
        use super::useful_threads;
        assert_eq!(useful_threads(100_000, 2), Ok(2));
        assert_eq!(useful_threads(1, 8), Ok(1));
        assert_eq!(useful_threads(3, 0), Ok(1));
        assert!(useful_threads(0, 4).unwrap_err().to_string().contains("at least 1"));
    }

    #[test]
    fn the_pool_is_as_large_as_the_callers() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        assert_eq!(pool.install(|| isolated(rayon::current_num_threads)), 3);
    }
}
