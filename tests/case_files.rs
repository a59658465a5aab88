//! Case files: the shipped cases parse, build the same particles as the presets and run coarse;
//! bad files fail with messages that name the key and the line; the `run` command writes its
//! outputs, read back independently (Python's standard library) and checked against hydrostatics.

use mdbc_isph::case::run::Run;
use mdbc_isph::case::{Case, CaseError, Override};
use mdbc_isph::geometry::{self, presets, GeometryOptions};
use mdbc_isph::output::csv;
use mdbc_isph::Parameters;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("cases")
}

fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = fs::read_dir(cases_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("mdbc_isph_test_case_{name}_{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn parse_err(text: &str) -> CaseError {
    Case::parse(text, "test.toml").expect_err("the case must be rejected")
}

/// A coarse still tank whose last table is `[parameters]`, so lines appended to it are
/// parameters (or start tables of their own).
const TANK: &str = r#"
t_end = 0.01
[[walls]]
id = 1
points = [[0.0, 0.7], [0.0, 0.0], [1.0, 0.0], [1.0, 0.7]]
fluid_side = "left"
[[fluid]]
type = "rectangle"
min = [0.0, 0.0]
max = [1.0, 0.5]
[parameters]
dx = 0.05
"#;

#[test]
fn shipped_cases_parse_and_run_coarse() {
    let files = shipped();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for must in ["still_water.toml", "dambreak_lobovsky.toml"] {
        assert!(names.iter().any(|n| n == must), "{must} missing: {names:?}");
    }
    for path in files {
        let overrides = [
            Override::new("parameters.dx", "0.02"),
            Override::new("t_end", "0.01"),
            Override::new("output.frame_interval", "0.005"),
        ];
        let (case, as_run) =
            Case::load(&path, &overrides).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!case.probes.is_empty(), "{}", path.display());
        let dir = scratch(&format!(
            "coarse_{}",
            path.file_stem().unwrap().to_string_lossy()
        ));
        let outcome = Run::start(&case, &as_run, &dir)
            .unwrap()
            .run(|_| {})
            .unwrap();
        assert_eq!(outcome.failure, None, "{}", path.display());
        assert_eq!(outcome.summary["status"], "completed");
        assert!((outcome.summary["t_reached"].as_f64().unwrap() - 0.01).abs() < 1e-12);
        // The probe log has one column per probe, named as in the case, and a row per step, or
        // with a probe interval a row at t = 0 and one per interval (the steps, under 1 ms at
        // this dx, are shorter than the wave cases' 5 ms interval).
        let log = fs::read_to_string(dir.join("probes.csv")).unwrap();
        let header: Vec<&str> = log.lines().next().unwrap().split(',').collect();
        let mut want = vec!["t"];
        want.extend(case.probes.iter().map(|p| p.name()));
        assert_eq!(header, want);
        let rows = log.lines().count() - 1;
        let interval = case.output.probe_interval;
        let expected = if interval > 0.0 {
            (case.t_end / interval).round() as u64 + 1
        } else {
            outcome.summary["steps"].as_u64().unwrap() + 1
        };
        assert_eq!(rows as u64, expected, "{}", path.display());
        // Frames at 0, 0.005 and 0.01 s; the case as run holds the overrides.
        assert_eq!(outcome.summary["frames"], 3);
        let written = fs::read_to_string(dir.join("case.toml")).unwrap();
        let (again, _) = Case::parse_with_overrides(&written, "case.toml", &[]).unwrap();
        assert_eq!(again, case);
        fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn shipped_cases_build_the_preset_particles() {
    // At each file's own dx, the case's geometry generates exactly the preset's particles.
    let opts = GeometryOptions::default();
    for (file, preset) in [
        ("still_water.toml", presets::still_tank(1.0, 0.5, 0.7)),
        ("dambreak_lobovsky.toml", presets::lobovsky_tank()),
    ] {
        let (case, _) = Case::load(&cases_dir().join(file), &[]).unwrap();
        let dx = case.parameters().unwrap().dx;
        let from_case = case.generate().unwrap();
        let from_preset = geometry::generate(&preset, dx, &opts).unwrap();
        assert_eq!(from_case.fluid.len(), from_preset.fluid.len(), "{file}");
        assert_eq!(from_case.dummies.len(), from_preset.dummies.len(), "{file}");
        assert_eq!(from_case, from_preset, "{file}");
        assert_eq!(case.geometry(), preset, "{file}");
    }
    let (still, _) = Case::load(&cases_dir().join("still_water.toml"), &[]).unwrap();
    assert_eq!(still.parameters().unwrap().dx, 0.01);
    assert_eq!(still.t_end, 5.0);
    let (dam, _) = Case::load(&cases_dir().join("dambreak_lobovsky.toml"), &[]).unwrap();
    assert_eq!(dam.parameters().unwrap().dx, 0.005);
    assert_eq!(dam.t_end, 3.0);
    let names: Vec<&str> = dam.probes.iter().map(|p| p.name()).collect();
    assert_eq!(
        names,
        ["P1", "P2", "P3", "P4", "H1", "H2", "H3", "H4", "front"]
    );
}

#[test]
fn the_case_parameters_mirror_every_parameter() {
    // Every key of `Parameters` (as serialised) is a key of `[parameters]`, apart from the time
    // stepping, which the case spreads over flat keys.
    let params = serde_json::to_value(Parameters::default()).unwrap();
    let case = serde_json::to_value(mdbc_isph::case::CaseParameters::default()).unwrap();
    for key in params.as_object().unwrap().keys() {
        if key != "time_stepping" {
            assert!(case.get(key).is_some(), "`{key}` missing from [parameters]");
        }
    }
    // Defaults are the library's, and a changed value reaches the solver's parameters.
    let case = Case::parse(TANK, "t.toml").unwrap();
    assert_eq!(
        case.parameters().unwrap(),
        Parameters {
            dx: 0.05,
            ..Parameters::default()
        }
    );
    let text = format!("{TANK}time_stepping = \"fixed\"\ndt = 1e-4\nppe_preconditioner = \"jacobi\"\nn_layers = 4\n");
    let p = Case::parse(&text, "t.toml").unwrap().parameters().unwrap();
    assert_eq!(
        p.time_stepping,
        mdbc_isph::params::TimeStepping::Fixed(1e-4)
    );
    assert_eq!(
        p.ppe_preconditioner,
        mdbc_isph::params::PpePreconditioner::Jacobi
    );
    assert_eq!(p.n_layers, Some(4));
}

#[test]
fn unknown_keys_are_errors_with_key_and_line() {
    let e = parse_err("t_end = 1.0\n[parameters]\ndx = 0.01\nh_over_dxx = 1.5\n");
    assert_eq!(e.line, Some(4), "{e}");
    let m = e.to_string();
    assert!(m.starts_with("test.toml:4:"), "{m}");
    assert!(m.contains("unknown field `h_over_dxx`"), "{m}");
    // At the top level, and inside an array of tables.
    let e = parse_err("t_end = 1.0\nend_time = 2.0\n");
    assert_eq!(e.line, Some(2));
    assert!(e.to_string().contains("`end_time`"), "{e}");
    let e = parse_err(&format!(
        "{TANK}[[probes]]\nname = \"p\"\ntype = \"pressure\"\npoint = [0.5, 0.0]\nradius = 0.01\n"
    ));
    assert_eq!(e.line, Some(TANK.lines().count() as u32 + 5), "{e}");
    assert!(e.to_string().contains("unknown field `radius`"), "{e}");
    let e = parse_err(&format!(
        "{TANK}[[probes]]\nname = \"p\"\ntype = \"pressur\"\nx = 0.5\n"
    ));
    assert!(e.to_string().contains("unknown variant `pressur`"), "{e}");
    assert_eq!(e.line, Some(TANK.lines().count() as u32 + 3), "{e}");
}

#[test]
fn wrong_types_and_bad_values_are_named() {
    // A string for a number.
    let e = parse_err("t_end = 1.0\n[parameters]\ndx = \"0.01\"\n");
    assert_eq!((e.line, e.column), (Some(3), Some(6)), "{e}");
    assert!(
        e.to_string()
            .contains("invalid type: string \"0.01\", expected f64"),
        "{e}"
    );
    // A negative spacing: the key, the value and the rule, at the value's line.
    let e = parse_err("t_end = 1.0\n\n[parameters]\ndx = -0.01\n");
    assert_eq!(e.key.as_deref(), Some("parameters.dx"));
    assert_eq!(e.line, Some(4), "{e}");
    assert_eq!(
        e.to_string(),
        "test.toml:4:6: `parameters.dx` = -0.01: must be finite and > 0"
    );
    // An end time before the start.
    for t in ["-1.0", "0.0"] {
        let e = parse_err(&format!("t_end = {t}\n"));
        assert_eq!(e.key.as_deref(), Some("t_end"));
        assert_eq!(e.line, Some(1));
        assert!(e.to_string().contains("before the run starts"), "{e}");
    }
    // A missing required key.
    let e = parse_err("[parameters]\ndx = 0.01\n");
    assert!(e.to_string().contains("missing field `t_end`"), "{e}");
    // Values the types allow but the case does not.
    let e = parse_err(&format!("{TANK}[output]\nframe_interval = -0.1\n"));
    assert_eq!(e.key.as_deref(), Some("output.frame_interval"));
    assert_eq!(e.line, Some(TANK.lines().count() as u32 + 2), "{e}");
    let e = parse_err(&format!(
        "{TANK}[[probes]]\nname = \"f\"\ntype = \"wall-force\"\nwall = 7\ncomponent = \"x\"\n"
    ));
    assert_eq!(e.key.as_deref(), Some("probes.0.wall"));
    assert!(e.to_string().contains("names no wall"), "{e}");
    let e = parse_err(&format!("{TANK}[parameters.x]\n"));
    assert_eq!(e.line, Some(TANK.lines().count() as u32 + 1), "{e}");
    let e = parse_err(&format!("{TANK}time_stepping = \"fixed\"\n"));
    assert_eq!(e.key.as_deref(), Some("parameters.dt"), "{e}");
    let e = parse_err(&format!(
        "{TANK}[ppe]\nbackend = \"native\"\npetsc_options = \"-ksp_type cg\"\n"
    ));
    assert_eq!(e.key.as_deref(), Some("ppe.petsc_options"), "{e}");
    // Not TOML at all.
    let e = parse_err("t_end = = 1\n");
    assert_eq!(e.line, Some(1), "{e}");
}

#[test]
fn overrides_set_dotted_keys_and_name_themselves_in_errors() {
    let set = |k: &str, v: &str| Override::new(k, v);
    let (case, as_run) = Case::parse_with_overrides(
        &format!("# a comment\n{TANK}"),
        "t.toml",
        &[
            set("parameters.h_over_dx", "1.5"),
            set("t_end", "0.5"),
            set("walls.0.condition", "free-slip"),
            set("output.checkpoint_interval", "0.1"),
            set("ppe.backend", "native"),
        ],
    )
    .unwrap();
    assert_eq!(case.parameters.h_over_dx, 1.5);
    assert_eq!(case.t_end, 0.5);
    assert_eq!(case.output.checkpoint_interval, 0.1);
    assert_eq!(
        case.walls[0].condition,
        mdbc_isph::case::CaseCondition::FreeSlip
    );
    assert!(as_run.starts_with("# a comment\n"), "{as_run}");
    assert_eq!(Case::parse(&as_run, "as-run").unwrap(), case);

    let err = |o: Override| Case::parse_with_overrides(TANK, "t.toml", &[o]).unwrap_err();
    let e = err(set("parameters.dxx", "1"));
    assert_eq!(e.from_override.as_deref(), Some("parameters.dxx=1"));
    assert!(e.to_string().contains("in `--set parameters.dxx=1`"), "{e}");
    assert!(e.to_string().contains("unknown field `dxx`"), "{e}");
    let e = err(set("parameters.dx", "-1"));
    assert_eq!(e.key.as_deref(), Some("parameters.dx"));
    assert!(e.to_string().contains("in `--set parameters.dx=-1`"), "{e}");
    let e = err(set("walls.3.id", "2"));
    assert!(e.to_string().contains("past the end"), "{e}");
    let e = err(set("parameters", "1"));
    assert!(e.to_string().contains("is a table"), "{e}");
    assert!(Override::parse("novalue").is_err());
    assert_eq!(
        Override::parse("a.b = 1").unwrap(),
        Override::new("a.b", "1")
    );
}

#[test]
fn motions_and_wall_force_probes_build() {
    // A paddle (wall 2) standing on the floor of a tank, driven by a sine; a wall-force probe on
    // it. At rest the horizontal force on the paddle is the hydrostatic thrust rho g H^2 / 2.
    let text = r#"
t_end = 0.02
[parameters]
dx = 0.05
[[walls]]
id = 1
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.7]]
fluid_side = "left"
[[walls]]
id = 2
points = [[0.0, 0.7], [0.0, 0.0]]
fluid_side = "left"
[[fluid]]
type = "polygon"
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.5], [0.0, 0.5]]
[[motions]]
type = "sine"
wall = 2
amplitude = [0.01, 0.0]
period = 1.0
[[probes]]
name = "Fx_paddle"
type = "wall-force"
wall = 2
component = "x"
"#;
    let case = Case::parse(text, "paddle.toml").unwrap();
    let g = case.geometry();
    assert_eq!(g.walls[1].motion, mdbc_isph::WallMotion::Prescribed);
    assert_eq!(g.walls[0].motion, mdbc_isph::WallMotion::Fixed);
    // Velocity of x = A sin(2 pi t / T): A 2 pi / T cos(...).
    let v = case.motions[0].velocity(0.25);
    assert!(v.x.abs() < 1e-12 && v.y == 0.0);
    let v0 = case.motions[0].velocity(0.0);
    assert!((v0.x - 0.01 * 2.0 * std::f64::consts::PI).abs() < 1e-12);
    let dir = scratch("paddle");
    let outcome = Run::start(&case, text, &dir).unwrap().run(|_| {}).unwrap();
    assert_eq!(outcome.failure, None);
    let log = fs::read_to_string(dir.join("probes.csv")).unwrap();
    let last: Vec<f64> = log
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| csv::parse_value(c).unwrap())
        .collect();
    // The paddle's normal into the water is +x, so F = -sum p n ds points to -x: the water
    // pushes the paddle away from itself.
    let thrust = 1000.0 * 9.81 * 0.5 * 0.5 / 2.0;
    // Coarse (dx = 0.05, ten particle rows), just started, the wall moving at 6 cm/s: within
    // 20 % of the hydrostatic thrust. The top row at H - dx/2 carries p = 0, so the discrete
    // thrust is rho g (H - dx/2)^2 / 2, 10 % below; measured -1128 N/m against -1226 N/m. The
    // margin covers the start-up transient of a 0.02 s run and the kernel-averaged probe.
    assert!(
        (last[1] + thrust).abs() < 0.2 * thrust,
        "force {} against -{thrust}",
        last[1]
    );
    fs::remove_dir_all(&dir).unwrap();
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mdbc-isph"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_command_reports_a_bad_case_file_in_one_line() {
    let dir = scratch("cli_bad");
    let file = dir.join("bad.toml");
    fs::write(&file, "t_end = 1.0\n[parameters]\ndx = \"0.01\"\n").unwrap();
    let o = cli(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml:3:6: invalid type: string"), "{err}");
    // Nothing is written for a case that does not parse.
    assert!(!dir.join("out").exists());
    // A missing file, a --set without `=`, and --resume with nothing to resume.
    let o = cli(&["run", "nowhere.toml", "--out", "x"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nowhere.toml"));
    let o = cli(&["run", "x.toml", "--out", "x", "--set", "novalue"]);
    assert_eq!(o.status.code(), Some(2));
    let good = cases_dir().join("still_water.toml");
    let empty = dir.join("empty");
    let o = cli(&[
        "run",
        good.to_str().unwrap(),
        "--out",
        empty.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no checkpoint"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    fs::remove_dir_all(&dir).unwrap();
}

/// Reads a VTK XML PolyData file (ASCII) with Python's standard library and prints, for every
/// fluid particle, `y pressure`.
const READ_VTP: &str = r#"
import sys
import xml.etree.ElementTree as ET

root = ET.parse(sys.argv[1]).getroot()
assert root.get("type") == "PolyData", root.get("type")
arrays = {}
for a in root.iter("DataArray"):
    assert a.get("format") == "ascii", a.get("format")
    arrays[a.get("Name")] = a.text.split()
piece = root.find("PolyData/Piece")
n = int(piece.get("NumberOfPoints"))
pos = [float(v) for v in arrays["position"]]
p = [float(v) for v in arrays["pressure"]]
kind = [int(v) for v in arrays["kind"]]
assert len(pos) == 3 * n and len(p) == n and len(kind) == n
print("time", float(arrays["TimeValue"][0]))
for i in range(n):
    if kind[i] == 0:
        print(pos[3 * i + 1], p[i])
"#;

#[test]
fn still_water_output_read_back_is_hydrostatic() {
    let dir = scratch("cli_hydrostatic");
    let out = dir.join("run");
    let case = cases_dir().join("still_water.toml");
    let o = cli(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dx",
        "0.02",
        "--t-end",
        "0.1",
        "--frame-interval",
        "0.05",
        "--threads",
        "2",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in ["probes.csv", "frames.pvd", "summary.json", "case.toml"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "completed");
    assert_eq!(summary["particles"]["fluid"], 1250);
    assert_eq!(summary["parameters"]["dx"], 0.02);
    assert_eq!(summary["version"], env!("CARGO_PKG_VERSION"));
    assert!(summary["ppe_iterations"]["max"].as_u64().unwrap() > 0);
    // The stages' seconds: one tally per step of the run, their sum the total, which the
    // step's share of the wall-clock bounds (the rest is probes, frames and start-up).
    let st = &summary["stage_seconds"];
    assert_eq!(st["steps"], summary["steps"]);
    let names = [
        "neighbours",
        "operators",
        "walls",
        "turbulence",
        "predictor",
        "assembly",
        "solve",
        "corrector",
        "shifting",
        "other",
    ];
    let sum: f64 = names.iter().map(|n| st[n].as_f64().unwrap()).sum();
    let total = st["total"].as_f64().unwrap();
    assert!((sum - total).abs() <= 1e-9 * total, "{sum} against {total}");
    assert!(st["solve"].as_f64().unwrap() > 0.0 && st["neighbours"].as_f64().unwrap() > 0.0);
    assert!(total <= summary["wall_clock_s"].as_f64().unwrap(), "{st}");
    let as_run = fs::read_to_string(out.join("case.toml")).unwrap();
    assert!(as_run.contains("dx = 0.02"), "{as_run}");

    let script = dir.join("read_vtp.py");
    fs::write(&script, READ_VTP).unwrap();
    let py = Command::new("python3")
        .arg(&script)
        .arg(out.join("frame_000002.vtp"))
        .output()
        .expect("python3 runs");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    let text = String::from_utf8(py.stdout).unwrap();
    let mut lines = text.lines();
    let time: f64 = lines.next().unwrap()["time ".len()..].parse().unwrap();
    assert!((time - 0.1).abs() < 1e-12);
    let (rho, g, h, dx) = (1000.0, 9.81, 0.5, 0.02);
    let mut n = 0;
    let (mut worst, mut worst_shifted) = (0.0f64, 0.0f64);
    for l in lines {
        let (y, p): (f64, f64) = {
            let mut it = l.split_whitespace().map(|v| v.parse::<f64>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        };
        n += 1;
        worst = worst.max((p - rho * g * (h - y)).abs());
        worst_shifted = worst_shifted.max((p - rho * g * (h - 0.5 * dx - y)).abs());
    }
    assert_eq!(n, 1250);
    // The top row of particles, at y = H - dx/2, is the free surface and carries p = 0, so the
    // discrete water is hydrostatic from H - dx/2 down: against rho g (H - y) the pressure is
    // off by up to rho g dx / 2 (98 Pa). Against rho g (H - dx/2 - y) the scheme (first-order
    // mirror pressures, corrected gradients, PPE tolerance 1e-8) is exact up to the pressure
    // waves of the start from rest: measured 6.4 Pa (0.13 % of rho g H = 4905 Pa) at dx = 0.02,
    // t = 0.1 s. The bounds are rho g dx / 2 + 1 % of rho g H and 1 % of rho g H: loose enough for
    // roundoff differences between machines, tight enough to catch a pressure off by one
    // particle row (rho g dx = 4 %) or a wrong sign of gravity.
    let scale = rho * g * h;
    assert!(
        worst <= 0.5 * rho * g * dx + 0.01 * scale,
        "largest error {worst} Pa against rho g (H - y)"
    );
    assert!(
        worst_shifted <= 0.01 * scale,
        "largest error {worst_shifted} Pa against rho g (H - dx/2 - y)"
    );
    // The floor probe reads the hydrostatic floor pressure within the same bounds.
    let log = fs::read_to_string(out.join("probes.csv")).unwrap();
    let last: Vec<f64> = log
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| csv::parse_value(c).unwrap())
        .collect();
    assert!((last[0] - 0.1).abs() < 1e-12);
    assert!(
        (last[1] - scale).abs() <= 0.5 * rho * g * dx + 0.01 * scale,
        "p_bottom {}",
        last[1]
    );
    assert!((last[2] - h).abs() < 0.5 * dx, "eta_mid {}", last[2]);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_geometry_command_draws_a_case_file() {
    let dir = scratch("cli_geometry_case");
    let svg = dir.join("still.svg");
    let case = cases_dir().join("still_water.toml");
    let o = cli(&[
        "geometry",
        case.to_str().unwrap(),
        "--dx",
        "0.05",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("fluid particles: 200"), "{stdout}");
    assert!(fs::read_to_string(&svg).unwrap().contains("<svg"));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_solver_failure_is_one_line_and_leaves_readable_outputs() {
    // One PPE iteration cannot reach a 1e-14 residual: the first step fails.
    let dir = scratch("cli_failure");
    let out = dir.join("run");
    let case = cases_dir().join("still_water.toml");
    let o = cli(&[
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dx",
        "0.05",
        "--set",
        "parameters.ppe_max_iterations=1",
        "--set",
        "parameters.ppe_tolerance=1e-14",
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("did not converge"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    assert!(summary["error"]
        .as_str()
        .unwrap()
        .contains("did not converge"));
    let log = fs::read_to_string(out.join("probes.csv")).unwrap();
    assert_eq!(log.lines().count(), 2, "{log}");
    assert!(fs::read_to_string(out.join("frames.pvd"))
        .unwrap()
        .contains("frame_000000.vtp"));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_shorter_than_its_first_step_ends_at_t_end() {
    // The flat flume at dx = 0.05 m takes a first step of about 2.3 ms (the water at rest, the
    // step set by gravity); a run to 1 ms must still end at 1 ms, with its last frame there,
    // not one step past it.
    let overrides = [
        Override::new("parameters.dx", "0.05"),
        Override::new("t_end", "0.001"),
    ];
    let (case, as_run) =
        Case::load(&cases_dir().join("flume_second_order.toml"), &overrides).unwrap();
    let dir = scratch("short_first_step");
    let outcome = Run::start(&case, &as_run, &dir)
        .unwrap()
        .run(|_| {})
        .unwrap();
    assert_eq!(outcome.failure, None);
    let reached = outcome.summary["t_reached"].as_f64().unwrap();
    assert!((reached - 0.001).abs() < 1e-12, "ended at {reached} s");
    assert_eq!(outcome.summary["frames"], 2);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_lands_on_its_frames_without_sliver_steps() {
    // The shipped dam break at dx = 20 mm to 0.3 s, a frame every 0.02 s. One `advance` is one
    // step, of the time-step rule's length, half the rest before a frame, or the rest: never
    // shorter than half the shorter of the lengths the rule chose for it and for the step
    // before (the rest after a step of the rule's length is at least that length, the rest
    // after a half is the other half). Before the rule was the solver's, this run landed
    // 6.2 us short of the frame at 0.26 s with a step of the rule's 2.2 ms and took the 6.2 us
    // as a step of its own, which scales the PPE's volume-error source by 1 / dt^2.
    let overrides = [
        Override::new("parameters.dx", "0.02"),
        Override::new("t_end", "0.3"),
    ];
    let (case, as_run) =
        Case::load(&cases_dir().join("dambreak_lobovsky.toml"), &overrides).unwrap();
    assert_eq!(case.output.frame_interval, 0.02);
    let dir = scratch("landings");
    let mut run = Run::start(&case, &as_run, &dir).unwrap();
    let mut chosen_before = f64::INFINITY;
    let mut shortest = f64::INFINITY;
    let mut times = Vec::new();
    let mut multi_step = 0;
    while !run.finished() {
        let (t0, steps0, chosen) = (
            run.solver().time(),
            run.solver().steps(),
            run.solver().next_dt(),
        );
        run.advance().unwrap().unwrap();
        let dt = run.solver().time() - t0;
        multi_step += usize::from(run.solver().steps() != steps0 + 1);
        let floor = 0.5 * chosen.min(chosen_before);
        assert!(
            dt >= floor * (1.0 - 1e-9),
            "a step of {dt:e} s at t = {t0} s, the rule's {chosen:e} s (before: {chosen_before:e} s)"
        );
        shortest = shortest.min(dt / chosen);
        chosen_before = chosen;
        times.push(run.solver().time());
    }
    assert_eq!(multi_step, 0, "advances of more than one step");
    let outcome = run.finish(None).unwrap();
    assert_eq!(
        outcome.summary["frames"], 16,
        "frames at 0, 0.02, ..., 0.3 s"
    );
    let rows = fs::read_to_string(dir.join("probes.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(
        rows,
        times.len() + 2,
        "a header, the row at t = 0 and one row per step"
    );
    for k in 1..=15 {
        let frame = k as f64 * 0.02;
        assert!(
            times.iter().any(|&t| (t - frame).abs() < 1e-12),
            "no step ends at the frame time {frame} s"
        );
    }
    assert!(shortest > 0.25, "shortest step {shortest} of the rule's");
    fs::remove_dir_all(&dir).unwrap();
}
