//! Puts the f32 solver modules the firmware runs (N = 25 and 40, frequency splitting) into
//! `OUT_DIR/solvers.rs`, and `memory.x` where the linker finds it.
//!
//! With the `generate` feature (the default) they are generated here from the repository's
//! tuning file, with their explicit tables from `../tables` (a stale one is regenerated into
//! `OUT_DIR`, as the root build does). Without it, the file named by `MCA_FIRMWARE_SOLVERS`
//! is included as it is: the host wrote it with `mca_codegen::device::source` and the same
//! arguments.

use std::path::{Path, PathBuf};

/// The horizons `src/main.rs` runs.
#[cfg(feature = "generate")]
const HORIZONS: [usize; 2] = [25, 40];

#[cfg(feature = "generate")]
fn solvers(out: &Path) -> String {
    println!("cargo:rerun-if-changed=../mca.toml");
    println!("cargo:rerun-if-changed=../tables");
    println!("cargo:rerun-if-changed=../codegen/src");
    let scratch = out.join("tables");
    std::fs::create_dir_all(&scratch).expect("OUT_DIR is writable");
    let source = mca_codegen::device::source(
        Path::new("../mca.toml"),
        Path::new("../tables"),
        &scratch,
        &HORIZONS,
        "firmware",
    )
    .unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    for n in &source.regenerated {
        println!("cargo:warning=the table of N = {n} is not fresh: regenerated into OUT_DIR");
    }
    source.code
}

#[cfg(not(feature = "generate"))]
fn solvers(_out: &Path) -> String {
    println!("cargo:rerun-if-env-changed=MCA_FIRMWARE_SOLVERS");
    let Some(path) = std::env::var_os("MCA_FIRMWARE_SOLVERS") else {
        eprintln!(
            "error: without the `generate` feature, MCA_FIRMWARE_SOLVERS must name the solver \
             source written by mca_codegen::device::source"
        );
        std::process::exit(1)
    };
    println!("cargo:rerun-if-changed={}", Path::new(&path).display());
    std::fs::read_to_string(&path).unwrap_or_else(|e| {
        eprintln!(
            "error: MCA_FIRMWARE_SOLVERS={}: {e}",
            Path::new(&path).display()
        );
        std::process::exit(1)
    })
}

fn main() {
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    let code = solvers(&out);
    std::fs::write(out.join("solvers.rs"), code).expect("OUT_DIR is writable");
    std::fs::copy("memory.x", out.join("memory.x")).expect("memory.x");
    println!("cargo:rustc-link-search={}", out.display());
}
