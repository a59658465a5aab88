//! Output: VTK frames and their collection read back, atomic replacement, CSV probe logs and the
//! command-line program.

use mdbc_isph::geometry::presets;
use mdbc_isph::output::{self, csv, OutputDir, ProbeWriter, COLLECTION_FILE};
use mdbc_isph::{Fields, Parameters, Solver, Vector};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "mdbc_isph_test_output_{name}_{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn sample_fields(shift: f64) -> Fields {
    Fields {
        position: vec![
            Vector::new(0.005 + shift, 0.005),
            Vector::new(0.015, 0.005 + shift),
            Vector::new(0.1234567, 0.2345678),
            Vector::new(-0.005, -0.005),
            Vector::new(1.61 + 0.005, -0.015),
        ],
        velocity: vec![
            Vector::new(0.1, -0.2),
            Vector::new(1.5e-7, 3.25),
            Vector::new(-2.0, 0.0),
            Vector::new(0.0, 0.0),
            Vector::new(0.0, 1e-3),
        ],
        pressure: vec![2943.0 + shift, 1.0e-3, -12.5, 2900.0, 0.0],
        kind: vec![0, 0, 0, 1, 1],
        free_surface: vec![false, true, true, false, false],
        ..Fields::default()
    }
}

/// The whitespace-separated values of the `DataArray` called `name`.
fn data_array<'a>(xml: &'a str, name: &str) -> Vec<&'a str> {
    let key = format!("Name=\"{name}\"");
    let start = xml.find(&key).unwrap_or_else(|| panic!("no array {name}"));
    let body = &xml[start..];
    let open = body.find('>').unwrap() + 1;
    let close = body.find("</DataArray>").unwrap();
    body[open..close].split_whitespace().collect()
}

fn attribute<'a>(xml: &'a str, name: &str) -> &'a str {
    let key = format!("{name}=\"");
    let start = xml.find(&key).unwrap() + key.len();
    let len = xml[start..].find('"').unwrap();
    &xml[start..start + len]
}

fn no_temporaries(dir: &Path) {
    for e in fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name();
        let name = name.to_string_lossy();
        assert!(!name.ends_with(".tmp"), "temporary file {name} left behind");
    }
}

fn check_frame(xml: &str, time: f64, f: &Fields) {
    let n = f.position.len();
    assert_eq!(attribute(xml, "NumberOfPoints"), n.to_string());
    let t: f64 = data_array(xml, "TimeValue")[0].parse().unwrap();
    assert_eq!(t, time);
    let pos = data_array(xml, "position");
    let vel = data_array(xml, "velocity");
    let p = data_array(xml, "pressure");
    let kind = data_array(xml, "kind");
    let fs_flag = data_array(xml, "free_surface");
    let id = data_array(xml, "id");
    assert_eq!(pos.len(), 3 * n);
    assert_eq!(vel.len(), 3 * n);
    for i in 0..n {
        let v = |s: &[&str], k: usize| s[3 * i + k].parse::<f32>().unwrap();
        assert_eq!(v(&pos, 0), f.position[i].x as f32);
        assert_eq!(v(&pos, 1), f.position[i].y as f32);
        assert_eq!(v(&pos, 2), 0.0);
        assert_eq!(v(&vel, 0), f.velocity[i].x as f32);
        assert_eq!(v(&vel, 1), f.velocity[i].y as f32);
        assert_eq!(p[i].parse::<f32>().unwrap(), f.pressure[i] as f32);
        assert_eq!(kind[i].parse::<u8>().unwrap(), f.kind[i]);
        assert_eq!(fs_flag[i].parse::<u8>().unwrap(), f.free_surface[i] as u8);
        assert_eq!(id[i].parse::<usize>().unwrap(), i);
    }
    let conn = data_array(xml, "connectivity");
    let offsets = data_array(xml, "offsets");
    assert_eq!(conn.len(), n);
    assert_eq!(offsets.last().copied(), Some(n.to_string().as_str()));
}

