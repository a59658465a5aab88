//! `mdbc-isph`: runs case files (and the paper's test cases, built in) and writes particle frames,
//! probe time series, checkpoints and a run summary; draws the generated particles of a
//! geometry as SVG.

use mdbc_isph::case::run::{Progress, Run};
use mdbc_isph::case::{Case, Override};
use mdbc_isph::geometry::{self, presets, GeometryOptions};
use mdbc_isph::output;
use mdbc_isph::Real;
use std::collections::HashMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The shipped dam-break case.
const DAMBREAK_CASE: &str = include_str!("../../cases/dambreak_lobovsky.toml");
/// The shipped still-water case.
const STILL_WATER_CASE: &str = include_str!("../../cases/still_water.toml");

const HELP: &str = "\
mdbc-isph: incompressible SPH with mDBC walls for free-surface water flows (2D)

USAGE:
    mdbc-isph run CASE.toml --out DIR [OPTIONS]
    mdbc-isph run [CASE.toml] --out DIR --resume [OPTIONS]
    mdbc-isph dambreak --out DIR [OPTIONS]
    mdbc-isph still-water --out DIR [OPTIONS]
    mdbc-isph geometry CASE.toml|lobovsky|still|breakwater --svg FILE [--dx M] [--depth M]

SUBCOMMANDS:
    run           Runs a case file (docs/case-format.md).
    dambreak      The dam break of Lobovsky et al. (2014), the built-in cases/dambreak_lobovsky.toml
                  run at dx = 0.01 m to t = 1 s with a frame every 0.01 s: a 0.6 m x 0.3 m
                  water column in a 1.61 m long tank. Probes: P1..P4 pressure on the far wall
                  x = 1.61 m at heights 0.003, 0.015, 0.03, 0.08 m; H1..H4 surface elevation at
                  x = 0.3, 0.865, 1.114, 1.3625 m; front: the surge front on the floor.
    validate      `validate dambreak --out DIR [--band FILE] [--report-only] [run options]`:
                  runs the Lobovsky case as shipped (dx = 5 mm, 3 s; --dx and --t-end override)
                  and writes DIR/report.md with nRMSE per probe against the measurements of
                  data/lobovsky2014 and PNG plots; --band reads the sensor-2 percentile band
                  file (not shipped); --report-only reuses DIR/probes.csv of an earlier run.
                  `validate wave-train CASE.toml --out DIR [--report-only] [run options]`: runs
                  a wave-train case (cases/wave_train_h005.toml, ...) and writes DIR/report.md:
                  wave height and period at the gauges against the wave maker's target, the
                  height lost, the reflection coefficient (Goda & Suzuki), and the velocity and
                  pressure profiles under the third crest and trough against stream-function
                  theory, with PNG plots.
                  `validate breakwater CASE.toml --out DIR [--report-only] [run options]`: runs
                  a breakwater case (cases/breakwater_d0266.toml, ...) and writes DIR/report.md:
                  per wall sensor the quasi-static load against Goda's and Sainflou's formulas,
                  the impact peaks and their duration.
    still-water   Water at rest, 1.0 m wide and 0.5 m deep, in a 0.7 m high tank: the built-in
                  cases/still_water.toml (dx = 0.01 m, 5 s, a frame every 0.1 s). Probes:
                  p_bottom (pressure at (0.5, 0)), eta_mid (surface elevation at x = 0.5).
    geometry      Generates the particles of a case file or a preset and draws them as SVG.

OPTIONS of run, dambreak and still-water:
    --out DIR                Output directory (required); created if needed.
    --dx M                   Particle spacing in m (sets parameters.dx).
    --t-end S                End time in s (sets t_end).
    --frame-interval S       Time between particle frames in s (sets output.frame_interval).
    --checkpoint-every S     Time between checkpoints in s (sets output.checkpoint_interval).
    --set KEY=VALUE          Sets any key of the case, dotted (parameters.h_over_dx=1.5,
                             probes.0.x=0.4, ppe.backend=petsc); may be repeated. The value is
                             TOML; a bare word is a string.
    --resume                 Continues the run in DIR from its latest checkpoint. The case
                             (by default DIR/case.toml, the case as run) must be the one
                             the checkpoint was written by; t_end may be later and the
                             checkpoint interval may change.
    --threads N              Worker threads [default: all cores, or RAYON_NUM_THREADS].
    --quiet                  Prints nothing but errors.

    Writes DIR/probes.csv (t, then one column per probe, SI units, `nan` for a dry probe),
    DIR/frame_NNNNNN.vtp and DIR/frames.pvd (VTK: velocity, pressure, kind, free_surface, id),
    DIR/checkpoint_NNNNNN.bin (when checkpoints are on), DIR/case.toml (the case as run) and
    DIR/summary.json. Frames, checkpoints and the collection are written atomically. Progress
    (time, dt, steps/s, PPE iterations, ETA) is shown while stderr is a terminal.

