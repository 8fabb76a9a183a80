//! `--controller "CMD ARGS"` (`fleet run`, `fleet swap`) and `--controller-bin PATH`: the
//! program a controller epoch runs, split into words like a shell would (but never run
//! through one, so the supervised pid is the program's), its relative paths made absolute
//! against the current directory, and checked to exist and be executable before anything
//! starts.

use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};

use fleet_protocol::scenario::command::BUILTIN;
use fleet_protocol::scenario::ControllerProgram;

use super::BadInput;
use crate::escape::escaped;

/// The program `--controller TEXT` names: `builtin`, or TEXT split like a shell would.
pub fn from_flag(text: &str) -> Result<ControllerProgram, BadInput> {
    let program = words_of_flag(text)?;
    let bad = |why: &str| BadInput(format!("--controller {}: {why}", escaped(text)));
    let here = std::env::current_dir().map_err(|e| bad(&format!("no current folder: {e}")))?;
    Ok(program.resolved_in(&here))
}

/// The program `--controller TEXT` names, its words as given (not resolved here: the program
/// of a remote group is on its own host, resolved there by its join).
pub fn words_of_flag(text: &str) -> Result<ControllerProgram, BadInput> {
    if text.trim() == BUILTIN {
        return Ok(ControllerProgram::Builtin);
    }
    let bad = |why: &str| BadInput(format!("--controller {}: {why}", escaped(text)));
    let words = shlex::split(text).ok_or_else(|| {
        bad("cannot split it into words (an unclosed quote, or a trailing backslash?)")
    })?;
    ControllerProgram::from_words(words).map_err(|e| bad(&e))
}

/// The program `--controller-bin PATH` names: PATH alone, as one word (relative to the
/// current directory).
pub fn from_bin(path: &Path) -> Result<ControllerProgram, BadInput> {
    let word = path.to_string_lossy().into_owned();
    let program = ControllerProgram::from_words(vec![word])
        .map_err(|e| BadInput(format!("--controller-bin {}: {e}", shown(path))))?;
    // One word: a path even without a `/` (the old flag's meaning), so `./` in front.
    let here = std::env::current_dir()
        .map_err(|e| BadInput(format!("--controller-bin: no current folder: {e}")))?;
    Ok(match program {
        ControllerProgram::Command(w) if !w[0].contains('/') => {
            ControllerProgram::Command(vec![here.join(&w[0]).to_string_lossy().into_owned()])
        }
        other => other.resolved_in(&here),
    })
}

/// Checks that `program` can be started: its first word an executable file (a bare name:
/// found in `PATH`). `what` names where it came from in the message (`--controller`,
/// `controller.command` of a file). The built-in one always can.
pub fn check_runnable(program: &ControllerProgram, what: &str) -> Result<(), BadInput> {
    let Some(words) = program.words() else {
        return Ok(());
    };
    let first = &words[0];
    let named = || format!("{what} {}", escaped(&program.to_string()));
    if !first.contains('/') {
        return match find_in_path(first) {
            Some(_) => Ok(()),
            None => Err(BadInput(format!(
                "{}: `{}` is not a program found in PATH",
                named(),
                escaped(first)
            ))),
        };
    }
    let path = Path::new(first);
    if !path.exists() {
        return Err(BadInput(format!(
            "{}: {}: no such file",
            named(),
            shown(path)
        )));
    }
    if !path.is_file() {
        return Err(BadInput(format!(
            "{}: {}: not a file",
            named(),
            shown(path)
        )));
    }
    if !executable(path) {
        return Err(BadInput(format!(
            "{}: {}: not executable (chmod +x it, or name the program that runs it, e.g. \
             python3 {})",
            named(),
            shown(path),
            shown(path)
        )));
    }
    Ok(())
}

/// The executable file `name` is in `PATH`, as `execvp` would find it.
pub fn find_in_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|candidate| candidate.is_file() && executable(candidate))
}

/// Whether the file at `path` may be executed by this process (access(2) with X_OK).
fn executable(path: &Path) -> bool {
    let Ok(c) = std::ffi::CString::new(path.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: access reads the NUL-terminated path and returns 0 or -1.
    unsafe { libc::access(c.as_ptr(), libc::X_OK) == 0 }
}

fn shown(path: &Path) -> String {
    escaped(&path.display().to_string()).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_split_like_a_shell_and_resolve_against_the_current_folder() {
        let here = std::env::current_dir().unwrap();
        // (Tests run in the package's folder: src/lib.rs is there, 'no such/file' is not.)
        let p = from_flag("python3 './src/lib.rs' 'no such/file' --gain=2 -v").unwrap();
        assert_eq!(
            p.words().unwrap(),
            [
                "python3".to_owned(),
                here.join("src/lib.rs").display().to_string(),
                "no such/file".into(),
                "--gain=2".into(),
                "-v".into()
            ]
        );
        let p = from_flag("'my dir/ctl' x").unwrap();
        assert_eq!(
            p.words().unwrap(),
            [here.join("my dir/ctl").display().to_string(), "x".into()]
        );
        assert_eq!(from_flag("builtin").unwrap(), ControllerProgram::Builtin);
        assert!(from_flag("python3 'open").unwrap_err().0.contains("split"));
        assert!(from_flag("  ")
            .unwrap_err()
            .0
            .contains("must name a program"));
    }

    #[test]
    fn bin_is_one_word_and_a_path() {
        let here = std::env::current_dir().unwrap();
        let p = from_bin(Path::new("my ctl")).unwrap();
        assert_eq!(
            p.words().unwrap(),
            [here.join("my ctl").display().to_string()]
        );
    }

    #[test]
    fn missing_and_unexecutable_programs_are_named() {
        let missing = from_flag("/no/such/ctl --x").unwrap();
        let e = check_runnable(&missing, "--controller").unwrap_err().0;
        assert!(e.contains("/no/such/ctl: no such file"), "{e}");
        let e = check_runnable(&from_flag("no-such-program-x9").unwrap(), "--controller")
            .unwrap_err()
            .0;
        assert!(e.contains("not a program found in PATH"), "{e}");
        check_runnable(&from_flag("sh -c true").unwrap(), "--controller").unwrap();
        check_runnable(&ControllerProgram::Builtin, "--controller").unwrap();
    }
}
