//! Tests of the smoothed-aggregation algebraic multigrid preconditioner (`linsolve::Amg`).

use mdbc_isph::linsolve::{
    spmv, Amg, BiCgStab, CsrMatrix, LinearSolver, Preconditioner, SolveError,
};
use sprs::TriMatI;

fn csr(n: usize, entries: &[(usize, usize, f64)]) -> CsrMatrix {
    let mut t = TriMatI::<f64, u32>::new((n, n));
    for &(i, j, v) in entries {
        t.add_triplet(i, j, v);
    }
    t.to_csr::<usize>()
}

/// 5-point `-Δ` on the `m x m` interior nodes of the unit square (Dirichlet boundary
/// eliminated), each row divided by its diagonal as the PPE's rows are.
fn poisson(m: usize) -> CsrMatrix {
    let id = |i: usize, j: usize| i * m + j;
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            e.push((id(i, j), id(i, j), 1.0));
            let mut nb = |ii: usize, jj: usize| e.push((id(i, j), id(ii, jj), -0.25));
            if i > 0 {
                nb(i - 1, j);
            }
            if i + 1 < m {
                nb(i + 1, j);
            }
            if j > 0 {
                nb(i, j - 1);
            }
            if j + 1 < m {
                nb(i, j + 1);
            }
        }
    }
    csr(m * m, &e)
}

/// A particle-like Laplacian: every node of an `m x m` lattice coupled to all nodes within a
/// radius of 2.6 spacings with kernel-like weights `(1 - r / 2.6)^4`, row-scaled to a unit
/// diagonal; the nodes of the top row are Dirichlet (eliminated, as the free surface), the
/// other sides Neumann (a closed tank), so the operator is only just non-singular.
fn particle_laplacian(m: usize) -> CsrMatrix {
    lattice_laplacian(m, 0, &[]).0
}

/// [`particle_laplacian`] at "time step" `step`, like the PPE of moving particles: each weight
/// scaled by `1 + 0.2 sin(0.05 step + 0.9 a + 1.3 b)` (`a`, `b` the two nodes' ids, so the
/// operator is not symmetric), the nodes of `dirichlet` eliminated as well, and the unknowns in
/// the order of the node ids rotated by `7 step` (the solver reorders its particles now and
/// then). Returns the matrix and the node id of every row, its key.
fn lattice_laplacian(m: usize, step: usize, dirichlet: &[usize]) -> (CsrMatrix, Vec<u32>) {
    let reach = 2.6f64;
    let k = reach.ceil() as isize;
    let n = m * m;
    let eliminated = |id: usize| id / m == m - 1 || dirichlet.contains(&id);
    let unknowns: Vec<usize> = (0..n)
        .map(|i| (i + 7 * step) % n)
        .filter(|&id| !eliminated(id))
        .collect();
    let mut row_of = vec![usize::MAX; n];
    for (r, &id) in unknowns.iter().enumerate() {
        row_of[id] = r;
    }
    let t = 0.05 * step as f64;
    let mut e = Vec::new();
    for (r, &id) in unknowns.iter().enumerate() {
        let (i, j) = ((id / m) as isize, (id % m) as isize);
        let mut diag = 0.0;
        let mut off = Vec::new();
        for di in -k..=k {
            for dj in -k..=k {
                let (ii, jj) = (i + di, j + dj);
                if (di, dj) == (0, 0) || ii < 0 || jj < 0 || ii >= m as isize || jj >= m as isize {
                    continue;
                }
                let dist = ((di * di + dj * dj) as f64).sqrt();
                if dist >= reach {
                    continue;
                }
                let other = ii as usize * m + jj as usize;
                let w = (1.0 - dist / reach).powi(4)
                    * if step == 0 {
                        1.0
                    } else {
                        1.0 + 0.2 * (t + 0.9 * id as f64 + 1.3 * other as f64).sin()
                    };
                diag += w;
                if row_of[other] != usize::MAX {
                    off.push((row_of[other], w));
                }
            }
        }
        e.push((r, r, 1.0));
        for (c, w) in off {
            e.push((r, c, -w / diag));
        }
    }
    let keys = unknowns.iter().map(|&id| id as u32).collect();
    (csr(unknowns.len(), &e), keys)
}

