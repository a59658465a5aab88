//! Exact restart: a run stopped at T (dropped, or killed with SIGKILL) and resumed from its
//! checkpoint to 2T ends bit for bit where the uninterrupted run to 2T ends, and writes the same
//! probe rows and frames. Every comparison here is exact: with the same thread count the solver
//! is deterministic, so any difference is state the checkpoint failed to carry.

use mdbc_isph::case::run::{checkpoints_in, Run};
use mdbc_isph::case::{Case, Override};
use mdbc_isph::checkpoint::{self, Checkpoint, CheckpointError};
use mdbc_isph::Solver;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "mdbc_isph_test_restart_{name}_{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// The coarse dam break (dx = 0.02 m, 450 fluid particles).
fn coarse_dambreak(extra: &[(&str, &str)]) -> (Case, String) {
    let mut o = vec![Override::new("parameters.dx", "0.02")];
    o.extend(extra.iter().map(|(k, v)| Override::new(*k, *v)));
    Case::load(&cases_dir().join("dambreak_lobovsky.toml"), &o).unwrap()
}

/// The solver state as bytes, without the host's bookkeeping: equal bytes mean bit-identical
/// states (every f64 is stored as its bits).
fn state_bytes(solver: &Solver) -> Vec<u8> {
    checkpoint::encode(&Checkpoint::new(solver.checkpoint_state()))
}

fn assert_same_fields(a: &Solver, b: &Solver) {
    let (fa, fb) = (a.fields(), b.fields());
    assert_eq!(fa.position.len(), fb.position.len());
    for i in 0..fa.position.len() {
        for (x, y) in [
            (fa.position[i].x, fb.position[i].x),
            (fa.position[i].y, fb.position[i].y),
            (fa.velocity[i].x, fb.velocity[i].x),
            (fa.velocity[i].y, fb.velocity[i].y),
            (fa.pressure[i], fb.pressure[i]),
        ] {
            assert_eq!(x.to_bits(), y.to_bits(), "particle {i}: {x} against {y}");
        }
    }
    assert_eq!(fa.free_surface, fb.free_surface);
    assert_eq!(a.time().to_bits(), b.time().to_bits());
    assert_eq!(a.steps(), b.steps());
    assert_eq!(state_bytes(a), state_bytes(b));
}

