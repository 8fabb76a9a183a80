//! The program a controller epoch runs: the built-in controller, or a command (any program,
//! in any language) that the manager starts with the standard arguments appended.
//!
//! Written in a scenario as `[controller] command = ["python3", "park.py"]` (or
//! `command = "builtin"`), in an `[[events]]` swap the same way, on the command line as
//! `--controller "CMD ARGS"` (split by the manager like a shell would), and in a swap request
//! as JSON. Paths in it are relative to a folder (the scenario file's, or the command line's
//! current directory), and [`ControllerProgram::resolved_in`] makes them absolute, so the
//! frozen copy of a scenario names the same files from anywhere: the first word when it holds
//! a `/` and is not absolute, and any other word that holds a `/`, starts with neither `/` nor
//! `-`, and names a file or folder that exists there (so that `python3 -c 'print(1/2)'` keeps
//! its code). A bare first word (no `/`) is looked up in `PATH` when the program is started.

use std::fmt;
use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The word that names the built-in controller: `command = "builtin"`, `--controller builtin`,
/// and the swap request's JSON `"builtin"`.
pub const BUILTIN: &str = "builtin";

/// The program of a controller epoch.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum ControllerProgram {
    /// The built-in controller (parking, flatness, pure pursuit), run from `fleet` itself.
    #[default]
    Builtin,
    /// A command: the program, then its arguments (never run through a shell).
    Command(Vec<String>),
}

impl ControllerProgram {
    /// A command from its words: at least one, none empty, none holding a NUL byte (which no
    /// argv can carry). The message names what is wrong, not the key (the caller does).
    pub fn from_words(words: Vec<String>) -> Result<Self, String> {
        if words.is_empty() {
            return Err(format!(
                "must name a program: a list of words such as [\"python3\", \"park.py\"], or \
                 \"{BUILTIN}\""
            ));
        }
        if let Some(i) = words.iter().position(|w| w.is_empty()) {
            return Err(format!("word {} is empty", i + 1));
        }
        if let Some(w) = words.iter().find(|w| w.contains('\0')) {
            return Err(format!("{w:?} holds a NUL byte"));
        }
        Ok(Self::Command(words))
    }

    /// From a scenario's TOML value: an array of strings, or the string `"builtin"`.
    pub fn from_value(value: &toml::Value) -> Result<Self, String> {
        match value {
            toml::Value::String(s) if s == BUILTIN => Ok(Self::Builtin),
            toml::Value::String(s) => Err(format!(
                "\"{s}\" is neither a list of words nor \"{BUILTIN}\": write the command as \
                 words, e.g. [\"python3\", \"park.py\"] (it is run without a shell)"
            )),
            toml::Value::Array(items) => {
                let words = items
                    .iter()
                    .enumerate()
                    .map(|(i, v)| match v {
                        toml::Value::String(s) => Ok(s.clone()),
                        other => Err(format!(
                            "word {} is not a string ({})",
                            i + 1,
                            other.type_str()
                        )),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                Self::from_words(words)
            }
            other => Err(format!(
                "must be a list of words such as [\"python3\", \"park.py\"], or \"{BUILTIN}\"; \
                 got a TOML {}",
                other.type_str()
            )),
        }
    }

    /// The TOML value of a scenario file (what [`Self::from_value`] reads back).
    pub fn to_value(&self) -> toml::Value {
        match self {
            Self::Builtin => toml::Value::String(BUILTIN.into()),
            Self::Command(words) => {
                toml::Value::Array(words.iter().cloned().map(toml::Value::String).collect())
            }
        }
    }

    /// The JSON of a swap request, `summary.json` and `events.jsonl`: `"builtin"` or the
    /// list of words.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Self::Builtin => serde_json::Value::String(BUILTIN.into()),
            Self::Command(words) => serde_json::json!(words),
        }
    }