fn mul(a: &CsrMatrix, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.rows()];
    spmv(a, x, &mut y);
    y
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Whether two vectors are equal bit for bit.
fn same_bits(x: &[f64], y: &[f64]) -> bool {
    x.len() == y.len() && x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits())
}

fn rhs(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 1.0 + ((i * 37) % 101) as f64 / 101.0)
        .collect()
}

fn iterations(a: &CsrMatrix, pc: Preconditioner) -> usize {
    let b = rhs(a.rows());
    let mut s = BiCgStab::new(pc).with_max_iterations(5000);
    let mut x = vec![0.0; a.rows()];
    let info = s.solve(a, &b, &mut x).unwrap();
    // Independent check of the answer.
    let r: Vec<f64> = mul(a, &x).iter().zip(&b).map(|(ax, bi)| bi - ax).collect();
    assert!(norm(&r) <= 1.01 * s.tolerance * norm(&b), "{pc:?}");
    info.iterations
}

#[test]
fn iterations_do_not_grow_with_the_problem_size() {
    // From 1,024 to 262,144 unknowns (x 256): ILU(0)'s iterations grow like 1/h, roughly
    // doubling per refinement; with AMG they must stay nearly flat. The bound, at most 1.5 times
    // the count of the coarsest grid plus 2, leaves room for the extra level of each
    // refinement but fails for anything that grows like 1/h (a factor of 16 over this range).
    let mut amg = Vec::new();
    let mut ilu = Vec::new();
    for m in [32, 64, 128, 256, 512] {
        let a = poisson(m);
        amg.push(iterations(&a, Preconditioner::Amg));
        if m <= 256 {
            ilu.push(iterations(&a, Preconditioner::Ilu0));
        }
    }
    eprintln!("poisson m = 32..512: AMG {amg:?}, ILU(0) (to 256) {ilu:?}");
    for &it in &amg {
        assert!(it <= amg[0] * 3 / 2 + 2, "AMG iterations {amg:?}");
    }
    // The contrast that makes AMG necessary for the scaling target: ILU(0) at least triples.
    assert!(ilu[3] >= 3 * ilu[0], "ILU(0) iterations {ilu:?}");
}

#[test]
fn particle_like_operator_converges_in_few_iterations() {
    // The PPE's structure: wide kernel stencil, unit diagonal, one Dirichlet side. Ten
    // iterations is about twice what the dam break's PPE needs (4.5 on average at dx = 5 mm);
    // ILU(0) needs over 30 there and more here.
    for m in [40, 120] {
        let a = particle_laplacian(m);
        let it = iterations(&a, Preconditioner::Amg);
        let ilu = iterations(&a, Preconditioner::Ilu0);
        eprintln!("particle Laplacian {m}x{m}: AMG {it}, ILU(0) {ilu} iterations");
        assert!(it <= 10, "{m}: {it} iterations");
        assert!(it < ilu, "{m}: AMG {it} vs ILU(0) {ilu}");
    }
}

