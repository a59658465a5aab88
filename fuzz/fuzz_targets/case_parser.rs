//! Fuzzes the case-file parser: `Case::parse`, `Case::parse_with_overrides` and what a host does
//! with a parsed case (parameters, geometry, probes, wall motions, particle generation and, for
//! small cases, building the solver and reading its probes). Nothing may panic.

#![no_main]

#[path = "cost.rs"]
mod cost;

use libfuzzer_sys::fuzz_target;
use mdbc_isph::case::{Case, CaseError, CaseFluid, Override};
use mdbc_isph::probes::ProbeSet;

/// Lattice points the particle generation may visit before a case counts as too big to build.
const MAX_VISITS: f64 = 3_000.0;

/// Keys an override derived from the input may set (the rest of the input gives the value).
const KEYS: &[&str] = &[
    "t_end",
    "name",
    "parameters.dx",
    "parameters.h_over_dx",
    "parameters.n_layers",
    "parameters.time_stepping",
    "parameters.dt",
    "parameters.gravity",
    "parameters.ppe_preconditioner",
    "parameters.turbulence",
    "walls.0.points",
    "walls.0.id",
    "walls.0.fluid_side",
    "walls.0.points.1",
    "walls.1",
    "fluid.0.max",
    "fluid.0.type",
    "fluid.0",
    "motions.0.t",
    "probes.0.x",
    "probes.1.name",
    "probes.0.point.0",
    "output.format",
    "output.frame_interval",
    "ppe.backend",
    "ppe.petsc_options",
    "new.table.key",
    "parameters",
    "0",
    "walls.99.id",
    "a. b .c",
];

/// One thread, entered once per input (the library's parallel loops then run inline).
static POOL: std::sync::LazyLock<rayon::ThreadPool> = std::sync::LazyLock::new(|| {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool")
});

fuzz_target!(|data: &[u8]| POOL.install(|| run(data)));

fn run(data: &[u8]) {
    let lossy = String::from_utf8_lossy(data);
    if let Ok(text) = std::str::from_utf8(data) {
        exercise(text);
    }
    if matches!(lossy, std::borrow::Cow::Owned(_)) {
        exercise(&lossy);
    }
}

fn exercise(text: &str) {
    let plain = Case::parse(text, "fuzz.toml");
    check_result(text, &plain);

    // No overrides: the same answer as `parse`.
    match Case::parse_with_overrides(text, "fuzz.toml", &[]) {
        Ok((case, as_run)) => {
            assert_eq!(as_run, text);
            assert_eq!(plain.as_ref().ok(), Some(&case));
        }
        Err(e) => assert_eq!(plain.as_ref().err(), Some(&e)),
    }

    // The last line as a `KEY=VALUE` override of the lines before it.
    if let Some((body, last)) = text.rsplit_once('\n') {
        if let Ok(o) = Override::parse(last) {
            let _ = o.to_string();
            with_override(body, o);
        }
    }

    // A known key chosen by the first byte, the first line as its value.
    if let Some(&b) = text.as_bytes().first() {
        let key = KEYS[b as usize % KEYS.len()];
        let value = text.lines().next().unwrap_or("").get(1..).unwrap_or("");
        with_override(text, Override::new(key, value));
    }
}

fn with_override(text: &str, o: Override) {
    match Case::parse_with_overrides(text, "fuzz.toml", std::slice::from_ref(&o)) {
        Ok((case, as_run)) => {
            // The text as run reads back to the same case.
            let again = Case::parse(&as_run, "as-run.toml");
            assert_eq!(again.as_ref().ok(), Some(&case), "{as_run}");
            use_case(&case);
        }
        // The line of such an error is one of the text as run.
        Err(e) => check_error(None, &e),
    }
}

fn check_result(text: &str, result: &Result<Case, CaseError>) {
    match result {
        Ok(case) => use_case(case),
        Err(e) => check_error(Some(text), e),
    }
}

/// An error formats, and names a line of `text` (when given) or none.
fn check_error(text: Option<&str>, e: &CaseError) {
    let shown = e.to_string();
    assert!(!shown.is_empty());
    if let (Some(text), Some(line)) = (text, e.line) {
        let lines = text.split('\n').count() as u32;
        assert!(
            line >= 1 && line <= lines,
            "line {line} of {lines}: {shown}"
        );
        assert!(e.column.is_some_and(|c| c >= 1), "{shown}");
    }
}

/// What a host does with a parsed case, short of running it.
fn use_case(case: &Case) {
    let params = case
        .parameters()
        .expect("a parsed case has valid parameters");
    let geometry = case.geometry();
    let probes = case.probes();
    let _ = case.resume_key();
    for m in &case.motions {
        for t in [0.0, case.t_end, 0.5 * case.t_end, -1.0, 1e300] {
            let _ = m.velocity(t);
        }
    }
    // The case written out reads back the same.
    let written = toml::to_string(case).expect("a parsed case serialises");
    let again = Case::parse(&written, "written.toml");
    assert_eq!(again.as_ref().ok(), Some(case), "{written}");

    // Generation and solver construction only for cases that stay small.
    if visits(case, params.dx, params.layers()) > MAX_VISITS {
        return;
    }
    let _ = case.generate();
    if let Ok(solver) = case.build_solver() {
        if let Ok(set) = ProbeSet::new(&solver, &geometry.walls, probes) {
            let _ = set.sample(&solver);
        }
    }
}

/// An upper bound on the lattice points that particle generation visits for `case`.
fn visits(case: &Case, dx: f64, layers: usize) -> f64 {
    let walls: Vec<(Vec<[f64; 2]>, bool)> = case
        .walls
        .iter()
        .map(|w| (w.points.clone(), w.closed))
        .collect();
    let regions: Vec<([f64; 2], [f64; 2])> = case
        .fluid
        .iter()
        .map(|f| match f {
            CaseFluid::Rectangle { min, max } => (*min, *max),
            CaseFluid::Polygon { points } => {
                let mut lo = [f64::INFINITY; 2];
                let mut hi = [f64::NEG_INFINITY; 2];
                for p in points {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (lo, hi)
            }
        })
        .collect();
    cost::visits(&walls, &regions, 0, dx, layers as f64)
}
