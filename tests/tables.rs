//! The explicit tables: the committed ones are fresh for `mca.toml` (so a build uses them as
//! they are) and baked into the generated modules; a change of the tuning makes exactly the
//! tables it touches stale, `mca tables check` says so, and regeneration rewrites exactly
//! those, following the new tuning.

use mca_codegen::table::{self, Freshness, TableFile};
use mca_codegen::training::TrainingSettings;
use mca_codegen::{Algorithm, Tuning};
use std::path::Path;
use std::process::Command;

fn mca() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mca"))
}

#[test]
fn committed_tables_are_fresh_and_baked_in() {
    let tuning = Tuning::from_file(Path::new("mca.toml")).unwrap();
    let out = mca().args(["tables", "check"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "mca tables check:\n{text}");
    assert_eq!(text.lines().count(), 2 * tuning.horizons.len(), "{text}");
    for &n in &tuning.horizons {
        for alg in ["fs", "benchmark"] {
            let t = mca::generated::with_horizon(alg, n, TableOf).flatten();
            let t = t.unwrap_or_else(|| panic!("N = {n} {alg}: no table baked in"));
            assert_eq!(t.0, n);
            assert!(t.1 > 100, "N = {n} {alg}: {} points", t.1);
        }
    }
}

/// Reads the baked-in table's horizon and size (and checks it against its horizon).
struct TableOf;

impl mca_runtime::problem::WithHorizon<f64> for TableOf {
    type Output = Option<(usize, usize)>;
    fn visit<const N: usize>(
        self,
        _: mca_runtime::Problem<'static, f64>,
        table: Option<mca_runtime::table::Table<'static, f64>>,
    ) -> Self::Output {
        let t = table?;
        t.check(N).ok()?;
        Some((t.n, t.points.len()))
    }
}

#[test]
fn a_tuning_change_makes_exactly_the_touched_tables_stale() {
    let dir = tempfile::tempdir().unwrap();
    let small = TrainingSettings {
        drives: 2,
        seconds: 4.0,
        max_points: 200,
        ..TrainingSettings::default()
    };
    let old = Tuning {
        horizons: vec![10],
        ..Tuning::default()
    };
    let toml = |t: &Tuning| {
        format!(
            "horizons = {:?}\n[weights]\nw_G = {:?}\n",
            t.horizons, t.weights.w_g
        )
    };
    let old_file = dir.path().join("old.toml");
    std::fs::write(&old_file, toml(&old)).unwrap();

    // From nothing: both tables are missing; regeneration writes them, then both are fresh.
    let prepare =
        |t: &Tuning| table::prepare(t, dir.path(), dir.path(), &small, 2, &|_| {}).unwrap();
    let first = prepare(&old);
    assert!(first.iter().all(|(p, _, _)| p.before == Freshness::Missing));
    let check = |file: &Path| {
        mca()
            .args(["tables", "check", "--dir"])
            .arg(dir.path())
            .arg("--tuning")
            .arg(file)
            .output()
            .unwrap()
    };
    let out = check(&old_file);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );

    // w_G enters frequency splitting only: its table goes stale, the benchmark's does not.
    let new = Tuning {
        weights: mca_codegen::tuning::Weights {
            w_g: 2.0,
            ..old.weights.clone()
        },
        ..old.clone()
    };
    let new_file = dir.path().join("new.toml");
    std::fs::write(&new_file, toml(&new)).unwrap();
    let out = check(&new_file);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("n10_fs.postcard  stale"), "{text}");
    assert!(text.contains("n10_benchmark.postcard  fresh"), "{text}");

    let fs_path = dir
        .path()
        .join(table::file_name(10, Algorithm::FrequencySplitting));
    let bm_path = dir.path().join(table::file_name(10, Algorithm::Benchmark));
    let (fs_old, bm_old) = (
        std::fs::read(&fs_path).unwrap(),
        std::fs::read(&bm_path).unwrap(),
    );
    let bm_time = std::fs::metadata(&bm_path).unwrap().modified().unwrap();
    let second = prepare(&new);
    for (p, data, file) in &second {
        match p.expected.algorithm {
            Algorithm::FrequencySplitting => {
                assert_eq!(p.before, Freshness::Stale);
                // The new table is the training of the new problem, bit for bit.
                let fresh = table::train(data, p.expected.algorithm, &new, &small).unwrap();
                assert_eq!(file.as_ref(), Some(&fresh));
                assert!(fresh.is_fresh(table::problem_hash(data, &new.filter)));
            }
            Algorithm::Benchmark => assert_eq!(p.before, Freshness::Fresh),
        }
    }
    // Exactly the stale table was rewritten.
    assert_ne!(std::fs::read(&fs_path).unwrap(), fs_old);
    assert_eq!(std::fs::read(&bm_path).unwrap(), bm_old);
    assert_eq!(
        std::fs::metadata(&bm_path).unwrap().modified().unwrap(),
        bm_time
    );
    assert!(check(&new_file).status.success());
    // And the old tuning now finds its table stale.
    assert_eq!(check(&old_file).status.code(), Some(1));
    let read = TableFile::read(&fs_path).unwrap();
    assert_eq!(read.header.horizon, 10);
    assert_eq!(read.header.algorithm, "fs");
}

#[test]
fn a_malformed_table_is_stale_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let tuning = Tuning {
        horizons: vec![10],
        ..Tuning::default()
    };
    std::fs::write(dir.path().join("n10_fs.postcard"), b"not a table").unwrap();
    let list = table::expected(&tuning, dir.path()).unwrap();
    let fs = list
        .iter()
        .find(|(e, _)| e.algorithm == Algorithm::FrequencySplitting)
        .unwrap();
    assert_eq!(table::freshness(&fs.0), Freshness::Stale);
    assert!(TableFile::read(&fs.0.path).is_err());
}