OPTIONS of geometry:
    --svg FILE               The SVG picture to write (required).
    --dx M                   Particle spacing in m [default: the case's, 0.005 for presets].
    --depth M                Water depth of the breakwater preset in m [default: 0.266].
    --set KEY=VALUE          As for run (case files only).

OTHER:
    -h, --help               Prints this help.
    -V, --version            Prints the version.

EXIT STATUS:
    0 success; 1 failure (an invalid case file, the solver set-up, a step, output); 2 bad command
    line. Errors are printed as one line; what was written before stays readable.
";

/// Why the program stops.
enum CliError {
    /// Bad command line: exit status 2.
    Usage(String),
    /// Run-time failure: exit status 1.
    Run(String),
}

fn main() -> ExitCode {
    // The step's large arrays each get a mapping of their own, returned to the system when
    // freed (src/memory.rs), unless the environment sets glibc's threshold itself.
    mdbc_isph::memory::map_large_allocations();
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
        "run" => run_command(None, rest),
        "dambreak" => run_command(
            Some(BuiltIn {
                source: "cases/dambreak_lobovsky.toml (built in)",
                text: DAMBREAK_CASE,
                defaults: &[
                    ("parameters.dx", "0.01"),
                    ("t_end", "1.0"),
                    ("output.frame_interval", "0.01"),
                ],
            }),
            rest,
        ),
        "still-water" => run_command(
            Some(BuiltIn {
                source: "cases/still_water.toml (built in)",
                text: STILL_WATER_CASE,
                defaults: &[],
            }),
            rest,
        ),
        "geometry" => geometry_command(rest),
        "validate" => validate_command(rest),
        other => Err(CliError::Usage(format!("unknown subcommand `{other}`"))),
    }
}

/// `validate dambreak --out DIR [--band FILE] [--report-only] [run options]`: runs the built-in
/// Lobovsky case as its file sets it (dx = 5 mm, 3 s) unless overridden, then writes
/// `DIR/report.md` and the plots against the measurements.
fn validate_command(args: &[String]) -> Result<(), CliError> {
    let Some((case, rest)) = args.split_first() else {
        return Err(CliError::Usage(
            "validate needs a case name: `validate dambreak --out DIR`".into(),
        ));
    };
    if case == "wave-train" || case == "breakwater" {
        return validate_case_file(case, rest);
    }
    if case != "dambreak" {
        return Err(CliError::Usage(format!(
            "unknown validation case `{case}` (known: dambreak, wave-train, breakwater)"
        )));
    }
    let mut run_args = Vec::new();
    let mut band = None;
    let mut report_only = false;
    let mut out = None;
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--band" => {
                let v = it
                    .next()
                    .ok_or_else(|| CliError::Usage("option `--band` needs a value".into()))?;
                band = Some(PathBuf::from(v));
            }
            "--report-only" => report_only = true,
            _ => {
                if a == "--out" {
                    out = it.clone().next().cloned();
                } else if let Some(v) = a.strip_prefix("--out=") {
                    out = Some(v.to_string());
                }
                run_args.push(a.clone());
            }
        }
    }
    let out =
        PathBuf::from(out.ok_or_else(|| CliError::Usage("option `--out` is required".into()))?);
    // A run that stops early still leaves its probe log: the report then covers what was
    // simulated (and says so), and the run's error is returned after it.
    let ran = if report_only {
        Ok(())
    } else {
        run_command(
            Some(BuiltIn {
                source: "cases/dambreak_lobovsky.toml (built in)",
                text: DAMBREAK_CASE,
                defaults: &[],
            }),
            &run_args,
        )
    };
    if let Err(CliError::Usage(m)) = ran {
        return Err(CliError::Usage(m));
    }
    let summary =
        mdbc_isph::validation::write_report(&out.join("probes.csv"), band.as_deref(), &out)
            .map_err(|e| CliError::Run(format!("validation report: {e}")))?;
    println!("report: {}", summary.report.display());
    ran
}

