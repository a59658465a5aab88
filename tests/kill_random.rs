//! Kill tests: `mdbc-isph run` is killed with SIGKILL at random moments; after every kill each
//! frame, the frame collection and the probe log left behind must be complete and readable, and
//! `--resume` must end byte for byte where the uninterrupted run ends (frames, probes, final
//! solver state).
//!
//! The number of kills is `MDBC_KILLS` (default 4, so the suite stays quick; the reliability
//! script runs 100) and the moments come from the seed `MDBC_KILL_SEED` (default 1), drawn
//! uniformly over the uninterrupted run's wall-clock time. A run killed before its first
//! checkpoint has nothing to resume from (`--resume` says so and exits with an error); it is
//! started again from scratch, as a user would.

use mdbc_isph::case::run::checkpoints_in;
use mdbc_isph::checkpoint::{self, Checkpoint};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("mdbc_isph_test_kill_{name}_{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    dir
}

/// The coarse dam break (dx = 0.02 m, 450 fluid particles) to 0.3 s: a frame every 0.02 s, a
/// checkpoint every 0.05 s.
fn command(out: &Path, resume: bool) -> Command {
    let case = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/dambreak_lobovsky.toml");
    let mut c = Command::new(env!("CARGO_BIN_EXE_mdbc-isph"));
    c.arg("run");
    if !resume {
        c.arg(case);
    }
    c.args(["--out", out.to_str().unwrap()]);
    if resume {
        c.arg("--resume");
    }
    c.args(["--dx", "0.02", "--t-end", "0.3", "--frame-interval", "0.02"])
        .args(["--checkpoint-every", "0.05", "--threads", "2", "--quiet"]);
    c
}

fn succeed(o: Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// xorshift64*: the kill moments, reproducible from the seed.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Parses a VTK PolyData frame written by the solver: every data array holds as many finite
/// numbers as its declared size, and the document is closed.
fn check_frame(path: &Path) {
    let text = fs::read_to_string(path).unwrap();
    assert!(
        text.trim_end().ends_with("</VTKFile>"),
        "{}: not closed",
        path.display()
    );
    let attr = |tag: &str, name: &str| -> usize {
        let at = tag.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        tag[at..at + tag[at..].find('"').unwrap()].parse().unwrap()
    };
    let piece = &text[text.find("<Piece ").unwrap()..];
    let n = attr(&piece[..piece.find('>').unwrap()], "NumberOfPoints");
    assert!(n > 0);
    let mut arrays = 0;
    let mut rest = piece;
    while let Some(start) = rest.find("<DataArray ") {
        let tag_end = start + rest[start..].find('>').unwrap();
        let tag = &rest[start..tag_end];
        let body_end = tag_end + rest[tag_end..].find("</DataArray>").unwrap();
        let values: Vec<f64> = rest[tag_end + 1..body_end]
            .split_ascii_whitespace()
            .map(|v| v.parse::<f64>().unwrap())
            .collect();
        let components = if tag.contains("NumberOfComponents=\"3\"") {
            3
        } else {
            1
        };
        assert_eq!(values.len(), n * components, "{}: {tag}", path.display());
        assert!(values.iter().all(|v| v.is_finite()));
        arrays += 1;
        rest = &rest[body_end..];
    }
    // velocity, pressure, kind, free_surface, id, position, connectivity, offsets
    assert_eq!(arrays, 8, "{}", path.display());
}

/// What a killed run leaves: every file but temporaries is complete; the collection lists only
/// frames that exist; every probe row has the header's columns and parses.
fn check_left_behind(dir: &Path) -> usize {
    let mut frames = 0;
    for e in fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with("frame_") && name.ends_with(".vtp") {
            check_frame(&dir.join(&name));
            frames += 1;
        }
    }
    if let Ok(pvd) = fs::read_to_string(dir.join("frames.pvd")) {
        assert!(
            pvd.trim_end().ends_with("</VTKFile>"),
            "frames.pvd not closed"
        );
        for part in pvd.split("file=\"").skip(1) {
            let file = &part[..part.find('"').unwrap()];
            assert!(dir.join(file).exists(), "frames.pvd lists missing {file}");
        }
    }
    if let Ok(csv) = fs::read_to_string(dir.join("probes.csv")) {
        let mut lines = csv.lines();
        if let Some(header) = lines.next() {
            let columns = header.split(',').count();
            for line in lines {
                let cells: Vec<&str> = line.split(',').collect();
                assert_eq!(cells.len(), columns, "probe row `{line}`");
                assert!(cells[0].parse::<f64>().is_ok(), "probe row `{line}`");
            }
        }
    }
    frames
}

fn files_of(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.starts_with("frame") || f == "probes.csv")
        .collect();
    v.sort();
    v
}

fn final_state(dir: &Path) -> Vec<u8> {
    let c = checkpoint::read(&checkpoints_in(dir)[0]).unwrap();
    checkpoint::encode(&Checkpoint::new(c.state))
}

#[test]
fn runs_killed_at_random_moments_lose_nothing_and_resume_to_the_same_end() {
    let kills: usize = std::env::var("MDBC_KILLS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4);
    let seed: u64 = std::env::var("MDBC_KILL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let reference = scratch("reference");
    let start = Instant::now();
    succeed(command(&reference, false).output().unwrap());
    let duration = start.elapsed();
    let reference_files = files_of(&reference);
    assert!(reference_files.len() > 10);
    let reference_state = final_state(&reference);

    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let (mut resumed, mut restarted, mut finished, mut frames_seen) = (0, 0, 0, 0);
    let dir = scratch("killed");
    for k in 0..kills {
        let _ = fs::remove_dir_all(&dir);
        let at = duration.mul_f64(rng.uniform());
        let mut child = command(&dir, false).spawn().unwrap();
        std::thread::sleep(at);
        // SIGKILL: no clean-up runs in the child.
        child.kill().unwrap();
        let status = child.wait().unwrap();
        if status.success() {
            finished += 1;
        }
        if dir.exists() {
            frames_seen += check_left_behind(&dir);
        }
        if !status.success() {
            let o = command(&dir, true).output().unwrap();
            if o.status.success() {
                resumed += 1;
            } else {
                let err = String::from_utf8_lossy(&o.stderr);
                assert!(
                    err.contains("no checkpoint") || !dir.join("case.toml").exists(),
                    "kill {k} at {at:?}: resume failed: {err}"
                );
                restarted += 1;
                let _ = fs::remove_dir_all(&dir);
                succeed(command(&dir, false).output().unwrap());
            }
        }
        check_left_behind(&dir);
        assert_eq!(files_of(&dir), reference_files, "kill {k} at {at:?}");
        for f in &reference_files {
            assert!(
                fs::read(dir.join(f)).unwrap() == fs::read(reference.join(f)).unwrap(),
                "kill {k} at {at:?}: {f} differs from the uninterrupted run"
            );
        }
        assert!(final_state(&dir) == reference_state, "kill {k} at {at:?}");
    }
    println!(
        "{kills} kills over a {:.2} s run: {resumed} resumed, {restarted} restarted (killed \
         before the first checkpoint), {finished} had already finished; {frames_seen} frames \
         left by killed runs, all readable",
        duration.as_secs_f64()
    );
    let _ = fs::remove_dir_all(&dir);
    let _ = fs::remove_dir_all(&reference);
}