#[test]
fn v_cycle_contracts_the_error() {
    // As a stationary iteration x <- x + M^-1 (b - A x), one V-cycle per step, the residual must
    // fall by at least half per cycle on Poisson. Four damped Jacobi sweeps (omega = 2/3) damp
    // the oscillatory modes by (2/3)^4 = 0.2 at best, and the aggregation's coarse correction
    // leaves some more (0.32 measured with the coarse level solved exactly, 0.39 with four
    // levels); Jacobi alone converges at 1 - O(h^2), above 0.999 here, and a wrong prolongator or
    // coarse operator gives factors near or above 1.
    let a = poisson(150);
    let amg = Amg::new(&a).unwrap();
    let b = rhs(a.rows());
    let mut x = vec![0.0; a.rows()];
    let mut r = b.clone();
    let mut z = vec![0.0; a.rows()];
    let r0 = norm(&r);
    let cycles = 8;
    for _ in 0..cycles {
        amg.apply(&a, &r, &mut z).unwrap();
        for (xi, zi) in x.iter_mut().zip(&z) {
            *xi += zi;
        }
        r = mul(&a, &x).iter().zip(&b).map(|(ax, bi)| bi - ax).collect();
    }
    let factor = (norm(&r) / r0).powf(1.0 / cycles as f64);
    eprintln!(
        "V-cycle convergence factor {factor:.3}, levels {:?}",
        amg.level_sizes()
    );
    assert!(factor < 0.5, "convergence factor {factor}");
}

#[test]
fn hierarchy_coarsens_and_stays_sparse() {
    let a = poisson(200);
    let amg = Amg::new(&a).unwrap();
    let sizes = amg.level_sizes();
    eprintln!(
        "levels {sizes:?}, operator complexity {:.2}",
        amg.operator_complexity()
    );
    assert_eq!(sizes[0], 40_000);
    // Every level at most two thirds of the one above (the stopping rule), the last one small
    // enough for the dense LU.
    for w in sizes.windows(2) {
        assert!(3 * w[1] <= 2 * w[0], "{sizes:?}");
    }
    assert!(*sizes.last().unwrap() <= amg.coarse_size, "{sizes:?}");
    // Aggregates of 3x3 nodes coarsen a 5-point stencil by about 9 per level; the smoothed
    // coarse operators have 9-point stencils, so the complexity is about 1 + 9/5 / 9 + ... ~
    // 1.3; 2 would mean a hierarchy whose cycle costs more than twice a fine-level sweep.
    assert!(
        amg.operator_complexity() < 2.0,
        "{}",
        amg.operator_complexity()
    );
}

#[test]
fn small_system_is_solved_exactly() {
    // At most `coarse_size` unknowns: a single level, the dense LU, so M^-1 = A^-1 and one
    // application solves the system to rounding.
    let a = poisson(11);
    let amg = Amg::new(&a).unwrap();
    assert_eq!(amg.level_sizes(), vec![121]);
    let b = rhs(121);
    let mut z = vec![0.0; 121];
    amg.apply(&a, &b, &mut z).unwrap();
    let r: Vec<f64> = mul(&a, &z).iter().zip(&b).map(|(ax, bi)| bi - ax).collect();
    assert!(norm(&r) <= 1e-12 * norm(&b), "{:e}", norm(&r));
}

#[test]
fn nonsymmetric_and_row_scaled_systems_converge() {
    // Upwind convection-diffusion with every other row scaled by 1e5: the Jacobi smoother and
    // the prolongator smoothing both divide by the diagonal, so the scaling must not matter.
    let m = 80;
    let h = 1.0 / (m + 1) as f64;
    let (cx, cy) = (30.0 * h, 10.0 * h);
    let id = |i: usize, j: usize| i * m + j;
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            let r = id(i, j);
            let s = if r % 2 == 1 { 1e5 } else { 1.0 };
            e.push((r, r, s * (4.0 + cx + cy)));
            if i > 0 {
                e.push((r, id(i - 1, j), s * (-1.0 - cx)));
            }
            if i + 1 < m {
                e.push((r, id(i + 1, j), -s));
            }
            if j > 0 {
                e.push((r, id(i, j - 1), s * (-1.0 - cy)));
            }
            if j + 1 < m {
                e.push((r, id(i, j + 1), -s));
            }
        }
    }
    let a = csr(m * m, &e);
    let it = iterations(&a, Preconditioner::Amg);
    assert!(it <= 15, "{it} iterations");
}

