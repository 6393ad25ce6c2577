//! The README's Rust line limit, held for every line, comments included (rustfmt wraps code at
//! `max_width` but leaves a long comment alone, and its `error_on_line_overflow` is nightly-only).

use std::fs;
use std::path::{Path, PathBuf};

/// The README's limit on a Rust line, in characters (rustfmt's default `max_width`).
const RUST_LINE_MAX_CHARS: usize = 100;

fn rust_files(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).expect("a readable source folder") {
        let path = entry.expect("a readable folder entry").path();
        if path.is_dir() && path.file_name().is_some_and(|n| n != "target") {
            rust_files(&path, found);
        } else if path.extension().is_some_and(|e| e == "rs") {
            found.push(path);
        }
    }
}

#[test]
fn every_rust_line_in_the_crates_fits_the_line_limit() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate lives in crates/");
    let mut files = Vec::new();
    rust_files(crates, &mut files);
    assert!(files.iter().any(|f| f.ends_with("src/lib.rs")), "{files:?}");
    let mut long = Vec::new();
    for file in &files {
        let text = fs::read_to_string(file).expect("Rust sources are UTF-8");
        for (i, line) in text.lines().enumerate() {
            let chars = line.chars().count();
            if chars > RUST_LINE_MAX_CHARS {
                long.push(format!("{}:{}: {chars} characters", file.display(), i + 1));
            }
        }
    }
    assert!(
        long.is_empty(),
        "lines over {RUST_LINE_MAX_CHARS} characters:\n{}",
        long.join("\n")
    );
}
