//! `mdbc-isph`: runs the paper's test cases and writes particle frames, probe time series and a
//! run summary; draws the generated particles of a geometry as SVG.

use mdbc_isph::geometry::{self, presets, GeometryOptions};
use mdbc_isph::output::{self, OutputDir, OutputError, ProbeWriter};
use mdbc_isph::{Geometry, Parameters, Real, Solver, StepReport, Vector};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const HELP: &str = "\
mdbc-isph: incompressible SPH with mDBC walls for free-surface water flows (2D)

USAGE:
    mdbc-isph <SUBCOMMAND> [OPTIONS]

SUBCOMMANDS:
    dambreak      The dam break of Lobovsky et al. (2014): a 0.6 m x 0.3 m water column in a
                  1.61 m long tank.
                  Probes: P1..P4 pressure on the far wall x = 1.61 m at heights 0.003, 0.015,
                  0.03, 0.08 m; H1..H4 surface elevation at x = 0.3, 0.865, 1.114, 1.3625 m;
                  front: largest x of the fluid particles within 2 dx of the floor.
    still-water   Water at rest, 1.0 m wide and 0.5 m deep, in a 0.7 m high tank.
                  Probes: p_bottom (pressure at (0.5, 0)), eta_mid (surface elevation at 0.5).
    geometry      Generates the particles of a geometry and draws them as SVG.

OPTIONS of dambreak and still-water:
    --out DIR                Output directory (required); created if needed.
    --dx M                   Particle spacing in m [default: 0.01].
    --t-end S                Simulated time in s [dambreak: 0.45, still-water: 5].
    --frame-interval S       Time between particle frames in s [dambreak: 0.01,
                             still-water: 0.1].
    --threads N              Worker threads [default: all cores, or RAYON_NUM_THREADS].

    Writes DIR/frame_NNNNNN.vtp (VTK PolyData: velocity, pressure, kind, free_surface, id),
    DIR/frames.pvd (the frames with their times, for ParaView), DIR/probes.csv (one row per
    step, SI units, `nan` for a dry probe) and DIR/summary.json. Frames and the collection are
    written atomically. A failed step keeps everything written so far and exits with status 1.

USAGE of geometry:
    mdbc-isph geometry lobovsky|still|breakwater --svg FILE [--dx M] [--depth M]
    --svg FILE               The SVG picture to write (required).
    --dx M                   Particle spacing in m [default: 0.005].
    --depth M                Water depth of the breakwater in m [default: 0.266].

OTHER:
    -h, --help               Prints this help.
    -V, --version            Prints the version.

EXIT STATUS:
    0 success, 1 run-time failure (a step, the solver set-up or output), 2 bad command line.
";

/// Why the program stops.
enum CliError {
    /// Bad command line: exit status 2.
    Usage(String),
    /// Run-time failure: exit status 1.
    Run(String),
}

impl From<OutputError> for CliError {
    fn from(e: OutputError) -> Self {
        CliError::Run(e.to_string())
    }
}

fn main() -> ExitCode {
    let mut args = Vec::new();
    for a in std::env::args_os().skip(1) {
        match a.into_string() {
            Ok(s) => args.push(s),
            Err(a) => {
                eprintln!("mdbc-isph: argument {a:?} is not valid UTF-8");
                return ExitCode::from(2);
            }
        }
    }
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(m)) => {
            eprintln!("mdbc-isph: {m}\nRun `mdbc-isph --help` for usage.");
            ExitCode::from(2)
        }
        Err(CliError::Run(m)) => {
            eprintln!("mdbc-isph: error: {m}");
            ExitCode::from(1)
        }
    }
}