/// `validate wave-train|breakwater CASE.toml --out DIR [--report-only] [run options]`: runs
/// the case, then writes `DIR/report.md` (for a wave train, with plots) comparing it with its
/// wave maker's target and the stream-function theory, or the wall loads with Goda's and
/// Sainflou's formulas. The report reads the case as run (`DIR/case.toml`, with the overrides
/// applied), so `--report-only` needs no case path.
fn validate_case_file(kind: &str, args: &[String]) -> Result<(), CliError> {
    let report_only = args.iter().any(|a| a == "--report-only");
    let run_args: Vec<String> = args
        .iter()
        .filter(|a| *a != "--report-only")
        .cloned()
        .collect();
    let mut out = None;
    let mut it = run_args.iter();
    while let Some(a) = it.next() {
        if a == "--out" {
            out = it.next().cloned();
        } else if let Some(v) = a.strip_prefix("--out=") {
            out = Some(v.to_string());
        }
    }
    let out =
        PathBuf::from(out.ok_or_else(|| CliError::Usage("option `--out` is required".into()))?);
    let ran = if report_only {
        Ok(())
    } else {
        run_command(None, &run_args)
    };
    if let Err(CliError::Usage(m)) = ran {
        return Err(CliError::Usage(m));
    }
    let case_path = out.join(mdbc_isph::case::run::CASE_FILE);
    let (case, _) = Case::load(&case_path, &[])
        .map_err(|e| CliError::Run(format!("validation report: {e}")))?;
    let probes = out.join("probes.csv");
    let report = if kind == "breakwater" {
        mdbc_isph::validation::breakwater::write_breakwater_report(&case, &probes, &out)
            .map(|s| s.report)
    } else {
        mdbc_isph::validation::wave_train::write_wave_train_report(&case, &probes, &out)
            .map(|s| s.report)
    }
    .map_err(|e| CliError::Run(format!("validation report: {e}")))?;
    println!("report: {}", report.display());
    ran
}

/// A built-in case and the overrides its subcommand applies before the user's.
struct BuiltIn {
    source: &'static str,
    text: &'static str,
    defaults: &'static [(&'static str, &'static str)],
}

/// Parsed command-line flags and positional arguments.
struct Flags {
    values: HashMap<String, String>,
    switches: Vec<String>,
    sets: Vec<String>,
    positional: Vec<String>,
}

impl Flags {
    /// Parses `--flag value`, `--flag=value`, the switches in `switches` (no value) and any
    /// number of `--set KEY=VALUE`; other flags must be in `allowed`, at most once each.
    fn parse(args: &[String], allowed: &[&str], switches: &[&str]) -> Result<Self, CliError> {
        let mut f = Flags {
            values: HashMap::new(),
            switches: Vec::new(),
            sets: Vec::new(),
            positional: Vec::new(),
        };
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if let Some(body) = a.strip_prefix("--") {
                if switches.contains(&body) {
                    if f.switches.iter().any(|s| s == body) {
                        return Err(CliError::Usage(format!("option `--{body}` given twice")));
                    }
                    f.switches.push(body.to_string());
                    continue;
                }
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
                if name == "set" {
                    f.sets.push(value);
                } else if f.values.insert(name.clone(), value).is_some() {
                    return Err(CliError::Usage(format!("option `--{name}` given twice")));
                }
            } else if a.starts_with('-') && a.len() > 1 && a.parse::<f64>().is_err() {
                return Err(CliError::Usage(format!("unknown option `{a}`")));
            } else {
                f.positional.push(a.clone());
            }
        }
        Ok(f)
    }

    fn switch(&self, name: &str) -> bool {
        self.switches.iter().any(|s| s == name)
    }

    /// A positive finite number, when the flag is given.
    fn positive(&self, name: &str) -> Result<Option<Real>, CliError> {
        self.number(name, false)
    }

    /// A finite number > 0 (or >= 0 with `zero_ok`), when the flag is given.
    fn number(&self, name: &str, zero_ok: bool) -> Result<Option<Real>, CliError> {
        match self.values.get(name) {
            None => Ok(None),
            Some(s) => match s.trim().parse::<Real>() {
                Ok(v) if v.is_finite() && (v > 0.0 || zero_ok && v == 0.0) => Ok(Some(v)),
                Ok(_) => Err(CliError::Usage(format!(
                    "`--{name} {s}`: must be a {} finite number",
                    if zero_ok { "non-negative" } else { "positive" }
                ))),
                Err(_) => Err(CliError::Usage(format!("`--{name} {s}`: not a number"))),
            },
        }
    }

    /// A positive integer, when the flag is given.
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

    /// The `--set` overrides.
    fn overrides(&self) -> Result<Vec<Override>, CliError> {
        self.sets
            .iter()
            .map(|s| Override::parse(s).map_err(|m| CliError::Usage(format!("--set {m}"))))
            .collect()
    }
}

