//! Zenoh's errors as a user reads them. Zenoh's own messages end in the source location that
//! made them (`… at /home/builder/.cargo/registry/src/…/zenoh-link-tcp-1.10.2/src/unicast.rs:412.`):
//! the build machine's paths mean nothing to a user and show where the binary was built, so
//! every Zenoh error is shown through [`zenoh_text`], which drops them.

use std::fmt::Display;

/// An error's text without source locations of the build machine.
pub fn zenoh_text(e: &impl Display) -> String {
    without_build_paths(&e.to_string())
}

/// `text` without each ` at FILE.rs:LINE` (Zenoh's form), and with any other word that is a
/// path into a Cargo registry or a toolchain's sources cut to its file name.
pub fn without_build_paths(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(" at ") {
        let after = &rest[i + 4..];
        let end = after.find(char::is_whitespace).unwrap_or(after.len());
        out.push_str(&rest[..i]);
        if is_source_location(&after[..end]) {
            rest = &after[end..];
        } else {
            out.push_str(" at ");
            rest = after;
        }
    }
    out.push_str(rest);
    out.split(' ')
        .map(|word| {
            if word.contains("/.cargo/")
                || word.contains("/rustc/")
                || (word.contains("/src/") && word.contains(".rs"))
            {
                word.rsplit('/').next().unwrap_or(word)
            } else {
                word
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `FILE.rs:LINE` with an optional final `.`.
fn is_source_location(word: &str) -> bool {
    let word = word.strip_suffix('.').unwrap_or(word);
    word.rsplit_once(':').is_some_and(|(file, line)| {
        file.ends_with(".rs") && !line.is_empty() && line.bytes().all(|b| b.is_ascii_digit())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_locations_are_dropped_and_the_message_kept() {
        let raw = "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: Address in use \
                   (os error 98) at /root/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/\
                   zenoh-link-tcp-1.10.2/src/unicast.rs:412. - Caused by x at \
                   /root/.cargo/registry/src/i/zenoh-1.10.2/src/net/runtime/orchestrator.rs:9.";
        let shown = without_build_paths(raw);
        assert_eq!(
            shown,
            "Can not create a new TCP listener bound to tcp/127.0.0.1:7447: Address in use \
             (os error 98) - Caused by x"
        );
        // A word that is a registry path, anywhere: its file name only.
        assert_eq!(
            without_build_paths("failed in /home/b/.cargo/registry/src/i/zenoh-1/src/a.rs"),
            "failed in a.rs"
        );
        // What is not a location stays.
        let plain = "nobody listens at tcp/10.0.0.1:7447 (wrong secret?)";
        assert_eq!(without_build_paths(plain), plain);
    }
}
