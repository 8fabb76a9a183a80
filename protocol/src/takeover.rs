//! How a controller epoch takes over mid-run, one word wherever it crosses a process:
//! `FLEET_TAKEOVER` (set by the manager and by `fleet join`), a remote group's start order,
//! and `--no-handover` (which means `rebuild`).

use serde::{Deserialize, Serialize};

/// From the handover of the controller it replaces (a planned swap), or by rebuilding its
/// state from the measured state (a restart after a failure).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Takeover {
    /// Wait for the old controller's frozen state; rebuild if it is not this controller's
    /// format, or never comes.
    Handover,
    /// The predecessor died: rebuild from the measured state at once.
    Rebuild,
}

impl Takeover {
    /// The word: `handover` or `rebuild`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Handover => "handover",
            Self::Rebuild => "rebuild",
        }
    }

    /// The takeover `FLEET_TAKEOVER=word` asks for: empty is a handover (the default);
    /// `None` for any other word.
    pub fn parse(word: &str) -> Option<Self> {
        match word {
            "" | "handover" => Some(Self::Handover),
            "rebuild" => Some(Self::Rebuild),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_takeover_is_its_word_in_the_environment_and_in_json() {
        for t in [Takeover::Handover, Takeover::Rebuild] {
            assert_eq!(Takeover::parse(t.as_str()), Some(t));
            assert_eq!(
                serde_json::to_string(&t).unwrap(),
                format!("\"{}\"", t.as_str())
            );
        }
        assert_eq!(Takeover::parse(""), Some(Takeover::Handover));
        assert_eq!(Takeover::parse("Rebuild"), None);
    }
}