    /// Reads [`Self::to_json`]'s text back.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
        match value {
            serde_json::Value::String(s) if s == BUILTIN => Ok(Self::Builtin),
            serde_json::Value::Array(items) => Self::from_words(
                items
                    .into_iter()
                    .map(|v| match v {
                        serde_json::Value::String(s) => Ok(s),
                        _ => Err("every word must be a string".to_owned()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            _ => Err(format!(
                "expected a list of words or \"{BUILTIN}\", got {value}"
            )),
        }
    }

    /// The same program with its relative path words made absolute against `folder`: the
    /// program itself whenever it holds a `/` (a missing one is reported when it is checked),
    /// an argument only when it names something that exists in `folder` (an argument that
    /// merely holds a `/`, such as code, stays as it is).
    pub fn resolved_in(self, folder: &Path) -> Self {
        match self {
            Self::Builtin => Self::Builtin,
            Self::Command(words) => Self::Command(
                words
                    .into_iter()
                    .enumerate()
                    .map(|(i, w)| {
                        let path = folder.join(&w);
                        if is_relative_path(&w) && (i == 0 || path.exists()) {
                            absolute(&path)
                        } else {
                            w
                        }
                    })
                    .collect(),
            ),
        }
    }

    /// The command's words, `None` for the built-in controller.
    pub fn words(&self) -> Option<&[String]> {
        match self {
            Self::Builtin => None,
            Self::Command(words) => Some(words),
        }
    }
}

/// `builtin`, or the words as a shell would read them back (`sh -c 'exit 3'`).
impl fmt::Display for ControllerProgram {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Builtin => f.write_str(BUILTIN),
            Self::Command(words) => {
                let quoted: Vec<String> = words.iter().map(|w| shell_quoted(w)).collect();
                f.write_str(&quoted.join(" "))
            }
        }
    }
}

/// `word` as it would be typed to a shell: as it is when it holds only plain characters,
/// else in single quotes (a `'` in it written `'\''`).
fn shell_quoted(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./,:=+@%^".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_owned()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

impl Serialize for ControllerProgram {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_json().serialize(s)
    }
}

impl<'de> Deserialize<'de> for ControllerProgram {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = serde_json::Value::deserialize(d)?;
        Self::from_json(&value.to_string()).map_err(serde::de::Error::custom)
    }
}

/// Whether a command word is a path relative to a folder: it holds a `/` and starts with
/// neither `/` (absolute) nor `-` (an option such as `--out=a/b`).
pub fn is_relative_path(word: &str) -> bool {
    word.contains('/') && !word.starts_with('/') && !word.starts_with('-')
}