fn run(args: &[String]) -> Result<(), CliError> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        print!("{HELP}");
        return Ok(());
    }
    let Some((command, rest)) = args.split_first() else {
        print!("{HELP}");
        return Err(CliError::Usage("no subcommand given".into()));
    };
    match command.as_str() {
        "help" => {
            print!("{HELP}");
            Ok(())
        }
        "-V" | "--version" => {
            println!("mdbc-isph {}", env!("CARGO_PKG_VERSION"));
            Ok(())
        }
        "dambreak" => simulate_command(dambreak_case(), rest, 0.45, 0.01),
        "still-water" => simulate_command(still_water_case(), rest, 5.0, 0.1),
        "geometry" => geometry_command(rest),
        other => Err(CliError::Usage(format!("unknown subcommand `{other}`"))),
    }
}

/// Parsed `--flag value` pairs and positional arguments.
struct Flags {
    values: HashMap<String, String>,
    positional: Vec<String>,
}

impl Flags {
    /// Parses `--flag value` and `--flag=value`; every flag takes a value and must be in
    /// `allowed`.
    fn parse(args: &[String], allowed: &[&str]) -> Result<Self, CliError> {
        let mut values = HashMap::new();
        let mut positional = Vec::new();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if let Some(body) = a.strip_prefix("--") {
                let (name, value) = match body.split_once('=') {
                    Some((n, v)) => (n.to_string(), v.to_string()),
                    None => {
                        if !allowed.contains(&body) {
                            return Err(CliError::Usage(format!("unknown option `--{body}`")));
                        }
                        let v = it.next().ok_or_else(|| {
                            CliError::Usage(format!("option `--{body}` needs a value"))
                        })?;
                        (body.to_string(), v.clone())
                    }
                };
                if !allowed.contains(&name.as_str()) {
                    return Err(CliError::Usage(format!("unknown option `--{name}`")));
                }
                if values.insert(name.clone(), value).is_some() {
                    return Err(CliError::Usage(format!("option `--{name}` given twice")));
                }
            } else if a.starts_with('-') && a.len() > 1 && a.parse::<f64>().is_err() {
                return Err(CliError::Usage(format!("unknown option `{a}`")));
            } else {
                positional.push(a.clone());
            }
        }
        Ok(Self { values, positional })
    }

    /// A positive finite number, or `default` when the flag is absent.
    fn positive(&self, name: &str, default: Real) -> Result<Real, CliError> {
        match self.values.get(name) {
            None => Ok(default),
            Some(s) => match s.trim().parse::<Real>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
                Ok(_) => Err(CliError::Usage(format!(
                    "`--{name} {s}`: must be a positive finite number"
                ))),
                Err(_) => Err(CliError::Usage(format!("`--{name} {s}`: not a number"))),
            },
        }
    }

    /// A positive integer, or `None` when the flag is absent.
    fn count(&self, name: &str) -> Result<Option<usize>, CliError> {
        match self.values.get(name) {
            None => Ok(None),
            Some(s) => match s.trim().parse::<usize>() {
                Ok(v) if v > 0 => Ok(Some(v)),
                _ => Err(CliError::Usage(format!(
                    "`--{name} {s}`: must be a positive integer"
                ))),
            },
        }
    }

    /// A required value.
    fn required(&self, name: &str) -> Result<&str, CliError> {
        self.values
            .get(name)
            .map(String::as_str)
            .ok_or_else(|| CliError::Usage(format!("option `--{name}` is required")))
    }
}

/// What a probe column measures.
enum Probe {
    /// `Solver::pressure_at` at a point, Pa.
    Pressure(Vector),
    /// `Solver::surface_elevation` at a horizontal position, m.
    Elevation(Real),
    /// Largest x of the fluid particles less than `2 dx` above the floor at height `floor`, m.
    Front {
        /// Height of the floor in m.
        floor: Real,
    },
}