#[test]
fn a_dropped_solver_restored_from_its_checkpoint_continues_bit_for_bit() {
    let (case, _) = coarse_dambreak(&[]);
    // 60 steps straight, taking the state at step 30 as a run that writes its checkpoints does;
    // 30 steps, a checkpoint file, the solver dropped, a new solver restored from the file, 30
    // steps. Both cross reorderings of the particles (every 25 steps). (Taking the state makes
    // the solver build its next AMG hierarchy anew, as the restored one must: without it the
    // hierarchy of step 30 may serve step 31, the same flow to the solver's tolerance but not
    // the same bits; see the next test.)
    let mut straight = case.build_solver().unwrap();
    for _ in 0..30 {
        straight.step().unwrap();
    }
    let _ = straight.checkpoint_state();
    for _ in 0..30 {
        straight.step().unwrap();
    }
    let dir = scratch("solver");
    let file = dir.join("state.bin");
    {
        let mut first = case.build_solver().unwrap();
        for _ in 0..30 {
            first.step().unwrap();
        }
        checkpoint::write(
            &file,
            &Checkpoint {
                state: first.checkpoint_state(),
                extra: b"host data".to_vec(),
            },
        )
        .unwrap();
    }
    let read = checkpoint::read(&file).unwrap();
    assert_eq!(read.extra, b"host data");
    let mut resumed = case.build_solver().unwrap();
    resumed.restore_state(read.state).unwrap();
    assert_eq!(resumed.steps(), 30);
    for _ in 0..30 {
        resumed.step().unwrap();
    }
    assert!(straight.particles().velocity.iter().any(|v| v.norm() > 0.1));
    assert_same_fields(&straight, &resumed);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn with_kept_amg_hierarchies_a_restored_solver_continues_bit_for_bit() {
    // With `ppe_amg_reuse` an AMG hierarchy serves several steps; taking a state makes the
    // solver build anew at its next step, as a solver restored from the state (which has none)
    // does, so the two go on alike: 30 steps, a state taken, 30 steps, against the state
    // restored into a new solver and 30 steps. Both cross a reordering of the particles.
    let (case, _) = coarse_dambreak(&[
        ("parameters.ppe_preconditioner", "amg"),
        ("parameters.ppe_amg_reuse", "8"),
    ]);
    let mut straight = case.build_solver().unwrap();
    for _ in 0..30 {
        straight.step().unwrap();
    }
    let state = straight.checkpoint_state();
    for _ in 0..30 {
        straight.step().unwrap();
    }
    let mut resumed = case.build_solver().unwrap();
    resumed.restore_state(state).unwrap();
    for _ in 0..30 {
        resumed.step().unwrap();
    }
    assert!(straight.particles().velocity.iter().any(|v| v.norm() > 0.1));
    assert_same_fields(&straight, &resumed);
    // Without the state taken at step 30 the hierarchy of an earlier step serves step 31: the
    // same flow to the solver's tolerance, not the same bits (what the forgetting is for).
    let mut untaken = case.build_solver().unwrap();
    for _ in 0..60 {
        untaken.step().unwrap();
    }
    assert_ne!(state_bytes(&untaken), state_bytes(&straight));
}

#[test]
fn checkpoints_reject_damage_and_other_cases() {
    let (case, _) = coarse_dambreak(&[]);
    let mut solver = case.build_solver().unwrap();
    solver.step().unwrap();
    let bytes = checkpoint::encode(&Checkpoint::new(solver.checkpoint_state()));
    // The round trip is exact.
    let back = checkpoint::decode(&bytes).unwrap();
    assert_eq!(checkpoint::encode(&back), bytes);
    // A flipped bit anywhere fails the checksum; a truncated file fails the length check.
    for at in [0, 9, 20, bytes.len() / 2, bytes.len() - 1] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x10;
        assert!(matches!(
            checkpoint::decode(&bad),
            Err(CheckpointError::Format(_))
        ));
    }
    let e = checkpoint::decode(&bytes[..bytes.len() - 100]).unwrap_err();
    assert!(e.to_string().contains("length"), "{e}");
    // A state of another case is refused, and the solver is left as it was.
    let (other, _) = coarse_dambreak(&[("parameters.h_over_dx", "1.4")]);
    let mut fresh = other.build_solver().unwrap();
    let e = fresh.restore_state(back.state.clone()).unwrap_err();
    assert!(e.to_string().contains("h_over_dx"), "{e}");
    assert_eq!(fresh.steps(), 0);
    let (finer, _) = coarse_dambreak(&[("parameters.dx", "0.025")]);
    let mut fresh = finer.build_solver().unwrap();
    assert!(matches!(
        fresh.restore_state(back.state),
        Err(CheckpointError::Mismatch(_))
    ));
}

/// A tank with a paddle (wall 2) driven by a sine, probes of every kind, frames every 0.02 s.
const PADDLE: &str = r#"
name = "paddle"
t_end = 0.2
[parameters]
dx = 0.025
[[walls]]
id = 1
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.6]]
fluid_side = "left"
[[walls]]
id = 2
points = [[0.0, 0.6], [0.0, 0.0]]
fluid_side = "left"
[[fluid]]
type = "rectangle"
min = [0.0, 0.0]
max = [1.0, 0.3]
[[motions]]
type = "sine"
wall = 2
amplitude = [0.02, 0.0]
period = 0.8
ramp = 0.1
[[probes]]
name = "p_far"
type = "pressure"
point = [1.0, 0.05]
size = 0.02
[[probes]]
name = "eta"
type = "elevation"
x = 0.5
[[probes]]
name = "front"
type = "front"
[[probes]]
name = "Fx"
type = "wall-force"
wall = 2
component = "x"
[output]
frame_interval = 0.02
checkpoint_interval = 0.05
"#;