#[test]
fn bit_identical_for_any_thread_count() {
    // 90,000 unknowns: every kernel of the set-up and the cycle takes its parallel path.
    let a = particle_laplacian(300);
    let b = rhs(a.rows());
    let solve = || {
        let mut s = BiCgStab::new(Preconditioner::Amg);
        let mut x = vec![0.0; a.rows()];
        let info = s.solve(&a, &b, &mut x).unwrap();
        (x, info)
    };
    let (x1, i1) = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(solve);
    for threads in [2, 3] {
        let (x2, i2) = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(solve);
        assert_eq!(i1, i2, "{threads} threads");
        assert!(same_bits(&x1, &x2), "{threads} threads");
    }
}

#[test]
fn bad_input_is_an_error_and_leaves_it_empty() {
    let rect = {
        let mut t = TriMatI::<f64, u32>::new((3, 4));
        t.add_triplet(0, 0, 1.0);
        t.to_csr::<usize>()
    };
    assert!(matches!(Amg::new(&rect), Err(SolveError::Dimension(_))));
    // Row 1 has no diagonal entry.
    let a = csr(3, &[(0, 0, 1.0), (1, 0, -0.5), (1, 2, -0.5), (2, 2, 1.0)]);
    match Amg::new(&a) {
        Err(SolveError::Preconditioner(m)) => assert!(m.contains("row 1"), "{m}"),
        other => panic!("{other:?}"),
    }
    let mut amg = Amg::new(&poisson(30)).unwrap();
    assert!(amg.setup(&a).is_err());
    assert!(amg.is_empty());
    // Wrong vector lengths.
    let p10 = poisson(10);
    let amg = Amg::new(&p10).unwrap();
    let mut z = vec![0.0; 99];
    assert!(matches!(
        amg.apply(&p10, &[0.0; 100], &mut z),
        Err(SolveError::Dimension(_))
    ));
    // A matrix other than the one it was built for (the finest level is read from it): a
    // different size, or the same size with other entries.
    let mut z = vec![0.0; 100];
    assert!(matches!(
        amg.apply(&poisson(11), &[0.0; 100], &mut z),
        Err(SolveError::Dimension(_))
    ));
    let diagonal = csr(100, &(0..100).map(|i| (i, i, 1.0)).collect::<Vec<_>>());
    assert!(matches!(
        amg.apply(&diagonal, &[0.0; 100], &mut z),
        Err(SolveError::Dimension(_))
    ));
    // Through BiCGStab the same error, not a panic.
    let mut s = BiCgStab::new(Preconditioner::Amg);
    let mut x = vec![0.0; 3];
    assert!(matches!(
        s.solve(&a, &[1.0, 1.0, 1.0], &mut x),
        Err(SolveError::Preconditioner(_))
    ));
    assert_eq!(s.name(), "bicgstab+amg");
}

#[test]
fn solver_with_amg_matches_ilu0_on_the_dam_break() {
    // The same flow with either preconditioner: both solve every PPE to a relative residual of
    // 1e-8, so the pressures may differ by the solver tolerance times the condition number, not
    // by the physics. Over the first 100 steps of the dam break at dx = 20 mm the two runs must
    // agree to 1e-4 rho g H in pressure and 1e-6 m in position; a preconditioner that changed
    // the solution (a wrong row scaling, say) would show differences of order rho g H.
    use mdbc_isph::geometry::presets;
    use mdbc_isph::params::PpePreconditioner;
    use mdbc_isph::{Parameters, Solver};
    let run = |pc| {
        let params = Parameters {
            dx: 0.02,
            ppe_preconditioner: pc,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::lobovsky_tank()).unwrap();
        let mut iterations = 0;
        for _ in 0..100 {
            iterations += s.step().unwrap().ppe_iterations;
        }
        (s, iterations)
    };
    let (ilu, ilu_it) = run(PpePreconditioner::Ilu0);
    let (amg, amg_it) = run(PpePreconditioner::Amg);
    let (pi, pa) = (ilu.particles(), amg.particles());
    let rho_g_h = 1000.0 * 9.81 * 0.3;
    let dp = pi
        .pressure
        .iter()
        .zip(&pa.pressure)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dr = pi
        .position
        .iter()
        .zip(&pa.position)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    eprintln!(
        "dam break, 100 steps: max |dp| = {:.2e} rho g H, max |dr| = {dr:.2e} m; PPE iterations \
         ILU(0) {ilu_it}, AMG {amg_it}",
        dp / rho_g_h
    );
    assert!((ilu.time() - amg.time()).abs() < 1e-12);
    assert!(dp <= 1e-4 * rho_g_h, "{dp}");
    assert!(dr <= 1e-6, "{dr}");
    assert!(amg_it < ilu_it, "AMG {amg_it} vs ILU(0) {ilu_it}");
}