/// A test case: its geometry and probes.
struct Case {
    name: &'static str,
    geometry: Geometry,
    probes: Vec<(&'static str, Probe)>,
}

fn dambreak_case() -> Case {
    let x_wall = presets::LOBOVSKY_LENGTH;
    let mut probes = Vec::new();
    for (name, y) in [("P1", 0.003), ("P2", 0.015), ("P3", 0.03), ("P4", 0.08)] {
        probes.push((name, Probe::Pressure(Vector::new(x_wall, y))));
    }
    for (name, x) in [("H1", 0.3), ("H2", 0.865), ("H3", 1.114), ("H4", 1.3625)] {
        probes.push((name, Probe::Elevation(x)));
    }
    probes.push(("front", Probe::Front { floor: 0.0 }));
    Case {
        name: "dambreak",
        geometry: presets::lobovsky_tank(),
        probes,
    }
}

fn still_water_case() -> Case {
    Case {
        name: "still-water",
        geometry: presets::still_tank(1.0, 0.5, 0.7),
        probes: vec![
            ("p_bottom", Probe::Pressure(Vector::new(0.5, 0.0))),
            ("eta_mid", Probe::Elevation(0.5)),
        ],
    }
}

/// Settings of a simulation run.
struct RunSettings {
    dx: Real,
    t_end: Real,
    frame_interval: Real,
    out: PathBuf,
}

fn simulate_command(
    case: Case,
    args: &[String],
    t_end_default: Real,
    frame_default: Real,
) -> Result<(), CliError> {
    let flags = Flags::parse(args, &["out", "dx", "t-end", "frame-interval", "threads"])?;
    if let Some(p) = flags.positional.first() {
        return Err(CliError::Usage(format!("unexpected argument `{p}`")));
    }
    let settings = RunSettings {
        dx: flags.positive("dx", 0.01)?,
        t_end: flags.positive("t-end", t_end_default)?,
        frame_interval: flags.positive("frame-interval", frame_default)?,
        out: PathBuf::from(flags.required("out")?),
    };
    if let Some(n) = flags.count("threads")? {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| CliError::Run(format!("cannot start {n} threads: {e}")))?;
    }
    simulate(&case, &settings)
}

/// Running totals over the steps.
#[derive(Default)]
struct Stats {
    steps: u64,
    iterations_sum: u64,
    iterations_max: usize,
    last: Option<StepReport>,
    since_frame_sum: u64,
    since_frame_steps: u64,
}

impl Stats {
    fn add(&mut self, reports: Vec<StepReport>) {
        for r in reports {
            self.steps += 1;
            self.iterations_sum += r.ppe_iterations as u64;
            self.iterations_max = self.iterations_max.max(r.ppe_iterations);
            self.since_frame_sum += r.ppe_iterations as u64;
            self.since_frame_steps += 1;
            self.last = Some(r);
        }
    }

    fn mean(&self) -> Real {
        if self.steps == 0 {
            Real::NAN
        } else {
            self.iterations_sum as Real / self.steps as Real
        }
    }
}

fn sample(
    solver: &Solver,
    case: &Case,
    dx: Real,
    probes: &mut ProbeWriter,
    row: &mut Vec<Real>,
) -> Result<(), OutputError> {
    row.clear();
    for (_, probe) in &case.probes {
        let v = match *probe {
            Probe::Pressure(x) => solver.pressure_at(x),
            Probe::Elevation(x) => solver.surface_elevation(x),
            Probe::Front { floor } => {
                let p = solver.particles();
                p.position[..p.n_fluid]
                    .iter()
                    .filter(|r| r.y - floor < 2.0 * dx)
                    .map(|r| r.x)
                    .reduce(Real::max)
            }
        };
        row.push(v.unwrap_or(Real::NAN));
    }
    probes.write_row(solver.time(), row)
}

