//! The checked-in `include/mca.h` is the header cbindgen generates from the crate now
//! (`build.rs` writes it into `OUT_DIR`). With `MCA_BLESS=1` the test rewrites the
//! checked-in copy instead of failing.

const GENERATED: &str = include_str!(concat!(env!("OUT_DIR"), "/mca.h"));

#[test]
fn checked_in_header_is_current() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/include/mca.h");
    if std::env::var_os("MCA_BLESS").is_some() {
        std::fs::write(path, GENERATED).expect("include/mca.h is writable");
        return;
    }
    let checked_in = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        checked_in == GENERATED,
        "capi/include/mca.h differs from the header cbindgen generates from capi/src: \
         rerun with MCA_BLESS=1 cargo test -p mca-capi --test header, and commit it"
    );
}

#[test]
fn header_documents_units_of_the_state_and_the_command() {
    for unit in ["(m/s²)", "(rad/s)", "(m/s³)", "(rad/s³)"] {
        assert!(GENERATED.contains(unit), "mca.h names no {unit}");
    }
}