/// A matrix that defeats smoothed aggregation: Poisson shifted into indefiniteness
/// (`A - sigma I`, a Helmholtz operator with negative eigenvalues), for which the aggregation's
/// coarse correction has the wrong sign on the smooth modes. On 100^2 unknowns with
/// sigma = 0.03, AMG leaves a residual of 0.11 after 100 iterations.
fn shifted_poisson(m: usize, sigma: f64) -> CsrMatrix {
    let a = poisson(m);
    let mut t = TriMatI::<f64, u32>::new((m * m, m * m));
    for (v, (i, j)) in a.iter() {
        t.add_triplet(i as usize, j as usize, if i == j { v - sigma } else { *v });
    }
    t.to_csr::<usize>()
}

#[test]
fn amg_falls_back_to_ilu0_where_it_does_not_converge() {
    let a = shifted_poisson(100, 0.03);
    let b = rhs(a.rows());
    let mut strict = BiCgStab::new(Preconditioner::Amg);
    strict.fallback_to_ilu = false;
    strict.max_iterations = mdbc_isph::linsolve::AMG_FALLBACK_ITERATIONS;
    let mut x = vec![0.0; a.rows()];
    let alone = strict.solve(&a, &b, &mut x);
    eprintln!("AMG alone: {alone:?}");
    // ILU(0) alone converges on it, slowly (966 iterations measured).
    let mut ilu = BiCgStab::new(Preconditioner::Ilu0).with_max_iterations(2000);
    let mut x = vec![0.0; a.rows()];
    assert!(ilu.solve(&a, &b, &mut x).is_ok());
    assert!(alone.is_err(), "{alone:?}");
    let mut s = BiCgStab::new(Preconditioner::Amg).with_max_iterations(2000);
    let mut x = vec![0.0; a.rows()];
    let info = s.solve(&a, &b, &mut x).unwrap();
    eprintln!("with fallback: {info:?}");
    assert_eq!(s.amg_fallbacks(), 1);
    // The iterations of both attempts are counted.
    assert!(
        info.iterations > mdbc_isph::linsolve::AMG_FALLBACK_ITERATIONS,
        "{info:?}"
    );
    let r: Vec<f64> = mul(&a, &x).iter().zip(&b).map(|(ax, bi)| bi - ax).collect();
    assert!(norm(&r) <= 1.01 * s.tolerance * norm(&b));
    // Where AMG converges, no fallback.
    let p = poisson(64);
    let mut x = vec![0.0; p.rows()];
    s.solve(&p, &rhs(p.rows()), &mut x).unwrap();
    assert_eq!(s.amg_fallbacks(), 1);
}

/// Solves `a x = b` with `s` keyed by `keys` from a zero guess and checks the true residual
/// independently; returns the iterations and `x`.
fn keyed_solve(s: &mut BiCgStab, a: &CsrMatrix, keys: &[u32]) -> (usize, Vec<f64>) {
    let b = rhs(a.rows());
    let mut x = vec![0.0; a.rows()];
    let info = s.solve_keyed(a, &b, &mut x, keys).unwrap();
    let r: Vec<f64> = mul(a, &x).iter().zip(&b).map(|(ax, bi)| bi - ax).collect();
    assert!(norm(&r) <= 1.01 * s.tolerance * norm(&b));
    (info.iterations, x)
}

