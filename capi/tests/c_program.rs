//! The C API from a C program (`examples/c/`, built by `scripts/c_example.sh` with the system
//! C compiler): the step scenario's closed loop gives the Rust runtime's commands bit for
//! bit, the workspace sizes are the Rust type's, nothing allocates, and invalid calls get a
//! result.

use mca_capi::generated;
use mca_capi::workspace::Workspace;
use mca_runtime::demo::{self, DemoConfig};
use mca_runtime::problem::{Problem, WithHorizon};
use mca_runtime::table::Table;
use mca_runtime::{References, Solver};
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// Steps of the loop: 15 s of the step scenario from rest (the step is on from 5 s to 13 s).
const STEPS: usize = 1500;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Builds the C programs once per test binary.
fn programs() -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            let mut script = Command::new("bash");
            script.arg(root().join("scripts/c_example.sh"));
            // The staticlib cargo built for this test sits beside the test binary.
            let beside = std::env::current_exe()
                .ok()
                .and_then(|exe| Some(exe.parent()?.join("libmca_capi.a")))
                .filter(|lib| lib.exists());
            if let Some(lib) = beside {
                script.env("MCA_CAPI_LIB", lib);
            }
            let status = script.status().expect("scripts/c_example.sh runs");
            assert!(status.success(), "scripts/c_example.sh failed");
            root().join("target/c")
        })
        .clone()
}

/// One step of a run: the commands' bits, the status's name and the work units.
#[derive(Debug, PartialEq)]
struct Step {
    command: [u64; 4],
    status: String,
    work: u32,
}

/// A run of the C loop: the solver lines and the steps.
struct CRun {
    solvers: Vec<(String, usize, usize, usize)>,
    steps: Vec<Step>,
}

fn run_c(program: &str, algorithm: &str, n: usize) -> CRun {
    let out = Command::new(programs().join(program))
        .args([algorithm, &n.to_string(), &STEPS.to_string(), "0", "1"])
        .output()
        .expect("the C program runs");
    assert!(
        out.status.success(),
        "{program} {algorithm} {n}: {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("ASCII output");
    assert_eq!(text.lines().last(), Some("done"));
    let mut run = CRun {
        solvers: Vec::new(),
        steps: Vec::new(),
    };
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first() {
            Some(&"solver") => run.solvers.push((
                f[1].to_string(),
                f[2].parse().expect("horizon"),
                f[3].parse().expect("bytes"),
                f[4].parse().expect("align"),
            )),
            Some(&"step") => {
                assert_eq!(f[1].parse::<usize>().ok(), Some(run.steps.len()));
                let bits = |i: usize| u64::from_str_radix(f[i], 16).expect("hex bits");
                run.steps.push(Step {
                    command: [bits(2), bits(3), bits(4), bits(5)],
                    status: f[6].to_string(),
                    work: f[7].parse().expect("work"),
                });
            }
            _ => {}
        }
    }
    run
}

/// The same loop in Rust, on the runtime's solver with the tuning's settings.
struct RustLoop;

impl WithHorizon<f64> for RustLoop {
    type Output = Vec<Step>;
    fn visit<const N: usize>(
        self,
        problem: Problem<'static, f64>,
        table: Option<Table<'static, f64>>,
    ) -> Vec<Step> {
        let mut solver =
            Solver::<f64, N>::new(problem, generated::tuned_settings()).expect("generated problem");
        if let Some(t) = table {
            solver = solver.with_table(t).expect("generated table");
        }
        let mut refs = Box::new(References::<f64, N>::default());
        let cfg = DemoConfig {
            scale: 1.0,
            cutoff_hz: 0.5,
            t0: 0.0,
            steps: STEPS,
        };
        let mut steps = Vec::new();
        demo::run(&mut solver, &mut refs, &cfg, problem.dt, |s| {
            let c = s.output.command;
            steps.push(Step {
                command: [c[0][0], c[0][1], c[1][0], c[1][1]].map(f64::to_bits),
                status: s.output.status.as_str().to_string(),
                work: s.output.stats.work,
            })
        });
        steps
    }
}

fn rust_loop(algorithm: &str, n: usize) -> Vec<Step> {
    // The larger horizons' solvers need more stack than a test thread has.
    let algorithm = algorithm.to_string();
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || generated::with_horizon(&algorithm, n, RustLoop).expect("generated"))
        .expect("thread")
        .join()
        .expect("the Rust loop")
}

fn same_commands(algorithm: &str, n: usize) {
    let c = run_c("step_loop", algorithm, n);
    let rust = rust_loop(algorithm, n);
    assert_eq!(c.steps.len(), STEPS);
    for (i, (c, r)) in c.steps.iter().zip(&rust).enumerate() {
        assert_eq!(c, r, "{algorithm} N = {n}, step {i}: C and Rust differ");
    }
    // Not every step needs to be solved for the comparison (N = 150 leaves a few on the
    // default budget); it must be the same step in both.
    let solved = rust.iter().filter(|s| s.status == "solved").count();
    println!("{algorithm} N = {n}: {STEPS} steps equal, {solved} solved");
}

#[test]
fn c_loop_equals_the_rust_loop_bit_for_bit_fs_25_and_40() {
    same_commands("fs", 25);
    same_commands("fs", 40);
}

#[test]
fn c_loop_equals_the_rust_loop_bit_for_bit_benchmark_40_and_fs_150() {
    same_commands("benchmark", 40);
    same_commands("fs", 150);
}

/// size_of of the capi's workspace type of the visited horizon, and of the runtime solver.
struct Sizes;

impl WithHorizon<f64> for Sizes {
    type Output = (usize, usize, usize);
    fn visit<const N: usize>(
        self,
        _: Problem<'static, f64>,
        _: Option<Table<'static, f64>>,
    ) -> (usize, usize, usize) {
        (
            std::mem::size_of::<Workspace<N>>(),
            std::mem::align_of::<Workspace<N>>(),
            std::mem::size_of::<Solver<'static, f64, N>>(),
        )
    }
}

#[test]
fn workspace_sizes_from_c_are_the_rust_types() {
    let c = run_c("step_loop", "fs", 25);
    assert_eq!(c.solvers.len(), generated::GENERATED.len());
    for (alg, n, bytes, align) in &c.solvers {
        let (size, alignment, solver) = generated::with_horizon(alg, *n, Sizes).expect("known");
        assert_eq!((*bytes, *align), (size, alignment), "{alg} N = {n}");
        // The workspace is the solver plus its header (16 bytes) and the references.
        let refs = 3 * 2 * n * std::mem::size_of::<f64>();
        assert_eq!(size, solver + 16 + refs, "{alg} N = {n}");
        println!("workspace {alg} N = {n}: {bytes} bytes (solver {solver})");
    }
}

#[test]
fn nothing_allocates_under_a_failing_malloc() {
    // The harness's control: a program that allocates is caught (exit status 3).
    let control = Command::new(programs().join("allocates"))
        .output()
        .expect("runs");
    assert_eq!(
        control.status.code(),
        Some(3),
        "the failing-malloc harness catches malloc"
    );
    let normal = run_c("step_loop", "fs", 40);
    let no_malloc = run_c("step_loop_no_malloc", "fs", 40);
    assert_eq!(no_malloc.steps, normal.steps);
}

#[test]
fn invalid_calls_from_c_return_results() {
    let out = Command::new(programs().join("bad_calls"))
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "bad_calls: {text}");
    assert!(text.contains("all checks held"), "{text}");
    assert!(
        text.lines().filter(|l| l.starts_with("ok ")).count() >= 30,
        "{text}"
    );
}