fn run_command(built_in: Option<BuiltIn>, args: &[String]) -> Result<(), CliError> {
    let flags = Flags::parse(
        args,
        &[
            "out",
            "dx",
            "t-end",
            "frame-interval",
            "checkpoint-every",
            "threads",
            "set",
        ],
        &["resume", "quiet"],
    )?;
    let user_overrides = flags.overrides()?;
    let out = PathBuf::from(flags.required("out")?);
    let threads = flags.count("threads")?;
    let quiet = flags.switch("quiet");
    let resume = flags.switch("resume");
    let mut overrides: Vec<Override> = built_in
        .as_ref()
        .map(|b| {
            b.defaults
                .iter()
                .map(|(k, v)| Override::new(*k, *v))
                .collect()
        })
        .unwrap_or_default();
    for (flag, key) in [
        ("dx", "parameters.dx"),
        ("t-end", "t_end"),
        ("frame-interval", "output.frame_interval"),
    ] {
        if let Some(v) = flags.positive(flag)? {
            overrides.push(Override::new(key, format!("{v:?}")));
        }
    }
    if let Some(v) = flags.number("checkpoint-every", true)? {
        overrides.push(Override::new(
            "output.checkpoint_interval",
            format!("{v:?}"),
        ));
    }
    overrides.extend(user_overrides);

    let (source, text) = match (&built_in, flags.positional.as_slice()) {
        (Some(b), []) => (b.source.to_string(), b.text.to_string()),
        (Some(_), [p, ..]) => return Err(CliError::Usage(format!("unexpected argument `{p}`"))),
        (None, [path]) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::Run(format!("{path}: cannot read the case file: {e}")))?;
            (path.clone(), text)
        }
        (None, []) if resume => {
            // The case as run, which the earlier run left in the directory.
            let path = out.join(mdbc_isph::case::run::CASE_FILE);
            let text = std::fs::read_to_string(&path).map_err(|e| {
                CliError::Run(format!(
                    "{}: cannot read the case file: {e}",
                    path.display()
                ))
            })?;
            (path.display().to_string(), text)
        }
        (None, []) => return Err(CliError::Usage("run needs a case file".into())),
        (None, [_, extra, ..]) => {
            return Err(CliError::Usage(format!("unexpected argument `{extra}`")))
        }
    };
    let (case, as_run) = Case::parse_with_overrides(&text, &source, &overrides)
        .map_err(|e| CliError::Run(e.to_string()))?;
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| CliError::Run(format!("cannot start {n} threads: {e}")))?;
    }
    let name = if case.name.is_empty() {
        source.clone()
    } else {
        case.name.clone()
    };
    let started = Instant::now();
    let runner = if resume {
        Run::resume(&case, &as_run, &out)
    } else {
        Run::start(&case, &as_run, &out)
    }
    .map_err(|e| CliError::Run(e.to_string()))?;
    if !quiet {
        let p = runner.solver().particles();
        eprintln!(
            "{name}: {} fluid particles, {} dummies, dx = {} m, {} t = {} s to {} s, {} threads, output in {}",
            p.n_fluid,
            p.n_dummy(),
            runner.solver().parameters().dx,
            if resume { "resuming at" } else { "from" },
            runner.solver().time(),
            case.t_end,
            rayon::current_num_threads(),
            out.display()
        );
    }
    let mut bar = ProgressLine::new(!quiet && std::io::stderr().is_terminal());
    let outcome = runner.run(|p| bar.update(p));
    bar.clear();
    let outcome = outcome.map_err(|e| CliError::Run(e.to_string()))?;
    let s = &outcome.summary;
    if !quiet {
        eprintln!(
            "{name}: {} at t = {} s after {} steps in {:.1} s; PPE iterations mean {}, max {}; {} frames; summary in {}",
            if outcome.failure.is_some() { "stopped" } else { "done" },
            s["t_reached"],
            s["steps"],
            started.elapsed().as_secs_f64(),
            s["ppe_iterations"]["mean"]
                .as_f64()
                .map_or("-".into(), |m| format!("{m:.1}")),
            s["ppe_iterations"]["max"],
            s["frames"],
            out.join(mdbc_isph::case::run::SUMMARY_FILE).display()
        );
    }
    match outcome.failure {
        Some(e) => Err(CliError::Run(format!(
            "{name}: the run stopped at t = {} s: {e}",
            s["t_reached"]
        ))),
        None => Ok(()),
    }
}

/// A one-line progress display on stderr, redrawn at most ten times a second.
struct ProgressLine {
    enabled: bool,
    last: Option<Instant>,
    drawn: bool,
}

