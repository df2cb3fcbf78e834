//! Generates what the C API dispatches over, into `OUT_DIR`:
//!
//! - `solvers.rs`: the solver modules of every horizon the tuning file names (or the list in
//!   `MCA_CAPI_HORIZONS`, for example `25,40` on a microcontroller), both algorithms, as
//!   literal arrays in f64, or f32 with the `f32` feature, with a dispatch over them;
//! - `settings.rs`: `tuned_settings()`, the tuning file's online settings;
//! - `mca.h`: the C header, by cbindgen from `src/` (`tests/header.rs` compares it with the
//!   checked-in `include/mca.h`).

use mca_codegen::device::{self, DeviceOptions};
use mca_codegen::emit::{self, FloatType};
use mca_codegen::{Algorithm, Tuning};
use std::path::{Path, PathBuf};

fn fail(what: &str, e: impl std::fmt::Display) -> ! {
    eprintln!("error: {what}: {e}");
    std::process::exit(1)
}

fn write_if_changed(path: &Path, text: &str) {
    if std::fs::read_to_string(path).ok().as_deref() != Some(text) {
        std::fs::write(path, text).unwrap_or_else(|e| fail(&path.display().to_string(), e));
    }
}

/// The horizons to emit: `MCA_CAPI_HORIZONS` (comma-separated) if set, else the tuning's.
fn horizons(tuning: &Tuning) -> Vec<usize> {
    match std::env::var("MCA_CAPI_HORIZONS") {
        Ok(list) => list
            .split(',')
            .map(|n| {
                n.trim()
                    .parse()
                    .unwrap_or_else(|e| fail(&format!("MCA_CAPI_HORIZONS: {n:?}"), e))
            })
            .collect(),
        Err(_) => tuning.horizons.clone(),
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets it"));
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let tuning_path = root.join("../mca.toml");
    let tables = root.join("../tables");
    for path in [
        "../mca.toml",
        "../tables",
        "../codegen/src",
        "src",
        "cbindgen.toml",
    ] {
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rerun-if-env-changed=MCA_CAPI_HORIZONS");
    let tuning = Tuning::from_file(&tuning_path).unwrap_or_else(|e| fail("tuning", e));
    let float = if std::env::var_os("CARGO_FEATURE_F32").is_some() {
        FloatType::F32
    } else {
        FloatType::F64
    };
    let scratch = out.join("tables");
    std::fs::create_dir_all(&scratch).unwrap_or_else(|e| fail("OUT_DIR", e));
    let options = DeviceOptions {
        float,
        horizons: horizons(&tuning),
        algorithms: vec![Algorithm::FrequencySplitting, Algorithm::Benchmark],
        dispatch: true,
    };
    let source = device::source_with(&tuning_path, &tables, &scratch, &options, "capi/build.rs")
        .unwrap_or_else(|e| fail("generating the solvers", e));
    for n in &source.regenerated {
        println!("cargo:warning=a table of N = {n} is not fresh: regenerated into OUT_DIR");
    }
    write_if_changed(&out.join("solvers.rs"), &source.code);
    let settings = tuning.generated_solver.settings(tuning.deadline_us());
    let settings = emit::settings_source(&settings, float)
        .unwrap_or_else(|e| fail("generating the settings", e));
    write_if_changed(&out.join("settings.rs"), &settings);

    let config = cbindgen::Config::from_file(root.join("cbindgen.toml"))
        .unwrap_or_else(|e| fail("cbindgen.toml", e));
    let header = cbindgen::Builder::new()
        .with_config(config)
        .with_src(root.join("src/lib.rs"))
        .generate()
        .unwrap_or_else(|e| fail("generating the C header", e));
    let mut text = Vec::new();
    header.write(&mut text);
    write_if_changed(
        &out.join("mca.h"),
        &String::from_utf8(text).unwrap_or_else(|e| fail("C header", e)),
    );
}