#[test]
fn frames_read_back_and_are_listed_in_the_collection() {
    let dir = scratch("frames");
    let mut out = OutputDir::create(dir.join("run")).unwrap();
    let frames = [(0.0, sample_fields(0.0)), (0.02, sample_fields(0.001))];
    for (t, f) in &frames {
        out.write_frame(*t, f).unwrap();
    }
    for (i, (t, f)) in frames.iter().enumerate() {
        let name = OutputDir::frame_name(i);
        assert_eq!(name, format!("frame_{i:06}.vtp"));
        let xml = fs::read_to_string(out.path().join(&name)).unwrap();
        check_frame(&xml, *t, f);
    }
    let pvd = fs::read_to_string(out.path().join(COLLECTION_FILE)).unwrap();
    let sets: Vec<&str> = pvd.lines().filter(|l| l.contains("<DataSet")).collect();
    assert_eq!(sets.len(), frames.len());
    for (i, (line, (t, _))) in sets.iter().zip(&frames).enumerate() {
        assert_eq!(attribute(line, "file"), OutputDir::frame_name(i));
        assert_eq!(attribute(line, "timestep").parse::<f64>().unwrap(), *t);
    }
    assert_eq!(out.frames().len(), 2);
    no_temporaries(out.path());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_solver_frame_holds_every_particle() {
    let dir = scratch("solver_frame");
    let params = Parameters {
        dx: 0.05,
        ..Parameters::default()
    };
    let solver = Solver::new(params, &presets::still_tank(1.0, 0.5, 0.7)).unwrap();
    let fields = solver.fields();
    let mut out = OutputDir::create(&dir).unwrap();
    let path = out.write_frame(solver.time(), &fields).unwrap();
    let xml = fs::read_to_string(path).unwrap();
    check_frame(&xml, 0.0, &fields);
    let kinds = data_array(&xml, "kind");
    let n_fluid = kinds.iter().filter(|k| **k == "0").count();
    assert_eq!(n_fluid, solver.particles().n_fluid);
    assert_eq!(kinds.len() - n_fluid, solver.particles().n_dummy());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn mismatched_fields_are_an_error_not_a_file() {
    let dir = scratch("mismatch");
    let mut out = OutputDir::create(&dir).unwrap();
    let mut f = sample_fields(0.0);
    f.pressure.pop();
    let err = out.write_frame(0.0, &f).unwrap_err();
    assert_eq!(err.source.kind(), io::ErrorKind::InvalidInput);
    assert!(!dir.join(OutputDir::frame_name(0)).exists());
    assert!(out.frames().is_empty());
    no_temporaries(&dir);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_leaves_the_earlier_file_intact() {
    let dir = scratch("atomic");
    let mut out = OutputDir::create(&dir).unwrap();
    let target = out.write_frame(0.0, &sample_fields(0.0)).unwrap();
    let before = fs::read(&target).unwrap();
    let tmp = output::temporary_path(&target);
    assert_eq!(tmp, dir.join("frame_000000.vtp.tmp"));

    // A write that fails half-way, after some bytes reached the temporary file.
    let err = output::write_atomic_with(&target, |w| {
        w.write_all(b"<?xml version=\"1.0\"?>\n<VTKFile truncated")?;
        w.flush()?;
        // The bytes go to the temporary file; the target is untouched while writing.
        assert!(fs::read(&tmp).unwrap().starts_with(b"<?xml"));
        assert_eq!(fs::read(&target).unwrap(), before);
        Err(io::Error::other("injected failure"))
    })
    .unwrap_err();
    assert!(err.to_string().contains("injected failure"));
    assert!(err.to_string().contains("frame_000000.vtp.tmp"));
    assert_eq!(fs::read(&target).unwrap(), before);
    assert!(!tmp.exists());

    // A successful replacement: the old content stays until the rename.
    output::write_atomic_with(&target, |w| {
        w.write_all(b"new content")?;
        w.flush()?;
        assert_eq!(fs::read(&target).unwrap(), before);
        Ok(())
    })
    .unwrap();
    assert_eq!(fs::read(&target).unwrap(), b"new content");
    no_temporaries(&dir);
    fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn an_unwritable_directory_gives_an_error_naming_the_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("readonly");
    let mut out = OutputDir::create(&dir).unwrap();
    let first = out.write_frame(0.0, &sample_fields(0.0)).unwrap();
    let frame = fs::read(&first).unwrap();
    let pvd = fs::read(dir.join(COLLECTION_FILE)).unwrap();
    fs::set_permissions(&dir, fs::Permissions::from_mode(0o555)).unwrap();
    // A privileged user writes into read-only directories anyway; the injected failure of
    // `a_failed_write_leaves_the_earlier_file_intact` covers that case.
    let probe = dir.join("probe");
    let privileged = fs::File::create(&probe).is_ok();
    if privileged {
        let _ = fs::remove_file(&probe);
    } else {
        let err = out.write_frame(0.02, &sample_fields(0.001)).unwrap_err();
        assert!(err.to_string().contains("frame_000001.vtp"), "{err}");
        assert_eq!(fs::read(&first).unwrap(), frame);
        assert_eq!(fs::read(dir.join(COLLECTION_FILE)).unwrap(), pvd);
        assert_eq!(out.frames().len(), 1);
    }
    fs::set_permissions(&dir, fs::Permissions::from_mode(0o755)).unwrap();
    no_temporaries(&dir);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_uncreatable_directory_is_an_error() {
    let dir = scratch("uncreatable");
    let file = dir.join("a_file");
    fs::write(&file, b"x").unwrap();
    let err = OutputDir::create(file.join("sub")).unwrap_err();
    assert!(err.path.ends_with("a_file/sub"));
    assert!(err.to_string().contains("a_file"));
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_rows_parse_back_to_the_same_numbers() {
    let dir = scratch("csv");
    let path = dir.join("probes.csv");
    let rows: Vec<(f64, Vec<f64>)> = vec![
        (0.0, vec![0.0, 1.0, -0.0]),
        (
            1.234567890123e-3,
            vec![2943.123456789, f64::NAN, 0.29876543210],
        ),
        (0.5, vec![-1.0e-12, f64::INFINITY, f64::NEG_INFINITY]),
        (1.0, vec![6.02214076e23, 1.0 / 3.0, -98765.4321]),
    ];
    let mut w = ProbeWriter::create(&path, &["P1", "H1", "front"]).unwrap();
    assert_eq!(w.columns(), 3);
    for (i, (t, v)) in rows.iter().enumerate() {
        w.write_row(*t, v).unwrap();
        // Each row is in the file as soon as it is written.
        let text = fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), i + 2);
        assert!(text.ends_with('\n'));
    }
    // A row of the wrong length is refused and writes nothing.
    let len = fs::metadata(&path).unwrap().len();
    assert!(w.write_row(2.0, &[1.0]).is_err());
    assert_eq!(fs::metadata(&path).unwrap().len(), len);
    w.sync().unwrap();
    drop(w);

    let text = fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,P1,H1,front"));
    for (line, (t, v)) in lines.zip(&rows) {
        let cells: Vec<f64> = line
            .split(',')
            .map(|c| csv::parse_value(c).unwrap())
            .collect();
        assert_eq!(cells.len(), 1 + v.len());
        for (got, want) in cells.iter().zip(std::iter::once(t).chain(v)) {
            if want.is_nan() {
                assert!(got.is_nan());
            } else if want.is_infinite() || *want == 0.0 {
                assert_eq!(got, want);
            } else {
                assert!(((got - want) / want).abs() <= 1e-9, "{got} vs {want}");
            }
        }
    }
    assert!(text.contains(",nan,"));
    assert_eq!(csv::format_value(f64::NAN), "nan");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn csv_rejects_bad_column_names() {
    let dir = scratch("csv_names");
    for bad in ["", "a,b", "x\ny", "q\""] {
        let err = ProbeWriter::create(dir.join("p.csv"), &["ok", bad]).unwrap_err();
        assert_eq!(err.source.kind(), io::ErrorKind::InvalidInput);
    }
    fs::remove_dir_all(&dir).unwrap();
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_mdbc-isph"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_rejects_bad_command_lines_with_status_2() {
    for args in [
        &["dambreak", "--out", "x", "--bogus", "1"][..],
        &["dambreak", "--out", "x", "--dx", "abc"],
        &["dambreak", "--out", "x", "--dx", "-0.01"],
        &["dambreak", "--out", "x", "--threads", "0"],
        &["dambreak", "--dx", "0.01"],
        &["still-water", "--out", "x", "--t-end"],
        &["geometry", "nowhere", "--svg", "x.svg"],
        &["geometry", "still", "--depth", "0.3", "--svg", "x.svg"],
        &["frobnicate"],
        &[],
    ] {
        let o = cli(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(!o.stderr.is_empty(), "{args:?}");
    }
    let help = cli(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    let text = String::from_utf8_lossy(&help.stdout);
    for sub in ["dambreak", "still-water", "geometry"] {
        assert!(text.contains(sub));
    }
}

#[test]
fn cli_geometry_writes_the_svg_and_counts() {
    let dir = scratch("cli_geometry");
    let svg = dir.join("still.svg");
    let o = cli(&[
        "geometry",
        "still",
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
    no_temporaries(&dir);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_still_water_writes_every_output() {
    let dir = scratch("cli_still");
    let out = dir.join("run");
    let o = cli(&[
        "still-water",
        "--dx",
        "0.05",
        "--t-end",
        "0.02",
        "--frame-interval",
        "0.01",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary = fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"status\": \"completed\""), "{summary}");
    assert!(summary.contains("\"fluid\": 200"), "{summary}");
    let pvd = fs::read_to_string(out.join(COLLECTION_FILE)).unwrap();
    let times: Vec<f64> = pvd
        .lines()
        .filter(|l| l.contains("<DataSet"))
        .map(|l| attribute(l, "timestep").parse().unwrap())
        .collect();
    assert_eq!(times.len(), 3, "{pvd}");
    for (t, want) in times.iter().zip([0.0, 0.01, 0.02]) {
        assert!((t - want).abs() < 1e-9, "{times:?}");
    }
    let probes = fs::read_to_string(out.join("probes.csv")).unwrap();
    let mut lines = probes.lines();
    assert_eq!(lines.next(), Some("t,p_bottom,eta_mid"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| csv::parse_value(c).unwrap()).collect())
        .collect();
    assert!(rows.len() > 3);
    assert!(rows.windows(2).all(|w| w[1][0] > w[0][0]));
    assert!((rows.last().unwrap()[0] - 0.02).abs() < 1e-9);
    no_temporaries(&out);
    fs::remove_dir_all(&dir).unwrap();
}
