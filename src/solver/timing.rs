//! DESIGN.md's timing repeats: a step's time is the least of R solves from the same state,
//! so that a tail is the solver's, not the machine's.

use std::time::Instant;

/// The least time of `repeats` runs of `f`, µs, and the first run's result.
pub fn least_time<R>(repeats: usize, mut f: impl FnMut() -> R) -> (R, f64) {
    let started = Instant::now();
    let first = f();
    let mut best = started.elapsed().as_secs_f64() * 1e6;
    for _ in 1..repeats {
        let started = Instant::now();
        let _ = f();
        best = best.min(started.elapsed().as_secs_f64() * 1e6);
    }
    (first, best)
}