impl ProgressLine {
    fn new(enabled: bool) -> Self {
        Self {
            enabled,
            last: None,
            drawn: false,
        }
    }

    fn update(&mut self, p: &Progress) {
        if !self.enabled || self.last.is_some_and(|t| t.elapsed().as_secs_f64() < 0.1) {
            return;
        }
        self.last = Some(Instant::now());
        let rate = p.session_steps as Real / p.elapsed.max(1e-9);
        let sim_rate = (p.time - p.session_start) / p.elapsed.max(1e-9);
        let eta = if sim_rate > 0.0 {
            duration((p.t_end - p.time).max(0.0) / sim_rate)
        } else {
            "-".into()
        };
        let width = 24usize;
        let filled = ((p.time / p.t_end).clamp(0.0, 1.0) * width as Real) as usize;
        let line = format!(
            "[{}{}] t = {:.4}/{} s  dt = {:.2e} s  {:.1} steps/s  PPE {} it  frames {}  ETA {eta}",
            "#".repeat(filled),
            "-".repeat(width - filled),
            p.time,
            p.t_end,
            p.dt,
            rate,
            p.ppe_iterations,
            p.frames,
        );
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r\x1b[2K{line}");
        let _ = err.flush();
        self.drawn = true;
    }

    fn clear(&mut self) {
        if self.drawn {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K");
            let _ = err.flush();
            self.drawn = false;
        }
    }
}

/// `1h 02m`, `3m 05s`, `12s`.
fn duration(s: Real) -> String {
    let s = s.round() as u64;
    if s >= 3600 {
        format!("{}h {:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m {:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

fn geometry_command(args: &[String]) -> Result<(), CliError> {
    let flags = Flags::parse(args, &["dx", "depth", "svg", "set"], &[])?;
    let name = match flags.positional.as_slice() {
        [n] => n.as_str(),
        [] => {
            return Err(CliError::Usage(
                "geometry needs a case file or a preset: lobovsky, still or breakwater".into(),
            ))
        }
        [_, extra, ..] => return Err(CliError::Usage(format!("unexpected argument `{extra}`"))),
    };
    let preset = matches!(name, "lobovsky" | "still" | "breakwater");
    let is_case = !preset && (name.ends_with(".toml") || Path::new(name).is_file());
    if !preset && !is_case {
        return Err(CliError::Usage(format!(
            "unknown geometry `{name}`: expected a case file (.toml), lobovsky, still or breakwater"
        )));
    }
    if name != "breakwater" && flags.values.contains_key("depth") {
        return Err(CliError::Usage(
            "`--depth` applies to the breakwater only".into(),
        ));
    }
    if preset && !flags.sets.is_empty() {
        return Err(CliError::Usage("`--set` applies to case files only".into()));
    }
    let svg = PathBuf::from(flags.required("svg")?);
    let dx_flag = flags.positive("dx")?;
    let (geometry, generated, dx) = if is_case {
        let mut overrides = Vec::new();
        if let Some(dx) = dx_flag {
            overrides.push(Override::new("parameters.dx", format!("{dx:?}")));
        }
        overrides.extend(flags.overrides()?);
        let (case, _) =
            Case::load(Path::new(name), &overrides).map_err(|e| CliError::Run(e.to_string()))?;
        let generated = case
            .generate()
            .map_err(|e| CliError::Run(format!("cannot generate the geometry of {name}: {e}")))?;
        let dx = generated.dx;
        (case.geometry(), generated, dx)
    } else {
        let dx = dx_flag.unwrap_or(0.005);
        let depth = flags.positive("depth")?.unwrap_or(0.266);
        let geometry = match name {
            "lobovsky" => presets::lobovsky_tank(),
            "still" => presets::still_tank(1.0, 0.5, 0.7),
            _ => presets::didier_breakwater(depth),
        };
        let generated = geometry::generate(&geometry, dx, &GeometryOptions::default())
            .map_err(|e| CliError::Run(format!("cannot generate the {name} geometry: {e}")))?;
        (geometry, generated, dx)
    };
    output::write_atomic(&svg, geometry::to_svg(&geometry, &generated).as_bytes())
        .map_err(|e| CliError::Run(e.to_string()))?;
    println!("geometry {name}, dx = {dx} m");
    println!("fluid particles: {}", generated.fluid.len());
    println!("dummies: {}", generated.dummies.len());
    println!("mirrors: {}", generated.dummies.len());
    println!("edges: {}", generated.edges.len());
    println!("svg: {}", svg.display());
    Ok(())
}