fn files_of(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Probe log, collection and every frame are byte-identical; the final checkpoints hold
/// bit-identical solver states.
fn assert_same_outputs(a: &Path, b: &Path) {
    for f in ["probes.csv", "energy.csv", "frames.pvd"] {
        assert_eq!(
            fs::read(a.join(f)).unwrap(),
            fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let frames: Vec<String> = files_of(a)
        .into_iter()
        .filter(|f| f.starts_with("frame_"))
        .collect();
    assert!(frames.len() > 5);
    let frames_b: Vec<String> = files_of(b)
        .into_iter()
        .filter(|f| f.starts_with("frame_"))
        .collect();
    assert_eq!(frames, frames_b);
    for f in &frames {
        assert_eq!(
            fs::read(a.join(f)).unwrap(),
            fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    let last = |d: &Path| {
        let c = checkpoint::read(&checkpoints_in(d)[0]).unwrap();
        checkpoint::encode(&Checkpoint::new(c.state))
    };
    assert_eq!(last(a), last(b), "final solver states differ");
    for d in [a, b] {
        assert!(files_of(d).iter().all(|f| !f.ends_with(".tmp")));
    }
}

#[test]
fn a_case_run_stopped_at_t_and_resumed_to_2t_matches_the_straight_run() {
    let (case, text) = Case::parse_with_overrides(PADDLE, "paddle.toml", &[]).unwrap();
    let straight = scratch("run_straight");
    let outcome = Run::start(&case, &text, &straight)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(outcome.failure, None);
    assert_eq!(outcome.summary["status"], "completed");

    // The same case to T = 0.1 s, the run dropped, then resumed with t_end = 0.2 s.
    let split = scratch("run_split");
    let (half, half_text) =
        Case::parse_with_overrides(PADDLE, "paddle.toml", &[Override::new("t_end", "0.1")])
            .unwrap();
    {
        let mut run = Run::start(&half, &half_text, &split).unwrap();
        while !run.finished() {
            run.advance().unwrap().unwrap();
        }
        run.finish(None).unwrap();
    }
    let resumed = Run::resume(&case, &text, &split).unwrap();
    assert!((resumed.solver().time() - 0.1).abs() < 1e-12);
    let outcome = resumed.run(|_| {}).unwrap();
    assert_eq!(outcome.failure, None);
    assert_eq!(outcome.summary["resumed_from"][0], 0.1);
    assert_same_outputs(&straight, &split);
    // The paddle moved and its force probe saw it.
    let log = fs::read_to_string(straight.join("probes.csv")).unwrap();
    assert!(log.lines().count() > 50);

    // Resuming from an older checkpoint when the newest is damaged: the newest is skipped, the
    // run goes on from the one before and ends in the same place.
    let newest = &checkpoints_in(&split)[0];
    let mut bytes = fs::read(newest).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 1;
    fs::write(newest, bytes).unwrap();
    let (older, older_text) = Case::parse_with_overrides(PADDLE, "paddle.toml", &[]).unwrap();
    let again = Run::resume(&older, &older_text, &split).unwrap();
    assert!(again.solver().time() < 0.2 - 1e-9);
    again.run(|_| {}).unwrap();
    assert_same_outputs(&straight, &split);

    // A different case does not resume.
    let (other, other_text) =
        Case::parse_with_overrides(PADDLE, "paddle.toml", &[Override::new("probes.1.x", "0.6")])
            .unwrap();
    let e = Run::resume(&other, &other_text, &split).err().unwrap();
    assert!(e.to_string().contains("probes.1.x"), "{e}");
    fs::remove_dir_all(&straight).unwrap();
    fs::remove_dir_all(&split).unwrap();
}

fn command(out: &Path, t_end: &str) -> Command {
    let case = cases_dir().join("dambreak_lobovsky.toml");
    let mut c = Command::new(env!("CARGO_BIN_EXE_mdbc-isph"));
    c.args([
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .args([
        "--dx",
        "0.02",
        "--t-end",
        t_end,
        "--checkpoint-every",
        "0.05",
    ])
    .args(["--threads", "2", "--quiet"]);
    c
}

#[test]
fn a_killed_command_resumes_to_the_same_result() {
    let straight = scratch("cli_straight");
    let o = command(&straight, "0.4").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let killed = scratch("cli_killed");
    let mut child = command(&killed, "0.4").spawn().unwrap();
    let start = Instant::now();
    // Wait for the first checkpoint (its file appears complete: it is renamed into place).
    while checkpoints_in(&killed).is_empty() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before its first checkpoint"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint written"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    // `kill` sends SIGKILL on Unix: no clean-up runs in the child.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !killed.join("summary.json").exists(),
        "the run finished before it was killed; the test needs a longer run"
    );
    // Resumed from the case as run that the killed run left in its directory.
    let o = Command::new(env!("CARGO_BIN_EXE_mdbc-isph"))
        .args(["run", "--out", killed.to_str().unwrap(), "--resume"])
        .args(["--threads", "2", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_outputs(&straight, &killed);
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(killed.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["resumed_from"].as_array().unwrap().len(), 1);
    fs::remove_dir_all(&straight).unwrap();
    fs::remove_dir_all(&killed).unwrap();
}

#[cfg(feature = "hdf5")]
#[test]
fn an_hdf5_run_resumed_holds_the_same_frames_and_probe_series() {
    use mdbc_isph::output::hdf5::Hdf5Run;
    let hdf5 = Override::new("output.format", "hdf5");
    let (case, text) =
        Case::parse_with_overrides(PADDLE, "paddle.toml", std::slice::from_ref(&hdf5)).unwrap();
    let straight = scratch("h5_straight");
    let outcome = Run::start(&case, &text, &straight)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(outcome.failure, None);
    let split = scratch("h5_split");
    let (half, half_text) = Case::parse_with_overrides(
        PADDLE,
        "paddle.toml",
        &[hdf5, Override::new("t_end", "0.1")],
    )
    .unwrap();
    Run::start(&half, &half_text, &split)
        .unwrap()
        .run(|_| {})
        .unwrap();
    Run::resume(&case, &text, &split)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(
        fs::read(straight.join("probes.csv")).unwrap(),
        fs::read(split.join("probes.csv")).unwrap()
    );
    let a = Hdf5Run::open(&straight.join("run.h5")).unwrap();
    let b = Hdf5Run::open(&split.join("run.h5")).unwrap();
    assert!(a.frame_count() > 5);
    assert_eq!(a.frame_count(), b.frame_count());
    assert_eq!(a.times(), b.times());
    for k in 0..a.frame_count() {
        assert_eq!(
            a.read_frame(k).unwrap(),
            b.read_frame(k).unwrap(),
            "frame {k}"
        );
    }
    assert_eq!(a.read_probes().unwrap(), b.read_probes().unwrap());
    assert!(!split.join("run.h5.resume").exists());
    fs::remove_dir_all(&straight).unwrap();
    fs::remove_dir_all(&split).unwrap();
}

#[cfg(not(feature = "hdf5"))]
#[test]
fn hdf5_output_needs_the_feature() {
    let (case, text) = Case::parse_with_overrides(
        PADDLE,
        "paddle.toml",
        &[Override::new("output.format", "hdf5")],
    )
    .unwrap();
    let dir = scratch("no_h5");
    let e = Run::start(&case, &text, &dir).err().unwrap();
    assert!(
        e.to_string().contains("built without the hdf5 feature"),
        "{e}"
    );
    fs::remove_dir_all(&dir).unwrap();
}