/// The systems of twelve "steps" of [`lattice_laplacian`] on a 48 x 48 lattice, the rows
/// rotated and the weights drifting each step, and at every step two more nodes of the row under
/// the eliminated top row eliminated as well (a free surface that moves).
fn moving_systems() -> Vec<(CsrMatrix, Vec<u32>)> {
    (0..12)
        .map(|step| {
            let dirichlet: Vec<usize> = (0..2 * step).map(|k| 46 * 48 + (k * 7) % 48).collect();
            lattice_laplacian(48, step, &dirichlet)
        })
        .collect()
}

#[test]
fn a_kept_hierarchy_serves_moving_systems_in_about_the_same_iterations() {
    // Every solve meets the tolerance on its own system (checked in keyed_solve), whether its
    // hierarchy was built for it or kept from an earlier system with other weights, fewer
    // unknowns and another row order; a kept hierarchy costs at most AMG_REUSE_EXTRA_ITERATIONS
    // iterations beyond its first solve's before the solve that exceeds them (the rule that
    // rebuilds it), so the kept run's iterations exceed the built run's by at most that plus
    // one solve's per hierarchy.
    let systems = moving_systems();
    //
    // What a kept hierarchy serves worst are unknowns eliminated inside the domain (nodes that
    // pin the pressure where its coarse levels still see unknowns): with 4 more scattered interior
    // nodes eliminated per step, 6 iterations grew to 10-11 within four steps (measured); in the
    // PPE those are the particles that the cavitation passes of a step turn into p = 0.
    let mut fresh = BiCgStab::new(Preconditioner::Amg);
    let mut kept = BiCgStab::new(Preconditioner::Amg);
    kept.amg_reuse = 6;
    let (mut it_fresh, mut it_kept) = (Vec::new(), Vec::new());
    for (a, keys) in &systems {
        it_fresh.push(keyed_solve(&mut fresh, a, keys).0);
        it_kept.push(keyed_solve(&mut kept, a, keys).0);
    }
    eprintln!(
        "iterations, built every solve: {it_fresh:?}; kept for up to 6: {it_kept:?}; \
         hierarchies built {} and {}",
        fresh.amg_builds(),
        kept.amg_builds()
    );
    assert_eq!(fresh.amg_builds(), 12);
    // Built at solves 1 and 7 unless a slow solve asked for more.
    assert!(
        (2..=6).contains(&kept.amg_builds()),
        "{}",
        kept.amg_builds()
    );
    let budget = mdbc_isph::linsolve::AMG_REUSE_EXTRA_ITERATIONS;
    let worst = *it_kept.iter().max().unwrap();
    let (sum_fresh, sum_kept) = (
        it_fresh.iter().sum::<usize>(),
        it_kept.iter().sum::<usize>(),
    );
    assert!(
        sum_kept <= sum_fresh + kept.amg_builds() as usize * (budget + worst),
        "{sum_kept} kept against {sum_fresh} built"
    );
    assert_eq!(kept.amg_fallbacks(), 0);
}

