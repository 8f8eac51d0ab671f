//! `Crew`: a fixed group of worker threads that run one short job per round, for loops too
//! fine-grained for a general-purpose pool.
//!
//! `VecEnv::step` of physics-only environments does a few microseconds of work per call. A rayon
//! pool parks the calling thread on every call and its workers fall asleep between calls, so the
//! round trip (wake a worker, wake the caller) costs more than the work. A crew keeps that short:
//! the caller runs part 0 of the job itself while the workers run parts 1..n, everyone spins
//! briefly for the next round before parking, and the caller spins (then yields) until the
//! workers are done. Each round's job is borrowed from the caller's stack; [`Crew::run`] returns
//! only after every worker has finished with it, which is what makes the borrow sound.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long a thread spins for a new round (a worker) or for the workers to finish (the caller)
/// before it parks or yields: long enough to span back-to-back rounds, short enough not to hold
/// a core while the caller does something else between rounds (e.g. policy inference).
const SPIN: Duration = Duration::from_micros(30);

/// Spins until `ready()` or until `SPIN` has passed; whether it became ready.
fn spin_until(ready: impl Fn() -> bool) -> bool {
    let start = Instant::now();
    let mut k = 0u32;
    loop {
        if ready() {
            return true;
        }
        std::hint::spin_loop();
        k = k.wrapping_add(1);
        if k.is_multiple_of(64) && start.elapsed() > SPIN {
            return false;
        }
    }
}

/// A round's job, type-erased: `job(part)` for part in `1..=workers`.
#[derive(Clone, Copy)]
struct JobPtr(*const (dyn Fn(usize) + Sync));

// SAFETY: the pointer is only dereferenced by workers during a round, while the caller keeps the
// job alive (it waits for every worker in `Crew::run`), and the job is `Sync`.
unsafe impl Send for JobPtr {}

struct Shared {
    /// Bumped by the caller to start a round.
    round: AtomicU64,
    /// Workers done with the current round.
    done: AtomicUsize,
    job: Mutex<Option<JobPtr>>,
    panicked: AtomicBool,
    stop: AtomicBool,
}

/// `workers` threads plus the calling thread.
pub struct Crew {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
}

impl Crew {
    /// A crew of `workers` threads named `<name>-<k>`.
    pub fn new(workers: usize, name: &str) -> std::io::Result<Crew> {
        let shared = Arc::new(Shared {
            round: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            job: Mutex::new(None),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let mut handles = Vec::with_capacity(workers);
        for k in 0..workers {
            let s = shared.clone();
            handles.push(
                std::thread::Builder::new()
                    .name(format!("{name}-{k}"))
                    .spawn(move || work(&s, k + 1))?,
            );
        }
        Ok(Crew { shared, handles })
    }

    /// Parts per round: the workers and the caller.
    pub fn parts(&self) -> usize {
        self.handles.len() + 1
    }

    /// Runs `job(part)` for every part in `0..self.parts()`, part 0 on the calling thread, and
    /// returns when all are done. A panic in a worker's part panics here.
    pub fn run(&self, job: &(dyn Fn(usize) + Sync)) {
        let workers = self.handles.len();
        if workers == 0 {
            job(0);
            return;
        }
        // SAFETY (lifetime erasure): workers use the pointer only until they count themselves
        // done, and this function does not return before all have.
        let erased: JobPtr = JobPtr(unsafe {
            std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync)>(
                job as *const _,
            )
        });
        *self.shared.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(erased);
        self.shared.done.store(0, Ordering::Relaxed);
        self.shared.round.fetch_add(1, Ordering::Release);
        for h in &self.handles {
            h.thread().unpark();
        }
        let mine = catch_unwind(AssertUnwindSafe(|| job(0)));
        let finished = || self.shared.done.load(Ordering::Acquire) >= workers;
        while !spin_until(finished) {
            std::thread::yield_now();
        }
        *self.shared.job.lock().unwrap_or_else(|e| e.into_inner()) = None;
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if self.shared.panicked.swap(false, Ordering::Relaxed) {
            panic!("a crew worker panicked in its part of the job");
        }
    }
}

fn work(s: &Shared, part: usize) {
    let mut seen = 0u64;
    loop {
        let woken = || s.stop.load(Ordering::Acquire) || s.round.load(Ordering::Acquire) != seen;
        while !spin_until(woken) {
            // The caller unparks after bumping the round; a token left by an unpark that came
            // first makes this return at once, so no round is missed.
            std::thread::park();
        }
        if s.stop.load(Ordering::Acquire) {
            return;
        }
        seen = s.round.load(Ordering::Acquire);
        let job = *s.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(JobPtr(f)) = job {
            // SAFETY: see `JobPtr`; the caller waits for this worker's `done`.
            let f: &(dyn Fn(usize) + Sync) = unsafe { &*f };
            if catch_unwind(AssertUnwindSafe(|| f(part))).is_err() {
                s.panicked.store(true, Ordering::Relaxed);
            }
        }
        s.done.fetch_add(1, Ordering::AcqRel);
    }
}

impl Drop for Crew {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for h in &self.handles {
            h.thread().unpark();
        }
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_part_runs_once_per_round_over_many_rounds() {
        let crew = Crew::new(3, "test-crew").unwrap();
        assert_eq!(crew.parts(), 4);
        let counts: Vec<AtomicU32> = (0..4).map(|_| AtomicU32::new(0)).collect();
        for round in 0..2000u32 {
            crew.run(&|part| {
                counts[part].fetch_add(1, Ordering::Relaxed);
            });
            for c in &counts {
                assert_eq!(c.load(Ordering::Relaxed), round + 1);
            }
        }
    }

    #[test]
    fn parts_write_disjoint_chunks_through_a_borrowed_job() {
        let crew = Crew::new(1, "test-crew").unwrap();
        let chunks: Vec<Mutex<Vec<u64>>> = (0..2).map(|_| Mutex::new(vec![0; 1000])).collect();
        for r in 1..=50u64 {
            crew.run(&|part| {
                for (i, x) in chunks[part].lock().unwrap().iter_mut().enumerate() {
                    *x += r * (part as u64 * 1000 + i as u64);
                }
            });
        }
        let tri = 50 * 51 / 2;
        for (part, c) in chunks.iter().enumerate() {
            for (i, &x) in c.lock().unwrap().iter().enumerate() {
                assert_eq!(x, tri * (part as u64 * 1000 + i as u64));
            }
        }
    }

    #[test]
    fn a_panicking_part_panics_the_caller_and_the_crew_goes_on() {
        let crew = Crew::new(2, "test-crew").unwrap();
        let r = catch_unwind(AssertUnwindSafe(|| {
            crew.run(&|part| {
                if part == 2 {
                    panic!("part 2 fails");
                }
            })
        }));
        assert!(r.is_err());
        let n = AtomicU32::new(0);
        crew.run(&|_| {
            n.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(n.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn a_crew_without_workers_runs_on_the_caller() {
        let crew = Crew::new(0, "test-crew").unwrap();
        let n = AtomicU32::new(0);
        crew.run(&|p| {
            assert_eq!(p, 0);
            n.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(n.load(Ordering::Relaxed), 1);
    }
}
