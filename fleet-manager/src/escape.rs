//! Text from input (a scenario's name, paths, ids, a child's log) shown on a terminal: its
//! control characters escaped, so a name with ESC cannot retitle the terminal, move the cursor
//! or fake a "fleet:" line.

use std::borrow::Cow;
use std::fmt::Write;

/// `text` with every control character (C0, DEL, C1) and bidirectional override escaped as
/// `\n`, `\t`, `\x1b`, `\u{202e}`; other text unchanged.
pub fn escaped(text: &str) -> Cow<'_, str> {
    escape(text, false)
}

/// [`escaped`], keeping line breaks: for messages of several lines the manager itself puts
/// together (an error and the log lines it quotes).
pub fn escaped_lines(text: &str) -> Cow<'_, str> {
    escape(text, true)
}

/// A path as the terminal shows it: [`escaped`] of its display form.
pub fn shown(path: &std::path::Path) -> String {
    escaped(&path.display().to_string()).into_owned()
}

fn escape(text: &str, keep_newlines: bool) -> Cow<'_, str> {
    let needs = |c: char| needs_escape(c) && !(keep_newlines && c == '\n');
    if !text.chars().any(needs) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if !needs(c) {
            out.push(c);
            continue;
        }
        let _ = match c {
            '\n' => write!(out, "\\n"),
            '\r' => write!(out, "\\r"),
            '\t' => write!(out, "\\t"),
            c if (c as u32) < 0x100 => write!(out, "\\x{:02x}", c as u32),
            c => write!(out, "\\u{{{:x}}}", c as u32),
        };
    }
    Cow::Owned(out)
}

fn needs_escape(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(escaped("demo é 36"), "demo é 36");
        assert_eq!(
            escaped("a\x1b]0;owned\x07b\nfleet: ok\x7f\u{9b}\u{202e}"),
            "a\\x1b]0;owned\\x07b\\nfleet: ok\\x7f\\x9b\\u{202e}"
        );
        assert_eq!(escaped_lines("one\ntwo\x1b[2J"), "one\ntwo\\x1b[2J");
    }
}
