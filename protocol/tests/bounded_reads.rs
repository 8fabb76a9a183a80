//! Every file the project reads goes through the one bounded regular-file reader
//! (`fleet_protocol::scenario::read`: `read_user_file`, `read_bounded`, `read_bounded_bytes`,
//! `open_regular`): a FIFO given where a file is expected would block the read forever
//! (ignoring SIGTERM), and `/dev/zero` would grow the reader without end. This test reads the
//! sources outside tests and fails on a new unbounded read: `read_to_string(`, `read_to_end(`,
//! `fs::read(` or `File::open(`, unless it reads `/proc`, is bounded by a `.take(` in the same
//! statement, or is in [`ALLOWED`] with its reason.

use std::path::{Path, PathBuf};

/// The crates' sources that run outside tests.
const SOURCE_DIRS: &[&str] = &[
    "protocol/src",
    "sim/src",
    "controller/src",
    "fleet-manager/src",
    "remote/src",
    "examples/rust",
];

/// What reads the patterns mean, in the bounded reader itself and where it is known bounded.
const ALLOWED: &[(&str, &str)] = &[
    // The reader itself.
    ("protocol/src/scenario/read.rs", "the bounded reader"),
];

const NEEDLES: &[&str] = &[
    "read_to_string(",
    "read_to_end(",
    "fs::read(",
    "File::open(",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if path.is_dir() {
            if name != "tests" && name != "target" {
                rust_files(&path, out);
            }
        } else if name.ends_with(".rs") && name != "tests.rs" && !name.ends_with("_tests.rs") {
            out.push(path);
        }
    }
}

/// The file's text before its `#[cfg(test)]` module (tests may read what they made).
fn outside_tests(text: &str) -> &str {
    text.find("#[cfg(test)]\nmod ").map_or(text, |i| &text[..i])
}

fn unbounded_reads() -> Vec<String> {
    let root = root();
    let mut files = Vec::new();
    for dir in SOURCE_DIRS {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(
        files.len() > 50,
        "the sources were found ({} files)",
        files.len()
    );
    let mut found = Vec::new();
    for file in files {
        let shown = file
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        if ALLOWED.iter().any(|(f, _)| *f == shown) {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        let lines: Vec<&str> = outside_tests(&text).lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.trim_start().starts_with("//") || !NEEDLES.iter().any(|n| line.contains(n)) {
                continue;
            }
            let statement = lines[i.saturating_sub(2)..=i].join("\n");
            if line.contains("/proc/") || statement.contains(".take(") {
                continue;
            }
            found.push(format!("{shown}:{}: {}", i + 1, line.trim()));
        }
    }
    found
}

#[test]
fn every_file_read_is_bounded() {
    let found = unbounded_reads();
    assert!(
        found.is_empty(),
        "unbounded reads (use fleet_protocol::scenario::read::read_bounded, \
         read_bounded_bytes or open_regular):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_check_sees_a_read() {
    // The needles are what the project's reads look like.
    let sample = "let t = std::fs::read_to_string(path)?;";
    assert!(NEEDLES.iter().any(|n| sample.contains(n)));
    assert_eq!(
        outside_tests("a\n#[cfg(test)]\nmod tests {\nread_to_string(\n}"),
        "a\n"
    );
}
