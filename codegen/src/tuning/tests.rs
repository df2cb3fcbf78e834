//! The tuning file's reading: defaults, unknown keys and wrong types named with their
//! position, out-of-range values named by key.

use super::*;
use std::path::Path;

fn parse(text: &str) -> Result<Tuning, TuningError> {
    Tuning::from_toml(text, Path::new("t.toml"))
}

#[test]
fn empty_file_is_the_papers_tuning() {
    assert_eq!(parse("").unwrap(), Tuning::default());
}

#[test]
fn unknown_key_is_named_with_its_position() {
    let e = parse("[weights]\nw_f = 5.0\nw_x = 1.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("t.toml:3:1:"), "{e}");
    assert!(e.contains("w_x"), "{e}");
}

#[test]
fn wrong_type_is_named() {
    let e = parse("[limits]\nv = \"fast\"\n").unwrap_err().to_string();
    assert!(e.starts_with("t.toml:2:"), "{e}");
}

#[test]
fn out_of_range_names_the_key() {
    let e = parse("[weights]\nw_f = -1.0\n").unwrap_err().to_string();
    assert!(e.contains("`weights.w_f`") && e.contains("-1"), "{e}");
    let e = parse("[filter]\norder = 12\n").unwrap_err().to_string();
    assert!(e.contains("`filter.order`"), "{e}");
    let e = parse("horizons = [40, 1]\n").unwrap_err().to_string();
    assert!(e.contains("`horizons[1]`"), "{e}");
}
