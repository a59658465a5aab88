//! HDF5 output (feature `hdf5`): frames, probes and attributes read back by this crate and by
//! h5py; hydrostatic pressure of a coarse still tank; a writer killed with SIGKILL mid-run keeps
//! every frame it had reported; recovery; ParaView's reader (the `vtk` Python package) opens the
//! file when it is installed.
#![cfg(feature = "hdf5")]

use mdbc_isph::geometry::presets;
use mdbc_isph::output::hdf5::{recover, Hdf5Output, Hdf5Run};
use mdbc_isph::{Fields, Parameters, Solver, Vector};
use std::fs;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("mdbc_isph_test_hdf5_{name}_{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Python interpreters to try, in order: `MDBC_ISPH_PYTHON` if set, Debian's own interpreter
/// (where `python3-h5py` installs), then whatever `python3` is first on `PATH`.
fn python_candidates() -> Vec<String> {
    let mut c = Vec::new();
    if let Ok(p) = std::env::var("MDBC_ISPH_PYTHON") {
        c.push(p);
    }
    c.push("/usr/bin/python3".into());
    c.push("python3".into());
    c
}

/// The first interpreter that can `import <module>`, if any.
fn python_with(module: &str) -> Option<String> {
    python_candidates().into_iter().find(|py| {
        Command::new(py)
            .args(["-c", &format!("import {module}")])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

/// An interpreter with h5py; the test fails with instructions when there is none.
fn h5py_python() -> String {
    python_with("h5py").unwrap_or_else(|| {
        panic!(
            "no Python interpreter with h5py among {:?}: install Debian's python3-h5py, or set \
             MDBC_ISPH_PYTHON to an interpreter that has h5py",
            python_candidates()
        )
    })
}

/// Runs `script` with `args` and returns its standard output; panics with its error output if
/// it fails.
fn run_python(py: &str, script: &str, args: &[&str]) -> String {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("start python");
    assert!(
        out.status.success(),
        "python failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Reads frames the way docs/hdf5-layout.md tells a user to, and prints one line per frame:
/// `k time step n sum(x) sum(y) sum(z) sum(vx) sum(vy) sum(p) sum(kind) sum(fs) max|id - i|`,
/// then `probes <rows> <names...>` and one line per probe row, then the root attributes.
const H5PY_DUMP: &str = r#"
import sys, h5py, numpy as np
path, swmr = sys.argv[1], sys.argv[2] == "swmr"
f = h5py.File(path, "r", swmr=swmr) if swmr else h5py.File(path, "r")
v = f["VTKHDF"]
assert v.attrs["Type"] == b"UnstructuredGrid", v.attrs["Type"]
assert list(v.attrs["Version"]) == [2, 0]
s = v["Steps"]
names = ["Values", "PartOffsets", "NumberOfParts", "PointOffsets", "CellOffsets",
         "ConnectivityIdOffsets"]
lengths = [int(s.attrs["NSteps"]), len(f["frames/step"])] + [len(s[n]) for n in names]
lengths += [len(s["PointDataOffsets"][n]) for n in s["PointDataOffsets"]]
count = min(lengths)
for k in range(count):
    n = int(v["NumberOfPoints"][s["PartOffsets"][k]])
    o = int(s["PointOffsets"][k])
    pdo = s["PointDataOffsets"]
    def block(name):
        at = int(pdo[name][k])
        return v["PointData"][name][at:at + n]
    pts = v["Points"][o:o + n]
    vel = block("velocity")
    c = int(s["CellOffsets"][k]); b = int(s["PartOffsets"][k])
    assert (v["Types"][c:c + n] == 1).all()
    assert (v["Offsets"][c + b:c + b + n + 1] == np.arange(n + 1)).all()
    ids = block("id")
    print(k, repr(float(s["Values"][k])), int(f["frames/step"][k]), n,
          repr(float(pts[:, 0].sum())), repr(float(pts[:, 1].sum())),
          repr(float(np.abs(pts[:, 2]).sum())),
          repr(float(vel[:, 0].sum())), repr(float(vel[:, 1].sum())),
          repr(float(block("pressure").sum())), int(block("kind").astype(int).sum()),
          int(block("free_surface").astype(int).sum()),
          int(np.abs(ids.astype(np.int64) - np.arange(n)).max()))
p = f["probes"]
cols = [c.decode() if isinstance(c, bytes) else c for c in p.attrs.get("columns", [])]
rows = min([len(p["t"])] + [len(p[c]) for c in cols])
print("probes", rows, *cols)
for i in range(rows):
    print(repr(float(p["t"][i])), *[repr(float(p[c][i])) for c in cols])
for key in sorted(f.attrs):
    val = f.attrs[key]
    print("attr", key, val.decode() if isinstance(val, bytes) else val)
"#;

/// One frame line of [`H5PY_DUMP`].
#[derive(Debug, PartialEq)]
struct FrameSums {
    k: usize,
    time: f64,
    step: u64,
    n: usize,
    sums: [f64; 6],
    kind: u64,
    free_surface: u64,
    id_error: u64,
}

impl FrameSums {
    /// What [`H5PY_DUMP`] must print for `fields`.
    fn of(k: usize, time: f64, step: u64, f: &Fields) -> Self {
        // numpy sums pairwise, so the sums are compared with a relative tolerance below.
        let sum = |v: &mut dyn Iterator<Item = f64>| v.sum::<f64>();
        Self {
            k,
            time,
            step,
            n: f.position.len(),
            sums: [
                sum(&mut f.position.iter().map(|r| r.x)),
                sum(&mut f.position.iter().map(|r| r.y)),
                0.0,
                sum(&mut f.velocity.iter().map(|v| v.x)),
                sum(&mut f.velocity.iter().map(|v| v.y)),
                sum(&mut f.pressure.iter().copied()),
            ],
            kind: f.kind.iter().map(|&k| k as u64).sum(),
            free_surface: f.free_surface.iter().filter(|&&b| b).count() as u64,
            id_error: 0,
        }
    }

    fn parse(line: &str) -> Self {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w.len(), 13, "frame line {line:?}");
        let f = |i: usize| w[i].parse::<f64>().unwrap();
        Self {
            k: w[0].parse().unwrap(),
            time: f(1),
            step: w[2].parse().unwrap(),
            n: w[3].parse().unwrap(),
            sums: [f(4), f(5), f(6), f(7), f(8), f(9)],
            kind: w[10].parse().unwrap(),
            free_surface: w[11].parse().unwrap(),
            id_error: w[12].parse().unwrap(),
        }
    }

    /// Equal, the sums to 1e-12 relative (summation order differs; the values are the same).
    fn assert_matches(&self, expected: &Self) {
        assert_eq!(
            (self.k, self.time, self.step, self.n),
            (expected.k, expected.time, expected.step, expected.n)
        );
        assert_eq!(
            (self.kind, self.free_surface, self.id_error),
            (expected.kind, expected.free_surface, 0),
            "frame {}",
            self.k
        );
        for (a, b) in self.sums.iter().zip(&expected.sums) {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "frame {}: sum {a} against {b}",
                self.k
            );
        }
    }
}

/// What [`H5PY_DUMP`] printed.
struct Dump {
    frames: Vec<FrameSums>,
    probe_names: Vec<String>,
    probes: Vec<Vec<f64>>,
    attributes: Vec<(String, String)>,
}

fn h5py_dump(path: &Path, swmr: bool) -> Dump {
    let out = run_python(
        &h5py_python(),
        H5PY_DUMP,
        &[path.to_str().unwrap(), if swmr { "swmr" } else { "plain" }],
    );
    let mut lines = out.lines();
    let mut frames = Vec::new();
    let mut probe_names = Vec::new();
    let mut rows = 0;
    for line in lines.by_ref() {
        if let Some(rest) = line.strip_prefix("probes ") {
            let mut w = rest.split_whitespace();
            rows = w.next().unwrap().parse().unwrap();
            probe_names = w.map(String::from).collect();
            break;
        }
        frames.push(FrameSums::parse(line));
    }
    let probes = lines
        .by_ref()
        .take(rows)
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    let attributes = lines
        .map(|l| {
            let rest = l.strip_prefix("attr ").expect("attribute line");
            let (k, v) = rest.split_once(' ').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    Dump {
        frames,
        probe_names,
        probes,
        attributes,
    }
}

/// Synthetic fields of `n` particles for frame `k`: every value depends on both, so a frame read
/// from the wrong place cannot match.
fn synthetic(n: usize, k: usize) -> Fields {
    let kf = k as f64;
    Fields {
        position: (0..n)
            .map(|i| Vector::new(1e-3 * i as f64 + kf, 0.5 * kf - 1e-4 * i as f64))
            .collect(),
        velocity: (0..n)
            .map(|i| Vector::new(kf + 0.25, -(i as f64) * 1e-2))
            .collect(),
        pressure: (0..n).map(|i| 1e6 * kf + i as f64 + 0.5).collect(),
        kind: (0..n).map(|i| (i % 3 == 0) as u8).collect(),
        free_surface: (0..n).map(|i| (i + k) % 5 == 0).collect(),
        ..Fields::default()
    }
}

fn invalid_input(e: &mdbc_isph::output::OutputError) -> bool {
    e.source.kind() == io::ErrorKind::InvalidInput
}

#[test]
fn frames_probes_and_attributes_read_back_in_rust_and_h5py() {
    let dir = scratch("round_trip");
    let path = dir.join("run.h5");
    let mut out = Hdf5Output::create(
        &path,
        &[
            ("parameters", "{\"dx\":0.02}".into()),
            ("case", "synthetic".into()),
        ],
        &["p_a", "eta"],
    )
    .unwrap();
    // Frame 1 changes the kinds (a new kind block), frame 2 the particle count (a new cell
    // block), frame 3 keeps both (reused blocks).
    let mut frames = vec![(0.0, 0, synthetic(50, 0))];
    let mut f1 = synthetic(50, 1);
    f1.kind[7] = 1 - f1.kind[7];
    frames.push((0.01, 12, f1));
    frames.push((0.02, 30, synthetic(40, 2)));
    frames.push((0.03, 41, synthetic(40, 3)));
    let rows = [
        (0.0, vec![1.0, f64::NAN]),
        (0.005, vec![2.0, 0.25]),
        (0.01, vec![3.0, -1.0]),
    ];
    out.append_probe_row(rows[0].0, &rows[0].1).unwrap();
    for (i, (t, step, f)) in frames.iter().enumerate() {
        out.write_frame(*t, *step, f).unwrap();
        if i == 0 {
            out.append_probe_rows(&rows[1..]).unwrap();
        }
    }
    assert_eq!(out.frames(), 4);
    assert_eq!(out.probe_rows(), 3);
    out.close().unwrap();

    // This crate's reader: bit-for-bit the fields written.
    let run = Hdf5Run::open(&path).unwrap();
    assert!(!run.needs_recovery());
    assert_eq!(run.frame_count(), 4);
    assert_eq!(run.times(), vec![0.0, 0.01, 0.02, 0.03]);
    for (k, (t, step, f)) in frames.iter().enumerate() {
        let r = run.read_frame(k).unwrap();
        assert_eq!((r.time, r.step), (*t, *step));
        assert_eq!(&r.fields, f, "frame {k}");
    }
    assert!(run.read_frame(4).is_err());
    assert_eq!(run.probe_names(), ["p_a", "eta"]);
    let back = run.read_probes().unwrap();
    assert_eq!(back.len(), 3);
    for (b, r) in back.iter().zip(&rows) {
        assert_eq!(b.0, r.0);
        assert_eq!(b.1[0], r.1[0]);
        assert!(b.1[1] == r.1[1] || (b.1[1].is_nan() && r.1[1].is_nan()));
    }
    let attrs = run.attributes().unwrap();
    assert!(attrs.contains(&("parameters".into(), "{\"dx\":0.02}".into())));
    assert!(attrs.contains(&("case".into(), "synthetic".into())));
    assert!(attrs
        .iter()
        .any(|(k, v)| k == "creator" && v.starts_with("mdbc_isph ")));
    drop(run);

    // h5py, following the recipe of docs/hdf5-layout.md.
    let dump = h5py_dump(&path, false);
    assert_eq!(dump.frames.len(), 4);
    for (k, (t, step, f)) in frames.iter().enumerate() {
        dump.frames[k].assert_matches(&FrameSums::of(k, *t, *step, f));
    }
    assert_eq!(dump.probe_names, ["p_a", "eta"]);
    assert_eq!(dump.probes.len(), 3);
    assert_eq!(dump.probes[1], vec![0.005, 2.0, 0.25]);
    assert!(dump.probes[0][2].is_nan());
    assert!(dump
        .attributes
        .contains(&("parameters".into(), "{\"dx\":0.02}".into())));
    assert!(dump
        .attributes
        .contains(&("mdbc_isph_layout".into(), "1".into())));

    // A cleanly closed file needs no recovery and is left untouched.
    let before = fs::read(&path).unwrap();
    assert_eq!(recover(&path).unwrap(), 4);
    assert_eq!(fs::read(&path).unwrap(), before);
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_rejected_and_leaves_the_file_usable() {
    let dir = scratch("bad_input");
    let path = dir.join("run.h5");
    for names in [&["t"][..], &["a/b"], &[""], &["a", "a"]] {
        let e = Hdf5Output::create(&path, &[], names).unwrap_err();
        assert!(invalid_input(&e), "{names:?}: {e}");
    }
    let e = Hdf5Output::create(&path, &[("", "x".into())], &[]).unwrap_err();
    assert!(invalid_input(&e), "{e}");

    let mut out = Hdf5Output::create(&path, &[], &["p"]).unwrap();
    let mut bad = synthetic(10, 0);
    bad.pressure.pop();
    assert!(invalid_input(&out.write_frame(0.0, 0, &bad).unwrap_err()));
    assert!(invalid_input(
        &out.write_frame(f64::NAN, 0, &synthetic(10, 0)).unwrap_err()
    ));
    assert!(invalid_input(
        &out.append_probe_row(0.0, &[1.0, 2.0]).unwrap_err()
    ));
    assert!(invalid_input(
        &out.append_probe_rows(&[(0.0, vec![1.0]), (1.0, vec![])])
            .unwrap_err()
    ));
    out.append_probe_row(0.5, &[7.0]).unwrap();
    out.write_frame(0.5, 3, &synthetic(10, 5)).unwrap();
    out.close().unwrap();
    let run = Hdf5Run::open(&path).unwrap();
    assert_eq!(run.frame_count(), 1);
    assert_eq!(run.read_frame(0).unwrap().fields, synthetic(10, 5));
    assert_eq!(run.read_probes().unwrap(), vec![(0.5, vec![7.0])]);
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn still_water_pressure_is_hydrostatic_in_the_file() {
    const DEPTH: f64 = 0.5;
    const DX: f64 = 0.02;
    let params = Parameters {
        dx: DX,
        ..Parameters::default()
    };
    let (rho, g) = (params.rho, params.gravity.norm());
    let json = serde_json::to_string(&params).unwrap();
    let mut solver = Solver::new(params, &presets::still_tank(1.0, DEPTH, 0.7)).unwrap();
    let dir = scratch("still");
    let path = dir.join("still.h5");
    let mut out =
        Hdf5Output::create(&path, &[("parameters", json.clone())], &["p_bottom"]).unwrap();
    let probe = |s: &Solver| s.pressure_at(Vector::new(0.5, 0.0)).unwrap_or(f64::NAN);
    out.append_probe_row(solver.time(), &[probe(&solver)])
        .unwrap();
    out.write_frame(solver.time(), solver.steps(), &solver.fields())
        .unwrap();
    for _ in 0..40 {
        solver.step().unwrap();
        out.append_probe_row(solver.time(), &[probe(&solver)])
            .unwrap();
        if solver.steps() % 20 == 0 {
            out.write_frame(solver.time(), solver.steps(), &solver.fields())
                .unwrap();
        }
    }
    let last = solver.fields();
    out.close().unwrap();

    // h5py reads the last frame's fluid particles and checks p = rho g (H - y).
    let script = r#"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
v, s = f["VTKHDF"], f["VTKHDF/Steps"]
k = int(s.attrs["NSteps"]) - 1
n = int(v["NumberOfPoints"][s["PartOffsets"][k]])
o = int(s["PointOffsets"][k])
y = v["Points"][o:o + n, 1]
ko = int(s["PointDataOffsets/kind"][k])
po = int(s["PointDataOffsets/pressure"][k])
fluid = v["PointData/kind"][ko:ko + n] == 0
p = v["PointData/pressure"][po:po + n]
rho, g, H, dx = (float(a) for a in sys.argv[2:6])
err = p[fluid] - rho * g * (H - y[fluid])
shifted = p[fluid] - rho * g * (H - 0.5 * dx - y[fluid])
print(k + 1, int(f["frames/step"][k]), int(fluid.sum()), repr(float(err.mean())),
      repr(float(np.abs(err).max())), repr(float(np.abs(shifted).max())), len(f["probes/t"]),
      repr(float(f["probes/p_bottom"][-1])))
"#;
    let out = run_python(
        &h5py_python(),
        script,
        &[
            path.to_str().unwrap(),
            &rho.to_string(),
            &g.to_string(),
            &DEPTH.to_string(),
            &DX.to_string(),
        ],
    );
    let w: Vec<&str> = out.split_whitespace().collect();
    let (frames, step, n_fluid): (usize, u64, usize) = (
        w[0].parse().unwrap(),
        w[1].parse().unwrap(),
        w[2].parse().unwrap(),
    );
    let num = |i: usize| w[i].parse::<f64>().unwrap();
    let (mean, max, max_shifted) = (num(3), num(4), num(5));
    let (rows, p_bottom): (usize, f64) = (w[6].parse().unwrap(), num(7));
    let rho_g_dx = rho * g * DX;
    println!(
        "still water, dx = {DX}, {step} steps: {n_fluid} fluid particles; p - rho g (H - y): mean \
         {mean:.1} Pa, largest {max:.1} Pa; |p - rho g (H - dx/2 - y)| up to {max_shifted:.2} Pa \
         (rho g dx = {rho_g_dx:.1} Pa, rho g H = {:.1} Pa); floor probe {p_bottom:.1} Pa",
        rho * g * DEPTH
    );
    assert_eq!(frames, 3);
    assert_eq!(step, 40);
    assert_eq!(n_fluid, last.kind.iter().filter(|&&k| k == 0).count());
    assert_eq!(rows, 41);
    // The PPE imposes p = 0 on the free-surface particles, whose centres lie dx/2 below the
    // water surface y = H, so the column reads rho g (H - dx/2 - y): a mean offset of
    // -rho g dx/2 (-98 Pa), within 10 % of it.
    assert!(
        (mean + 0.5 * rho_g_dx).abs() < 0.05 * rho_g_dx,
        "mean deviation {mean} Pa"
    );
    // Against that profile every fluid particle lies within 0.1 rho g dx (19.6 Pa, 0.4 % of
    // rho g H) after 40 steps from rest (measured: under 1 Pa). A field read from the wrong
    // frame, offset or column, or y taken from the top, misses by hundreds of Pa.
    assert!(
        max_shifted < 0.1 * rho_g_dx,
        "largest deviation {max_shifted} Pa"
    );
    assert!(
        max < 0.6 * rho_g_dx,
        "largest deviation from rho g (H - y): {max} Pa"
    );
    // The floor probe (a kernel average at y = 0) reads the same profile at the floor.
    assert!(
        (p_bottom - rho * g * (DEPTH - 0.5 * DX)).abs() < 0.1 * rho_g_dx,
        "floor pressure {p_bottom} Pa"
    );
    let _ = fs::remove_dir_all(&dir);
}

/// Particles per frame of the killed writer: about 1.2 MB of data a frame, so that the writer
/// spends most of its time inside `write_frame` and the kill lands in the middle of one.
const KILL_N: usize = 20_000;

/// Frames the child writer writes at most past the one it is to be killed in, so that it stops
/// by itself (and its file stays small) should the kill not come.
const KILL_SPARE_FRAMES: usize = 20;

/// The writer run as a child process by [`a_writer_killed_mid_run_keeps_every_reported_frame`]:
/// with `MDBC_ISPH_HDF5_CHILD` set to a file path and `MDBC_ISPH_HDF5_CHILD_FRAMES` to a number
/// of frames, writes up to that many frames of [`synthetic`] fields and a probe row each,
/// printing `begin k` before and `done k` after each frame, each on a line of its own.
#[test]
#[ignore = "child process of a_writer_killed_mid_run_keeps_every_reported_frame"]
fn hdf5_child_writer() {
    use std::io::Write;
    let (Ok(path), Ok(frames)) = (
        std::env::var("MDBC_ISPH_HDF5_CHILD"),
        std::env::var("MDBC_ISPH_HDF5_CHILD_FRAMES"),
    ) else {
        println!("not run: this is the child process of the kill test");
        return;
    };
    let frames: usize = frames.parse().unwrap();
    let mut out = Hdf5Output::create(Path::new(&path), &[("case", "kill".into())], &["k"]).unwrap();
    let stdout = io::stdout();
    // The test harness has printed `test hdf5_child_writer ... ` without a line break.
    writeln!(stdout.lock()).unwrap();
    for k in 0..frames {
        out.append_probe_row(k as f64, &[k as f64]).unwrap();
        writeln!(stdout.lock(), "begin {k}").unwrap();
        out.write_frame(0.01 * k as f64, 10 * k as u64, &synthetic(KILL_N, k))
            .unwrap();
        writeln!(stdout.lock(), "done {k}").unwrap();
    }
}

/// Starts the child writer on `path`, waits until it has begun frame `kill_at` and `delay`
/// more, kills it with SIGKILL and returns the number of frames it reported done.
fn write_and_kill(path: &Path, kill_at: usize, delay: Duration) -> usize {
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "hdf5_child_writer",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("MDBC_ISPH_HDF5_CHILD", path)
        .env(
            "MDBC_ISPH_HDF5_CHILD_FRAMES",
            (kill_at + KILL_SPARE_FRAMES).to_string(),
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the child writer");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let mut done = 0;
    let mut began = false;
    for line in lines.by_ref() {
        let line = line.unwrap();
        if let Some(k) = line.strip_prefix("done ") {
            done = k.parse::<usize>().unwrap() + 1;
        }
        if line == format!("begin {kill_at}") {
            began = true;
            break;
        }
    }
    assert!(began, "the child writer ended before frame {kill_at}");
    std::thread::sleep(delay);
    // `Child::kill` sends SIGKILL on Unix: no destructor, no flush, no atexit handler runs.
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the child writer was not killed");
    // Lines written before the kill that were not read yet still count.
    for line in lines {
        let Ok(line) = line else { break };
        if let Some(k) = line.strip_prefix("done ") {
            done = k.parse::<usize>().unwrap() + 1;
        }
    }
    done
}

#[test]
fn a_writer_killed_mid_run_keeps_every_reported_frame() {
    let dir = scratch("kill");
    // A frame of the child takes about 5 ms to write here: killing 0 to 4 ms after it began
    // interrupts it at different stages (data, first flush, index, second flush, fsync), in
    // the first frame and in later ones.
    for (kill_at, delay_us) in [
        (0, 0),
        (2, 1000),
        (3, 2500),
        (6, 4000),
        (9, 500),
        (17, 3000),
    ] {
        let path = dir.join(format!("killed_{kill_at}.h5"));
        let reported = write_and_kill(&path, kill_at, Duration::from_micros(delay_us));
        assert!(reported >= kill_at, "reported {reported} frames");

        // The file is still marked as being written: a plain open fails, SWMR-read works.
        let run = Hdf5Run::open(&path).unwrap();
        assert!(run.needs_recovery());
        let count = run.frame_count();
        // Every frame reported done is there, and at most the one being written besides.
        assert!(
            count >= reported && count <= reported + 1,
            "killed at frame {kill_at}: {count} frames in the file, {reported} reported"
        );
        for k in 0..count {
            let f = run.read_frame(k).unwrap();
            assert_eq!((f.time, f.step), (0.01 * k as f64, 10 * k as u64));
            assert_eq!(f.fields, synthetic(KILL_N, k), "frame {k}");
        }
        let probes = run.read_probes().unwrap();
        assert!(probes.len() >= count, "{} probe rows", probes.len());
        for (i, (t, v)) in probes.iter().enumerate() {
            assert_eq!((*t, v[0]), (i as f64, i as f64));
        }
        drop(run);

        // h5py reads it in SWMR mode and finds the same frames.
        let dump = h5py_dump(&path, true);
        assert_eq!(dump.frames.len(), count);
        for (k, sums) in dump.frames.iter().enumerate() {
            let expected = synthetic(KILL_N, k);
            sums.assert_matches(&FrameSums::of(k, 0.01 * k as f64, 10 * k as u64, &expected));
        }

        // Recovery rewrites it so that a plain open (ParaView's) works, with the same frames.
        assert_eq!(recover(&path).unwrap(), count);
        let run = Hdf5Run::open(&path).unwrap();
        assert!(!run.needs_recovery());
        assert_eq!(run.frame_count(), count);
        if count > 0 {
            assert_eq!(
                run.read_frame(count - 1).unwrap().fields,
                synthetic(KILL_N, count - 1)
            );
        }
        drop(run);
        let dump = h5py_dump(&path, false);
        assert_eq!(dump.frames.len(), count);
        assert!(dump
            .attributes
            .contains(&("case".to_string(), "kill".to_string())));
        assert!(dump.probes.len() >= count);
        println!(
            "killed {delay_us} us into frame {kill_at}: {reported} frames reported done, \
             {count} in the file"
        );
    }
    let _ = fs::remove_dir_all(&dir);
}

/// Opens the file with VTK's `vtkHDFReader` (ParaView's reader of `.vtkhdf`) and prints, per
/// time step: time, points, cells, type of cell 0, sum of y, sum of pressure, sum of kind.
const VTK_DUMP: &str = r#"
import sys
from vtkmodules.vtkIOHDF import vtkHDFReader
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as S
r = vtkHDFReader()
r.SetFileName(sys.argv[1])
r.UpdateInformation()
times = r.GetOutputInformation(0).Get(S.TIME_STEPS()) or [None]
for t in times:
    if t is None:
        r.Update()
    else:
        r.UpdateTimeStep(t)
    d = r.GetOutput()
    n = d.GetNumberOfPoints()
    pd = d.GetPointData()
    p, kind = pd.GetArray("pressure"), pd.GetArray("kind")
    print(repr(t), n, d.GetNumberOfCells(), d.GetCellType(0),
          repr(sum(d.GetPoint(i)[1] for i in range(n))),
          repr(sum(p.GetValue(i) for i in range(n))),
          sum(kind.GetValue(i) for i in range(n)),
          pd.GetArray("velocity").GetNumberOfComponents())
"#;

#[test]
fn paraview_reader_opens_the_file_when_vtk_is_installed() {
    let Some(py) = python_with("vtkmodules.vtkIOHDF") else {
        println!(
            "skipped: no Python interpreter among {:?} has the vtk package (pip install vtk); \
             set MDBC_ISPH_PYTHON to one that has",
            python_candidates()
        );
        return;
    };
    let dir = scratch("vtk");
    let path = dir.join("run.vtkhdf");
    let mut out = Hdf5Output::create(&path, &[], &[]).unwrap();
    let mut frames = Vec::new();
    for (k, n) in [(0, 30), (1, 30), (2, 30), (3, 25), (4, 25)] {
        let mut f = synthetic(n, k);
        if k == 2 {
            f.kind[0] = 1 - f.kind[0];
        }
        let t = 0.1 * k as f64;
        out.write_frame(t, k as u64, &f).unwrap();
        frames.push((t, f));
    }
    out.close().unwrap();
    let printed = run_python(&py, VTK_DUMP, &[path.to_str().unwrap()]);
    let lines: Vec<&str> = printed.lines().collect();
    assert_eq!(lines.len(), frames.len(), "{printed}");
    for (line, (t, f)) in lines.iter().zip(&frames) {
        let w: Vec<&str> = line.split_whitespace().collect();
        let n = f.position.len();
        assert_eq!(w[0].parse::<f64>().unwrap(), *t);
        assert_eq!(w[1].parse::<usize>().unwrap(), n, "{line}");
        assert_eq!(w[2].parse::<usize>().unwrap(), n, "{line}");
        assert_eq!(w[3], "1", "cell type VTK_VERTEX: {line}");
        let y: f64 = f.position.iter().map(|r| r.y).sum();
        let p: f64 = f.pressure.iter().sum();
        assert!((w[4].parse::<f64>().unwrap() - y).abs() <= 1e-9 * y.abs().max(1.0));
        assert!((w[5].parse::<f64>().unwrap() - p).abs() <= 1e-9 * p.abs().max(1.0));
        let kind: u64 = f.kind.iter().map(|&k| k as u64).sum();
        assert_eq!(w[6].parse::<u64>().unwrap(), kind, "{line}");
        assert_eq!(w[7], "3");
    }
    let _ = fs::remove_dir_all(&dir);
}