#[test]
fn the_reuse_limit_and_unknown_keys_decide_when_a_hierarchy_is_built() {
    let (a, keys) = lattice_laplacian(40, 0, &[]);
    let mut s = BiCgStab::new(Preconditioner::Amg);
    s.amg_reuse = 4;
    // The same system ten times: built at solves 1, 5 and 9.
    for _ in 0..10 {
        keyed_solve(&mut s, &a, &keys);
    }
    assert_eq!(s.amg_builds(), 3);
    // Keys it has never seen (every key moved by the lattice size): built anew at once.
    let n = 40 * 40;
    let foreign: Vec<u32> = keys.iter().map(|k| k + n).collect();
    keyed_solve(&mut s, &a, &foreign);
    assert_eq!(s.amg_builds(), 4);
    // Just under the share of known keys it needs (AMG_REUSE_MIN_KNOWN): built anew.
    let known = (mdbc_isph::linsolve::AMG_REUSE_MIN_KNOWN * keys.len() as f64).ceil() as usize - 1;
    let mixed: Vec<u32> = (0..keys.len())
        .map(|r| {
            if r < known {
                foreign[r]
            } else {
                foreign[r] + n
            }
        })
        .collect();
    keyed_solve(&mut s, &a, &mixed);
    assert_eq!(s.amg_builds(), 5);
    // Unkeyed solves always build, and a reuse of 1 (the default) builds every keyed solve.
    s.solve(&a, &rhs(a.rows()), &mut vec![0.0; a.rows()])
        .unwrap();
    assert_eq!(s.amg_builds(), 6);
    s.amg_reuse = 1;
    keyed_solve(&mut s, &a, &keys);
    keyed_solve(&mut s, &a, &keys);
    assert_eq!(s.amg_builds(), 8);
}

#[test]
fn forgetting_gives_the_solves_of_a_new_solver_bit_for_bit() {
    let systems = moving_systems();
    let mut s = BiCgStab::new(Preconditioner::Amg);
    s.amg_reuse = 8;
    for (a, keys) in &systems[..3] {
        keyed_solve(&mut s, a, keys);
    }
    s.forget();
    let mut new = BiCgStab::new(Preconditioner::Amg);
    new.amg_reuse = 8;
    for (a, keys) in &systems[3..] {
        let (_, x1) = keyed_solve(&mut s, a, keys);
        let (_, x2) = keyed_solve(&mut new, a, keys);
        assert!(same_bits(&x1, &x2));
    }
    // Without forgetting, the kept hierarchy of systems[2] serves systems[3]: a different
    // (equally converged) answer, which is what the forgetting is for.
    let mut kept = BiCgStab::new(Preconditioner::Amg);
    kept.amg_reuse = 8;
    for (a, keys) in &systems[..3] {
        keyed_solve(&mut kept, a, keys);
    }
    let (_, x_kept) = keyed_solve(&mut kept, &systems[3].0, &systems[3].1);
    let mut again = BiCgStab::new(Preconditioner::Amg);
    let (_, x_new) = keyed_solve(&mut again, &systems[3].0, &systems[3].1);
    assert!(!same_bits(&x_kept, &x_new));
}

#[test]
fn kept_hierarchies_are_bit_identical_for_any_thread_count() {
    let systems = moving_systems();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = BiCgStab::new(Preconditioner::Amg);
            s.amg_reuse = 5;
            systems
                .iter()
                .flat_map(|(a, keys)| keyed_solve(&mut s, a, keys).1)
                .collect::<Vec<f64>>()
        })
    };
    let one = run(1);
    for threads in [2, 3] {
        let other = run(threads);
        assert!(same_bits(&one, &other));
    }
}

#[test]
fn keys_of_the_wrong_length_are_refused_and_the_solver_goes_on() {
    let (a, keys) = lattice_laplacian(20, 0, &[]);
    let mut s = BiCgStab::new(Preconditioner::Amg);
    s.amg_reuse = 4;
    let b = rhs(a.rows());
    let mut x = vec![0.0; a.rows()];
    let e = s.solve_keyed(&a, &b, &mut x, &keys[1..]).unwrap_err();
    assert!(matches!(e, SolveError::Dimension(_)), "{e}");
    assert!(e.to_string().contains("keys"), "{e}");
    // Keys given twice keep nothing (each solve builds) but solve all the same.
    let twice = vec![3u32; a.rows()];
    keyed_solve(&mut s, &a, &twice);
    keyed_solve(&mut s, &a, &twice);
    assert_eq!(s.amg_builds(), 2);
    keyed_solve(&mut s, &a, &keys);
    keyed_solve(&mut s, &a, &keys);
    assert_eq!(s.amg_builds(), 3);
}

