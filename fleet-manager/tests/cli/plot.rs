//! `fleet plot` end to end: a real run (`fleet run`, which starts the sim and the controller
//! from its own executable), then `fleet plot` on its folder, and the images decoded; and the
//! bad inputs that must exit 2 with a message naming the problem.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use fleet_manager::plot::{COLLIDED_MARK, ERRORS_SIZE, TRAJECTORIES_SIZE};

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A scratch folder for one test, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("fleet-plot-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Runs `fleet ARGS` from the repository, killed if it outlives `limit` (a watchdog, not a
/// timing assertion).
fn fleet(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fleet"))
        .args(args)
        .current_dir(repo_root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn fleet");
    let deadline = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "watchdog: fleet {args:?} ran longer than {limit:?}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Decodes a PNG: (width, height, pixels as RGB(A) bytes, bytes per pixel).
fn decode(path: &Path) -> (u32, u32, Vec<u8>, usize) {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 1000,
        "{} is {} bytes",
        path.display(),
        bytes.len()
    );
    // The IHDR chunk's width and height, straight from the bytes.
    let be = |b: &[u8]| u32::from_be_bytes(b.try_into().unwrap());
    let (w, h) = (be(&bytes[16..20]), be(&bytes[20..24]));
    let mut reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height), (w, h));
    pixels.truncate(info.buffer_size());
    (w, h, pixels, info.color_type.samples())
}

/// Asserts the image is `size` and is a picture, not one flat colour.
fn assert_picture(path: &Path, size: (u32, u32)) {
    let (w, h, pixels, bpp) = decode(path);
    assert_eq!((w, h), size, "{}", path.display());
    let mut colours: Vec<&[u8]> = pixels.chunks(bpp).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 16,
        "{}: {} colours",
        path.display(),
        colours.len()
    );
    // Mostly white background, but ink on it.
    let white = pixels
        .chunks(bpp)
        .filter(|p| p[..3] == [255, 255, 255])
        .count();
    let all = (w * h) as usize;
    assert!(
        white > all / 2 && white < all * 99 / 100,
        "{}: {white} of {all} white",
        path.display()
    );
}

#[test]
fn a_run_is_plotted_into_two_images() {
    let scratch = Scratch::new("run");
    let dir = scratch.0.join("run");
    let dir_s = dir.to_str().unwrap();
    let out = fleet(
        &[
            "run",
            "configs/tests/park-small.toml",
            "--out",
            dir_s,
            "--no-plot",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    assert!(dir.join("trajectories.csv").is_file(), "{}", text(&out));

    let out = fleet(&["plot", dir_s], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(0), "{}", text(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    for (name, size) in [
        ("trajectories.png", TRAJECTORIES_SIZE),
        ("errors.png", ERRORS_SIZE),
    ] {
        let path = dir.join(name);
        assert!(stdout.contains(path.to_str().unwrap()), "{}", text(&out));
        assert_picture(&path, size);
    }

    // The same run with its CSV broken at line 3, or without it: bad input, named.
    let broken = scratch.0.join("broken");
    fs::create_dir_all(&broken).unwrap();
    fs::copy(dir.join("summary.json"), broken.join("summary.json")).unwrap();
    let csv = fs::read_to_string(dir.join("trajectories.csv")).unwrap();
    let mut lines: Vec<&str> = csv.lines().take(5).collect();
    lines[2] = "0.000,1,not-a-number,0,0,0,0,0,0,,,,";
    fs::write(broken.join("trajectories.csv"), lines.join("\n")).unwrap();
    let out = fleet(&["plot", broken.to_str().unwrap()], Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        stderr.contains("line 3") && stderr.contains("not-a-number"),
        "{}",
        text(&out)
    );

    fs::remove_file(broken.join("trajectories.csv")).unwrap();
    let out = fleet(&["plot", broken.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("trajectories.csv") && stderr.contains("--record-every 0"),
        "{}",
        text(&out)
    );
}

#[test]
fn an_empty_folder_or_none_exits_2_naming_what_is_missing() {
    let scratch = Scratch::new("empty");
    let out = fleet(
        &["plot", scratch.0.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("summary.json"),
        "{}",
        text(&out)
    );
    assert!(!scratch.0.join("trajectories.png").exists());

    let missing = scratch.0.join("no-such-run");
    let out = fleet(
        &["plot", missing.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no such folder"),
        "{}",
        text(&out)
    );
}

/// Pixels of exactly `rgb` in a PNG.
fn pixels_of(path: &Path, rgb: [u8; 3]) -> usize {
    let (_, _, pixels, bpp) = decode(path);
    pixels.chunks(bpp).filter(|p| p[..3] == rgb).count()
}

#[test]
fn robots_that_collided_are_marked_and_the_others_not() {
    let scratch = Scratch::new("collided");
    // Two robots parking at each other's start: they drive into each other.
    let head_on = scratch.0.join("head-on.toml");
    fs::write(
        &head_on,
        "[scenario]\nname = \"head-on\"\nduration = 8.0\n[world]\nsize = [20.0, 10.0]\n\
         [[robots]]\nstart = [-3.0, 0.0, 0.0]\npark = [3.0, 0.0, 0.0]\n\
         [[robots]]\nstart = [3.0, 0.0, 3.14159265]\npark = [-3.0, 0.0, 3.14159265]\n",
    )
    .unwrap();
    // The same two robots parking away from each other.
    let apart = scratch.0.join("apart.toml");
    fs::write(
        &apart,
        fs::read_to_string(&head_on)
            .unwrap()
            .replace("park = [3.0", "park = [-6.0")
            .replace("park = [-3.0", "park = [6.0"),
    )
    .unwrap();
    let mut marks = Vec::new();
    for (name, scenario) in [("head-on", &head_on), ("apart", &apart)] {
        let dir = scratch.0.join(name);
        let out = fleet(
            &[
                "run",
                scenario.to_str().unwrap(),
                "--out",
                dir.to_str().unwrap(),
            ],
            Duration::from_secs(120),
        );
        assert_eq!(out.status.code(), Some(0), "{}", text(&out));
        let summary: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        marks.push((
            summary["collisions"].as_u64().unwrap(),
            pixels_of(&dir.join("trajectories.png"), COLLIDED_MARK),
        ));
    }
    let (head_on_collisions, head_on_marks) = marks[0];
    let (apart_collisions, apart_marks) = marks[1];
    assert!(head_on_collisions > 0 && apart_collisions == 0, "{marks:?}");
    // Two triangles and the legend's key.
    assert!(head_on_marks > 60, "{marks:?}");
    assert_eq!(apart_marks, 0, "{marks:?}");
}
