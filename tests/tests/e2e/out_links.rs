//! A results folder is written only through names the run owns: a link at a name the run
//! writes (`sim.log`, `events.jsonl`, `controller-e1.log`, `trajectories.csv`) is refused, its
//! target neither truncated nor created, and a folder others can write or that belongs to
//! another user is refused (as OpenSSH refuses such key folders), all with exit 2.

use std::os::unix::fs::{symlink, PermissionsExt};
use std::path::Path;
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(60);

fn run_into(out: &Path) -> (i32, String, String) {
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(out);
    let output = run_with_watchdog(cmd, LIMIT);
    (
        code(output.status),
        text(&output.stdout),
        text(&output.stderr),
    )
}

#[test]
fn links_in_the_results_folder_are_refused_and_their_targets_untouched() {
    let dir = scratch("out-links");
    let out = dir.join("results");
    std::fs::create_dir_all(&out).unwrap();
    let owned = dir.join("precious.txt");
    std::fs::write(&owned, "keep me\n").unwrap();
    std::fs::set_permissions(&owned, std::fs::Permissions::from_mode(0o600)).unwrap();
    let dangling = dir.join("made-through-a-link");
    for name in [
        "sim.log",
        "controller-e1.log",
        "trajectories.csv",
        "events.jsonl",
    ] {
        // Each name alone: every one of them is refused by itself.
        for target in [&owned, &dangling] {
            symlink(target, out.join(name)).unwrap();
            let (code, stdout, err) = run_into(&out);
            assert_eq!(code, 2, "{name}: {err}");
            assert!(
                err.contains(&format!("holds {name}, which is a symbolic link")),
                "{name}: {err}"
            );
            assert!(!stdout.contains("fleet: run "), "nothing started: {stdout}");
            assert_eq!(std::fs::read_to_string(&owned).unwrap(), "keep me\n");
            assert!(
                !dangling.exists(),
                "{name}: a file was made where a link points"
            );
            assert!(
                std::fs::symlink_metadata(out.join(name))
                    .unwrap()
                    .is_symlink(),
                "the user's link stays"
            );
            std::fs::remove_file(out.join(name)).unwrap();
        }
    }
    let names: Vec<_> = std::fs::read_dir(&out).unwrap().flatten().collect();
    assert!(
        names.is_empty(),
        "a refused run leaves nothing in the folder"
    );
}

#[test]
fn a_folder_others_can_write_or_another_users_is_refused() {
    let dir = scratch("out-shared");
    let out = dir.join("results");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o777)).unwrap();
    let (code, _, err) = run_into(&out);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("can be written by others (mode 777)"), "{err}");
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } == 0 {
        let c = std::ffi::CString::new(out.to_str().unwrap()).unwrap();
        // SAFETY: a valid path and plain ids.
        assert_eq!(unsafe { libc::chown(c.as_ptr(), 4242, 4242) }, 0);
        let (code, _, err) = run_into(&out);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("is owned by uid 4242, not by you"), "{err}");
    }
    assert_eq!(
        std::fs::read_dir(&out).unwrap().count(),
        0,
        "nothing written"
    );
}