/// `path` made absolute against the current directory, `.` and `..` taken away lexically
/// (the file need not exist yet: a missing program is reported when it is checked).
fn absolute(path: &Path) -> String {
    use std::path::Component;
    let full = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let mut out = std::path::PathBuf::new();
    for part in full.components() {
        match part {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out.to_string_lossy().into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_path_words_become_absolute_others_stay() {
        let folder = std::env::temp_dir().join(format!("fleet-command-{}", std::process::id()));
        std::fs::create_dir_all(folder.join("examples")).unwrap();
        std::fs::write(folder.join("examples/park.py"), "").unwrap();
        let p = ControllerProgram::from_words(
            [
                "python3",
                "examples/../examples/park.py",
                "--out=a/b",
                "/bin/x",
                "-v",
                "print(1/2)",
            ]
            .map(String::from)
            .to_vec(),
        )
        .unwrap()
        .resolved_in(&folder);
        let park = folder.join("examples/park.py").display().to_string();
        assert_eq!(
            p.words().unwrap(),
            ["python3", &park, "--out=a/b", "/bin/x", "-v", "print(1/2)"]
        );
        // The program is made absolute whether it exists or not.
        let q = ControllerProgram::from_words(vec!["bin/ctl".into(), "a/b".into()])
            .unwrap()
            .resolved_in(Path::new("/srv/fleet/configs"));
        assert_eq!(q.words().unwrap(), ["/srv/fleet/configs/bin/ctl", "a/b"]);
        std::fs::remove_dir_all(&folder).unwrap();
        assert_eq!(
            ControllerProgram::Builtin.resolved_in(Path::new("/x")),
            ControllerProgram::Builtin
        );
    }

    #[test]
    fn values_are_words_or_builtin_and_bad_ones_are_named() {
        let v = |t: &str| t.parse::<toml::Table>().unwrap()["c"].clone();
        assert_eq!(
            ControllerProgram::from_value(&v("c = 'builtin'")),
            Ok(ControllerProgram::Builtin)
        );
        assert_eq!(
            ControllerProgram::from_value(&v("c = ['a', 'b']")),
            Ok(ControllerProgram::Command(vec!["a".into(), "b".into()]))
        );
        for (bad, says) in [
            ("c = []", "must name a program"),
            ("c = ['a', '']", "word 2 is empty"),
            ("c = ['a', 3]", "word 2 is not a string (integer)"),
            ("c = 'python3 park.py'", "neither a list of words"),
            ("c = 3", "got a TOML integer"),
        ] {
            let e = ControllerProgram::from_value(&v(bad)).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn programs_are_shown_as_a_shell_would_read_them() {
        let p = ControllerProgram::Command(
            ["sh", "-c", "echo 'hi'; exit 3", "/a b/c"]
                .map(String::from)
                .to_vec(),
        );
        assert_eq!(p.to_string(), r#"sh -c 'echo '\''hi'\''; exit 3' '/a b/c'"#);
        assert_eq!(ControllerProgram::Builtin.to_string(), "builtin");
    }

    #[test]
    fn a_files_commands_resolve_against_its_folder_and_freeze_absolute() {
        use crate::scenario::{freeze, load, parse, Overrides};
        let dir = std::env::temp_dir().join(format!("fleet-command-test-{}", std::process::id()));
        // An argument is a path only if it names something there.
        std::fs::create_dir_all(dir.join("ctl")).unwrap();
        std::fs::write(dir.join("ctl/park.py"), "").unwrap();
        let file = dir.join("s.toml");
        std::fs::write(
            &file,
            "[scenario]\nduration = 5.0\n[world]\nsize = [10.0, 10.0]\n\
             [controller]\ncommand = [\"python3\", \"ctl/park.py\", \"--log=a/b\"]\n\
             [[robots]]\nstart = [0.0, 0.0, 0.0]\npark = [1.0, 0.0, 0.0]\n\
             [[events]]\nat = 1.0\nswap-controller = { command = [\"bin/ctl\"] }\n\
             [[events]]\nat = 2.0\nswap-controller = { command = \"builtin\" }\n",
        )
        .unwrap();
        let s = load(&file, &Overrides::default()).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let park = dir.join("ctl/park.py").display().to_string();
        assert_eq!(
            s.controller_program.words().unwrap(),
            ["python3".to_owned(), park, "--log=a/b".into()]
        );
        let ctl = ControllerProgram::Command(vec![dir.join("bin/ctl").display().to_string()]);
        assert_eq!(s.swaps[0].command.as_ref(), Some(&ctl));
        assert_eq!(s.swaps[1].command, Some(ControllerProgram::Builtin));
        // Frozen: absolute already, read back the same from anywhere.
        let text = freeze::to_toml(&s).unwrap();
        let again = parse(&text, "frozen", "frozen", &Overrides::default()).unwrap();
        assert_eq!(again.controller_program, s.controller_program);
        assert_eq!(again.swaps, s.swaps);
        // No command: the built-in one, and the frozen copy says nothing of it.
        let plain = crate::scenario::ResolvedScenario {
            controller_program: ControllerProgram::Builtin,
            swaps: Vec::new(),
            ..s
        };
        let text = freeze::to_toml(&plain).unwrap();
        assert!(!text.contains("command ="), "{text}");
        let again = parse(&text, "frozen", "frozen", &Overrides::default()).unwrap();
        assert_eq!(again.controller_program, ControllerProgram::Builtin);
    }

    #[test]
    fn json_round_trips() {
        for p in [
            ControllerProgram::Builtin,
            ControllerProgram::Command(vec!["/usr/bin/python3".into(), "park.py".into()]),
        ] {
            assert_eq!(
                ControllerProgram::from_json(&p.to_json().to_string()),
                Ok(p.clone())
            );
            let text = serde_json::to_string(&p).unwrap();
            assert_eq!(serde_json::from_str::<ControllerProgram>(&text).unwrap(), p);
        }
        assert!(ControllerProgram::from_json("[]").is_err());
        assert!(ControllerProgram::from_json("\"other\"").is_err());
        assert!(ControllerProgram::from_json("{").is_err());
    }
}
