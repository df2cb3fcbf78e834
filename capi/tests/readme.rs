//! The README's C snippets are the code the C examples compile: each region between
//! `[name]` and `[/name]` markers in `examples/c/` appears, dedented, in README.md.

fn region(source: &str, name: &str) -> String {
    let open = format!("[{name}]");
    let close = format!("[/{name}]");
    let lines: Vec<&str> = source.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.contains(&open))
        .expect("open marker");
    // The marker comment may span lines: the region starts after the line that ends it.
    let start = start
        + lines[start..]
            .iter()
            .position(|l| l.contains("*/"))
            .expect("comment end");
    let end = lines
        .iter()
        .position(|l| l.contains(&close))
        .expect("close marker");
    let body = &lines[start + 1..end];
    let indent = body
        .iter()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    body.iter()
        .map(|l| l.get(indent..).unwrap_or("").trim_end())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn readme_shows_the_code_the_examples_compile() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    for (file, name) in [
        ("examples/c/step_loop.c", "embed"),
        ("examples/c/demo_loop.h", "step"),
    ] {
        let source = std::fs::read_to_string(format!("{root}/{file}")).unwrap();
        let code = region(&source, name);
        assert!(code.lines().count() >= 2, "{file} [{name}]: empty region");
        assert!(
            readme.contains(&code),
            "README.md does not show {file} [{name}] as it is:\n{code}"
        );
    }
}