fn progress(solver: &Solver, stats: &mut Stats, frame: usize) {
    let p = solver.particles();
    let n_free = p.free_surface[..p.n_fluid].iter().filter(|&&f| f).count();
    let mut line = format!("frame {frame:4}  t = {:.5} s", solver.time());
    if let Some(r) = &stats.last {
        let mean = stats.since_frame_sum as Real / stats.since_frame_steps.max(1) as Real;
        let _ = write!(
            line,
            "  dt = {:.3e} s  PPE iterations {} (mean {mean:.1} since last frame)  residual {:.1e}",
            r.dt, r.ppe_iterations, r.ppe_residual
        );
    }
    let _ = write!(
        line,
        "  fluid {} (free surface {n_free})  dummies {}",
        p.n_fluid,
        p.n_dummy()
    );
    eprintln!("{line}");
    stats.since_frame_sum = 0;
    stats.since_frame_steps = 0;
}

fn simulate(case: &Case, s: &RunSettings) -> Result<(), CliError> {
    let start = Instant::now();
    let params = Parameters {
        dx: s.dx,
        ..Parameters::default()
    };
    let mut solver = Solver::new(params, &case.geometry)
        .map_err(|e| CliError::Run(format!("cannot set up the {} case: {e}", case.name)))?;
    let mut out = OutputDir::create(&s.out)?;
    let names: Vec<&str> = case.probes.iter().map(|(n, _)| *n).collect();
    let mut probes = out.probe_writer("probes.csv", &names)?;
    let n_fluid = solver.particles().n_fluid;
    let n_dummy = solver.particles().n_dummy();
    eprintln!(
        "{}: {n_fluid} fluid particles, {n_dummy} dummies, dx = {} m, t_end = {} s, {} threads, output in {}",
        case.name,
        s.dx,
        s.t_end,
        rayon::current_num_threads(),
        s.out.display()
    );

    let mut stats = Stats::default();
    let mut row = Vec::with_capacity(names.len());
    let eps = 1e-9 * s.t_end.max(1.0);
    sample(&solver, case, s.dx, &mut probes, &mut row)?;
    out.write_frame(solver.time(), &solver.fields())?;
    progress(&solver, &mut stats, 0);
    let mut frame_index: u64 = 1;
    let mut failure = None;
    while solver.time() < s.t_end - eps {
        let next_frame = (frame_index as Real * s.frame_interval).min(s.t_end);
        let remaining = next_frame - solver.time();
        // Land on frame times without perturbing the adaptive step more than needed: when the
        // next frame is within one step, take a step shortened onto it; within two steps, take
        // half the remainder first, so that no step is much shorter than the others.
        let result = match stats.last.as_ref().map(|r| r.dt) {
            Some(dt) if remaining <= dt * (1.0 + 1e-9) => solver.advance_to(next_frame),
            Some(dt) if remaining < 2.0 * dt => solver.advance_to(solver.time() + 0.5 * remaining),
            _ => solver.step().map(|r| vec![r]),
        };
        match result {
            Ok(reports) => stats.add(reports),
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
        sample(&solver, case, s.dx, &mut probes, &mut row)?;
        if solver.time() >= next_frame - eps {
            out.write_frame(solver.time(), &solver.fields())?;
            progress(&solver, &mut stats, out.frames().len() - 1);
            while frame_index as Real * s.frame_interval <= solver.time() + eps {
                frame_index += 1;
            }
        }
    }
    if let Some(e) = &failure {
        eprintln!("step failed: {e}");
        // Keep the last good state as a frame, unless it is the last frame already.
        let last_time = out.frames().last().map(|f| f.time);
        if last_time != Some(solver.time()) {
            out.write_frame(solver.time(), &solver.fields())?;
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let summary = summary_json(case, s, &solver, &stats, &out, wall, failure.as_deref());
    let summary_path = out.write_file("summary.json", summary.as_bytes())?;
    eprintln!(
        "{}: {} steps to t = {:.6} s in {wall:.2} s wall-clock; PPE iterations mean {:.1}, max {}; {} frames; summary in {}",
        if failure.is_some() { "stopped" } else { "done" },
        stats.steps,
        solver.time(),
        stats.mean(),
        stats.iterations_max,
        out.frames().len(),
        summary_path.display()
    );
    match failure {
        Some(e) => Err(CliError::Run(format!(
            "the {} run stopped at t = {:.6} s: {e}",
            case.name,
            solver.time()
        ))),
        None => Ok(()),
    }
}

/// A JSON number, or `null` when not finite.
fn json_number(v: Real) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".into()
    }
}

/// A JSON string literal.
fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn summary_json(
    case: &Case,
    s: &RunSettings,
    solver: &Solver,
    stats: &Stats,
    out: &OutputDir,
    wall: Real,
    failure: Option<&str>,
) -> String {
    let p = solver.particles();
    let mut j = String::from("{\n");
    let mut field = |name: &str, value: String| {
        let _ = writeln!(j, "  {}: {value},", json_string(name));
    };
    field("case", json_string(case.name));
    field("crate_version", json_string(env!("CARGO_PKG_VERSION")));
    field(
        "status",
        json_string(if failure.is_some() {
            "failed"
        } else {
            "completed"
        }),
    );
    field("error", failure.map_or("null".into(), json_string));
    field("dx", json_number(s.dx));
    field("t_end", json_number(s.t_end));
    field("t_reached", json_number(solver.time()));
    field("frame_interval", json_number(s.frame_interval));
    field("frames", out.frames().len().to_string());
    field("threads", rayon::current_num_threads().to_string());
    field(
        "particles",
        format!(
            "{{\"fluid\": {}, \"dummy\": {}, \"total\": {}}}",
            p.n_fluid,
            p.n_dummy(),
            p.len()
        ),
    );
    field("steps", stats.steps.to_string());
    field("wall_clock_s", json_number(wall));
    let _ = write!(
        j,
        "  \"ppe_iterations\": {{\"mean\": {}, \"max\": {}}}\n}}\n",
        json_number(stats.mean()),
        stats.iterations_max
    );
    j
}

fn geometry_command(args: &[String]) -> Result<(), CliError> {
    let flags = Flags::parse(args, &["dx", "depth", "svg"])?;
    let name = match flags.positional.as_slice() {
        [n] => n.as_str(),
        [] => {
            return Err(CliError::Usage(
                "geometry needs a case: lobovsky, still or breakwater".into(),
            ))
        }
        [_, extra, ..] => return Err(CliError::Usage(format!("unexpected argument `{extra}`"))),
    };
    let dx = flags.positive("dx", 0.005)?;
    let depth = flags.positive("depth", 0.266)?;
    if name != "breakwater" && flags.values.contains_key("depth") {
        return Err(CliError::Usage(
            "`--depth` applies to the breakwater only".into(),
        ));
    }
    let svg = PathBuf::from(flags.required("svg")?);
    let geometry = match name {
        "lobovsky" => presets::lobovsky_tank(),
        "still" => presets::still_tank(1.0, 0.5, 0.7),
        "breakwater" => presets::didier_breakwater(depth),
        other => {
            return Err(CliError::Usage(format!(
                "unknown geometry `{other}`: expected lobovsky, still or breakwater"
            )))
        }
    };
    let generated = geometry::generate(&geometry, dx, &GeometryOptions::default())
        .map_err(|e| CliError::Run(format!("cannot generate the {name} geometry: {e}")))?;
    write_svg(&svg, &geometry::to_svg(&geometry, &generated))?;
    println!("geometry {name}, dx = {dx} m");
    println!("fluid particles: {}", generated.fluid.len());
    println!("dummies: {}", generated.dummies.len());
    println!("mirrors: {}", generated.dummies.len());
    println!("edges: {}", generated.edges.len());
    println!("svg: {}", svg.display());
    Ok(())
}

fn write_svg(path: &Path, svg: &str) -> Result<(), CliError> {
    output::write_atomic(path, svg.as_bytes()).map_err(CliError::from)
}
