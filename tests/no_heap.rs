//! No heap on the step path: a counting global allocator fails the test on any allocation
//! made while the generated solver steps, cold start, warm starts, ρ changes and the
//! fallback paths included.

use mca_runtime::solver::{Mode, References, Settings, Solver};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread: only the measuring thread's allocations count (tests run in parallel).
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
    }
}

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn steps<const N: usize>(alg: &str, soft: bool, mode: Mode) -> usize {
    let problem = mca::generated::problem(alg, N).expect("generated");
    let settings = Settings {
        soft_tilt_rate: soft,
        mode,
        ..Settings::default()
    };
    // The workspace is large at long horizons: keep it off the test thread's stack.
    let mut solver = Box::new(Solver::<f64, N>::new(problem, settings).unwrap());
    let mut refs = Box::new(References::<f64, N>::default());
    let mut x = [[0.0f64; 6]; 2];
    let chain = mca_runtime::Chain::new(0.01);
    let mut iterations = 0;
    COUNTING.with(|c| c.set(true));
    for i in 0..400 {
        // A step in f̂ on both axes, then a reversal: active tilt-rate bound, ρ changes.
        let level = if i < 50 {
            0.0
        } else if i < 250 {
            1.5
        } else {
            -1.0
        };
        for ax in 0..2 {
            refs.f[ax] = [level; N];
            refs.g[ax] = [0.5 * level; N];
            refs.a[ax] = [0.5 * level; N];
        }
        if i == 300 {
            x[0][1] = f64::NAN; // the fallback path
        }
        let out = solver.step(&x, &refs);
        iterations += (out.stats.refine.solves + out.stats.admm_iterations) as usize;
        if i == 300 {
            x[0][1] = 0.0;
        }
        for ax in 0..2 {
            let t = chain.step(
                mca_runtime::ChainState::from_array([x[ax][0], x[ax][1], x[ax][2]]),
                out.command[ax][0],
            );
            let r = chain.step(
                mca_runtime::ChainState::from_array([x[ax][3], x[ax][4], x[ax][5]]),
                out.command[ax][1],
            );
            x[ax] = [t.p, t.v, t.a, r.p, r.v, r.a];
        }
    }
    COUNTING.with(|c| c.set(false));
    iterations
}

#[test]
fn no_allocation_during_steps() {
    // The workspace at N = 150 (f64) is built on the stack before it is boxed: more than a
    // test thread's 2 MB, less than a main thread's 8 MB, which this thread gets. The counter
    // is per thread, so the count is this thread's alone.
    let (iterations, allocated) = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(|| {
            let before = allocations();
            let iterations = steps::<25>("fs", false, Mode::Hybrid)
                + steps::<40>("benchmark", true, Mode::Hybrid)
                + steps::<40>("fs", false, Mode::Admm)
                + steps::<150>("fs", false, Mode::Hybrid);
            (iterations, allocations() - before)
        })
        .unwrap()
        .join()
        .unwrap();
    assert!(
        iterations > 1000,
        "the solver did work: {iterations} solves and iterations"
    );
    assert_eq!(allocated, 0, "allocations on the step path");
}

#[test]
fn the_counter_counts() {
    // The allocator really sees an allocation made while counting.
    COUNTING.with(|c| c.set(true));
    let v: Vec<u8> = Vec::with_capacity(64);
    COUNTING.with(|c| c.set(false));
    drop(v);
    assert!(allocations() >= 1);
}
