//! The step's energy budget (`StepReport::kinetic_energy` to `energy_change_removed`): the
//! stages' changes add up to the change of the fluid's energy from one step to the next, start
//! from the hand-computed potential energy of the dam break's column, the dissipative stages take
//! energy out, and while the column collapses on a dry floor (before the surge reaches the far
//! wall) the potential energy lost reappears as kinetic energy.

use mdbc_isph::geometry::presets;
use mdbc_isph::{Parameters, Solver, StepReport};

/// `kinetic + potential` after a step.
fn total(r: &StepReport) -> f64 {
    r.kinetic_energy + r.potential_energy
}

/// Sum of a step's stage changes.
fn changes(r: &StepReport) -> f64 {
    r.energy_change_corrector
        + r.energy_change_wall_guard
        + r.energy_change_collisions
        + r.energy_change_damping
        + r.energy_change_shifting
        + r.energy_change_removed
}

#[test]
fn the_dam_breaks_budget_closes_and_the_collapse_keeps_its_energy() {
    let params = Parameters {
        dx: 0.02,
        ..Parameters::default()
    };
    let mut s = Solver::new(params, &presets::lobovsky_tank()).unwrap();
    let first = s.step().unwrap();
    // The column, 0.6 m wide and 0.3 m high at rest on the floor y = 0, holds
    // rho g W H^2 / 2 = 1000 * 9.81 * 0.6 * 0.09 / 2 = 264.87 J/m (hand-computed); a lattice of
    // cell-centred particles of mass rho dx^2 sums to it exactly (the mean of the centres' heights
    // is H / 2). Round-off of some 450 terms: 1e-9 of it.
    let start = total(&first) - changes(&first);
    assert!((start - 264.87).abs() < 1e-9 * 264.87, "{start}");

    let mut previous = total(&first);
    let mut reports = vec![first];
    // The surge reaches the far wall, 1.01 m from the column, at about t = 0.43 s; until then
    // it runs on a dry floor.
    while s.time() < 0.35 {
        let r = s.step().unwrap();
        // Each change is a difference of sums of magnitude 265 J/m in double precision: the
        // identity holds to round-off, some 1e-13 of the total per sum, with a margin of 100.
        let gap = total(&r) - previous - changes(&r);
        assert!(gap.abs() < 1e-11 * start, "t = {}: gap {gap:e}", r.time);
        previous = total(&r);
        reports.push(r);
    }
    let sum = |f: fn(&StepReport) -> f64| reports.iter().map(f).sum::<f64>();
    let guard = sum(|r| r.energy_change_wall_guard);
    let collisions = sum(|r| r.energy_change_collisions);
    let damping = sum(|r| r.energy_change_damping);
    let corrector = sum(|r| r.energy_change_corrector);
    let shifting = sum(|r| r.energy_change_shifting);
    let last = reports.last().unwrap();
    let lost = start - last.potential_energy;
    eprintln!(
        "to t = {:.3} s: potential energy lost {lost:.3} J/m, kinetic {:.3}; corrector \
         {corrector:.4}, guard {guard:.4}, collisions {collisions:.4}, damping {damping:.4}, \
         shifting {shifting:.4} J/m",
        last.time, last.kinetic_energy
    );
    // No damping zone in the case; the walls are fixed, so the guard can only take out the
    // velocity into them; the collisions are inelastic.
    assert_eq!(damping, 0.0);
    assert!(guard <= 0.0, "{guard}");
    assert!(collisions <= 0.0, "{collisions}");
    // The collapse releases a sizeable share of the column's energy...
    assert!(lost > 0.1 * start, "{lost}");
    // ...and an inviscid collapse on a dry floor would keep it all as kinetic energy. Measured
    // at dx = 20 mm over these 0.35 s: the kinetic energy is 0.07 % over the potential energy
    // released, the sum of stage terms of 1-6 % of it that cancel (the corrector +5.9 %, the
    // shifting -4.8 %, the collisions -1.0 %). A bound of 2 % fails if any one of them is lost,
    // doubled or of the wrong sign.
    let balance = (last.kinetic_energy - lost) / lost;
    assert!(
        balance.abs() < 0.02,
        "kinetic {} against {lost}",
        last.kinetic_energy
    );
}

/// `energy.csv` of a case run: its first row holds the column's hand-computed potential energy
/// and no kinetic energy, and in every row the stage changes since t = 0 add up to the change
/// of the fluid's energy, as the steps' budgets do.
#[test]
fn a_runs_energy_log_starts_at_rest_and_closes_its_budget() {
    use mdbc_isph::case::run::{Run, ENERGY_FILE};
    use mdbc_isph::case::{Case, Override};
    let cases = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases");
    let (case, text) = Case::load(
        &cases.join("dambreak_lobovsky.toml"),
        &[
            Override::new("parameters.dx", "0.02"),
            Override::new("t_end", "0.3"),
        ],
    )
    .unwrap();
    let out = std::env::temp_dir().join(format!("mdbc_isph_test_energy_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let outcome = Run::start(&case, &text, &out).unwrap().run(|_| {}).unwrap();
    assert_eq!(outcome.failure, None);
    let log = std::fs::read_to_string(out.join(ENERGY_FILE)).unwrap();
    let mut lines = log.lines();
    assert_eq!(
        lines.next(),
        Some("t,kinetic,potential,corrector,wall_guard,collisions,damping,shifting,removed")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // A row at t = 0 and one after every step (the case has no probe interval) to 0.3 s.
    assert!(rows.len() > 50, "{}", rows.len());
    let first = &rows[0];
    assert_eq!((first[0], first[1]), (0.0, 0.0));
    // 264.87 J/m: see the test above.
    assert!((first[2] - 264.87).abs() < 1e-9 * 264.87, "{}", first[2]);
    assert!(first[3..].iter().all(|&c| c == 0.0));
    for r in &rows {
        let gap = r[1] + r[2] - first[2] - r[3..].iter().sum::<f64>();
        // The per-step identity's round-off (1e-11 of the total, above) over at most 2,000
        // steps, and the rows' 17 significant digits.
        assert!(gap.abs() < 1e-8 * first[2], "t = {}: gap {gap:e}", r[0]);
    }
    let _ = std::fs::remove_dir_all(&out);
}