/// 5-point `-Δ` on `m x m` nodes with the y couplings `eps` times the x couplings, row-scaled
/// to a unit diagonal (Dirichlet boundary eliminated): smoothed aggregation coarsens it along
/// x lines, which a hierarchy built for the isotropic [`poisson`] does not.
fn anisotropic_poisson(m: usize, eps: f64) -> CsrMatrix {
    let id = |i: usize, j: usize| i * m + j;
    let (wx, wy) = (0.5 / (1.0 + eps), 0.5 * eps / (1.0 + eps));
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            e.push((id(i, j), id(i, j), 1.0));
            if i > 0 {
                e.push((id(i, j), id(i - 1, j), -wy));
            }
            if i + 1 < m {
                e.push((id(i, j), id(i + 1, j), -wy));
            }
            if j > 0 {
                e.push((id(i, j), id(i, j - 1), -wx));
            }
            if j + 1 < m {
                e.push((id(i, j), id(i, j + 1), -wx));
            }
        }
    }
    csr(m * m, &e)
}

#[test]
fn a_kept_hierarchy_that_slows_down_is_built_anew() {
    // A hierarchy built for the isotropic Laplacian serves the same unknowns' strongly
    // anisotropic operator: that solve takes more than AMG_REUSE_EXTRA_ITERATIONS iterations
    // beyond the first's, so the next system gets a hierarchy of its own, and with it exactly
    // the solve of a new solver.
    let m = 40;
    let keys: Vec<u32> = (0..(m * m) as u32).collect();
    let iso = poisson(m);
    let aniso = anisotropic_poisson(m, 1e-3);
    let mut s = BiCgStab::new(Preconditioner::Amg);
    s.amg_reuse = 10;
    let (first, _) = keyed_solve(&mut s, &iso, &keys);
    let (slow, _) = keyed_solve(&mut s, &aniso, &keys);
    assert_eq!(s.amg_builds(), 1);
    let (rebuilt, x) = keyed_solve(&mut s, &aniso, &keys);
    assert_eq!(s.amg_builds(), 2);
    let mut new = BiCgStab::new(Preconditioner::Amg);
    let (own, x_new) = keyed_solve(&mut new, &aniso, &keys);
    eprintln!(
        "isotropic {first}, anisotropic with its hierarchy {slow}, rebuilt {rebuilt}, own {own}"
    );
    assert!(
        slow > first + mdbc_isph::linsolve::AMG_REUSE_EXTRA_ITERATIONS,
        "{slow} against {first}"
    );
    assert_eq!(rebuilt, own);
    assert!(same_bits(&x, &x_new));
}

#[test]
fn a_kept_hierarchy_that_does_not_converge_is_built_anew_before_ilu0_is_tried() {
    // A hierarchy kept from the Poisson matrix meets the indefinite shifted one (same keys):
    // it does not converge within AMG_FALLBACK_ITERATIONS, so one is built for the system
    // itself, which does not converge either (see amg_falls_back_to_ilu0_...), and ILU(0) then
    // solves it; the iterations of all three attempts are counted.
    let m = 100;
    let keys: Vec<u32> = (0..(m * m) as u32).collect();
    let mut s = BiCgStab::new(Preconditioner::Amg).with_max_iterations(2000);
    s.amg_reuse = 8;
    keyed_solve(&mut s, &poisson(m), &keys);
    assert_eq!(s.amg_builds(), 1);
    let (iterations, _) = keyed_solve(&mut s, &shifted_poisson(m, 0.03), &keys);
    assert_eq!(s.amg_builds(), 2);
    assert_eq!(s.amg_fallbacks(), 1);
    assert!(
        iterations > 2 * mdbc_isph::linsolve::AMG_FALLBACK_ITERATIONS,
        "{iterations}"
    );
}
