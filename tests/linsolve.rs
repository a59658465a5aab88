//! Tests of the native sparse linear solver (BiCGStab with None / Jacobi / ILU(0) / AMG).

use mdbc_isph::linsolve::{
    spmv, try_spmv, BiCgStab, CsrMatrix, Ilu0, Jacobi, LinearSolver, Preconditioner, SolveError,
};
use proptest::prelude::*;
use sprs::TriMatI;

const ALL: [Preconditioner; 4] = [
    Preconditioner::None,
    Preconditioner::Jacobi,
    Preconditioner::Ilu0,
    Preconditioner::Amg,
];

fn csr(n: usize, m: usize, entries: &[(usize, usize, f64)]) -> CsrMatrix {
    let mut t = TriMatI::<f64, u32>::new((n, m));
    for &(i, j, v) in entries {
        t.add_triplet(i, j, v);
    }
    t.to_csr::<usize>()
}

/// 5-point Laplacian `-Δ` on the interior nodes of an `m x m` grid of the unit square,
/// homogeneous Dirichlet boundary eliminated, scaled by `1/h^2`, `h = 1/(m+1)`.
fn poisson(m: usize) -> CsrMatrix {
    let h2 = 1.0 / ((m + 1) as f64).powi(2);
    let id = |i: usize, j: usize| i * m + j;
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            e.push((id(i, j), id(i, j), 4.0 / h2));
            if i > 0 {
                e.push((id(i, j), id(i - 1, j), -1.0 / h2));
            }
            if i + 1 < m {
                e.push((id(i, j), id(i + 1, j), -1.0 / h2));
            }
            if j > 0 {
                e.push((id(i, j), id(i, j - 1), -1.0 / h2));
            }
            if j + 1 < m {
                e.push((id(i, j), id(i, j + 1), -1.0 / h2));
            }
        }
    }
    csr(m * m, m * m, &e)
}

/// Exact 2-norm condition number of [`poisson`]: the eigenvalues are
/// `(4 - 2 cos(k pi h) - 2 cos(l pi h)) / h^2`, `k, l = 1..m`, so
/// `kappa = (1 + cos(pi h)) / (1 - cos(pi h)) = cot^2(pi h / 2)`.
fn poisson_condition(m: usize) -> f64 {
    let h = 1.0 / (m + 1) as f64;
    let c = (std::f64::consts::PI * h).cos();
    (1.0 + c) / (1.0 - c)
}

/// Smooth manufactured solution on an `m x m` interior grid.
fn manufactured(m: usize) -> Vec<f64> {
    let h = 1.0 / (m + 1) as f64;
    let mut x = Vec::with_capacity(m * m);
    for i in 0..m {
        for j in 0..m {
            let (px, py) = ((i + 1) as f64 * h, (j + 1) as f64 * h);
            x.push(
                (std::f64::consts::PI * px).sin() * (2.0 * std::f64::consts::PI * py).sin()
                    + px * py,
            );
        }
    }
    x
}

/// Upwind convection-diffusion `-Δu + c . grad u` on an `m x m` interior grid, non-symmetric,
/// with the rows of odd index multiplied by `row_scale`.
fn convection_diffusion(m: usize, c: (f64, f64), row_scale: f64) -> CsrMatrix {
    let h = 1.0 / (m + 1) as f64;
    let d = 1.0 / (h * h);
    let (cx, cy) = (c.0 / h, c.1 / h);
    let id = |i: usize, j: usize| i * m + j;
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            let r = id(i, j);
            let s = if r % 2 == 1 { row_scale } else { 1.0 };
            e.push((r, r, s * (4.0 * d + cx + cy)));
            if i > 0 {
                e.push((r, id(i - 1, j), s * (-d - cx)));
            }
            if i + 1 < m {
                e.push((r, id(i + 1, j), s * -d));
            }
            if j > 0 {
                e.push((r, id(i, j - 1), s * (-d - cy)));
            }
            if j + 1 < m {
                e.push((r, id(i, j + 1), s * -d));
            }
        }
    }
    csr(m * m, m * m, &e)
}

fn mul(a: &CsrMatrix, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.rows()];
    spmv(a, x, &mut y);
    y
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Relative residual `|b - A x| / |b|`, computed independently of the solver (triplet loop).
fn true_residual(a: &CsrMatrix, b: &[f64], x: &[f64]) -> f64 {
    let mut r = b.to_vec();
    for (v, (i, j)) in a.iter() {
        let (i, j) = (i as usize, j as usize);
        r[i] -= v * x[j];
    }
    norm(&r) / norm(b)
}

#[test]
fn poisson_manufactured_solution_all_preconditioners() {
    let m = 60;
    let a = poisson(m);
    let xs = manufactured(m);
    let b = mul(&a, &xs);
    let kappa = poisson_condition(m);
    let mut iters = Vec::new();
    for pc in ALL {
        let mut solver = BiCgStab::new(pc);
        let mut x = vec![0.0; m * m];
        let info = solver.solve(&a, &b, &mut x).unwrap();
        let res = true_residual(&a, &b, &x);
        assert!(res <= solver.tolerance, "{pc:?}: residual {res:e}");
        // |x - x*| / |x*| <= kappa(A) |b - A x| / |b| <= kappa * tol, kappa = cot^2(pi h/2) ~ 1.5e3.
        let err: Vec<f64> = x.iter().zip(&xs).map(|(u, v)| u - v).collect();
        let rel = norm(&err) / norm(&xs);
        let bound = kappa * solver.tolerance;
        assert!(rel <= bound, "{pc:?}: error {rel:e} > bound {bound:e}");
        eprintln!(
            "poisson {m}x{m} {pc:?}: {} iterations, residual {:.2e}, error {rel:.2e} (bound {bound:.2e})",
            info.iterations, info.residual
        );
        iters.push(info.iterations);
    }
    let (none, jacobi, ilu, amg) = (iters[0], iters[1], iters[2], iters[3]);
    assert!(ilu < jacobi, "ILU0 {ilu} vs Jacobi {jacobi}");
    assert!(amg < ilu, "AMG {amg} vs ILU0 {ilu}");
    // On a constant-diagonal matrix Jacobi is a scalar multiple of the identity, and BiCGStab is
    // invariant to scaling the operator: Jacobi and None agree in exact arithmetic, so only
    // "not worse" (up to rounding) can be asserted here. The strict ordering on a matrix where
    // the diagonal varies is asserted in `jacobi_beats_none_on_row_scaled_poisson`.
    assert!(jacobi <= none + 2, "Jacobi {jacobi} vs None {none}");
}

#[test]
fn jacobi_beats_none_on_row_scaled_poisson() {
    // Poisson with half of the rows scaled by 1e4 (as the ISPH boundary rows): None either fails
    // within the limit or needs more iterations than Jacobi, which undoes the scaling.
    let m = 40;
    let a0 = poisson(m);
    let scale: Vec<f64> = (0..m * m)
        .map(|i| if (i / m) % 2 == 0 { 1.0 } else { 1e4 })
        .collect();
    let mut t = TriMatI::<f64, u32>::new((m * m, m * m));
    for (v, (i, j)) in a0.iter() {
        let (i, j) = (i as usize, j as usize);
        t.add_triplet(i, j, v * scale[i]);
    }
    let a: CsrMatrix = t.to_csr::<usize>();
    let xs = manufactured(m);
    let b = mul(&a, &xs);
    let mut jac = BiCgStab::new(Preconditioner::Jacobi);
    let mut x = vec![0.0; m * m];
    let ij = jac.solve(&a, &b, &mut x).unwrap().iterations;
    assert!(true_residual(&a, &b, &x) <= jac.tolerance);
    let mut none = BiCgStab::new(Preconditioner::None);
    let mut x = vec![0.0; m * m];
    match none.solve(&a, &b, &mut x) {
        Ok(info) => {
            eprintln!(
                "row-scaled poisson: None {} vs Jacobi {ij}",
                info.iterations
            );
            assert!(
                ij < info.iterations,
                "Jacobi {ij} vs None {}",
                info.iterations
            )
        }
        Err(e) => eprintln!("row-scaled poisson: None failed ({e}), Jacobi {ij}"),
    }
}

#[test]
fn badly_scaled_convection_diffusion() {
    let m = 50;
    let a = convection_diffusion(m, (40.0, 25.0), 1e5);
    let xs: Vec<f64> = (0..m * m)
        .map(|i| 1.0 + ((i * 37) % 101) as f64 / 101.0)
        .collect();
    let b = mul(&a, &xs);
    for pc in [
        Preconditioner::Jacobi,
        Preconditioner::Ilu0,
        Preconditioner::Amg,
    ] {
        let mut solver = BiCgStab::new(pc);
        let mut x = vec![0.0; m * m];
        let info = solver.solve(&a, &b, &mut x).unwrap();
        let res = true_residual(&a, &b, &x);
        assert!(info.residual < solver.tolerance, "{pc:?}: {info:?}");
        assert!(
            res < solver.tolerance,
            "{pc:?}: independent residual {res:e}"
        );
        assert!(
            (res - info.residual).abs() <= 1e-3 * solver.tolerance,
            "{pc:?}: reported {:e}, independent {res:e}",
            info.residual
        );
        eprintln!("convection-diffusion {pc:?}: {info:?}");
    }
}

#[test]
fn warm_start_from_converged_solution() {
    let m = 30;
    let a = convection_diffusion(m, (10.0, -5.0), 1.0);
    let b: Vec<f64> = (0..m * m).map(|i| (i as f64 * 0.1).sin() + 1.0).collect();
    for pc in ALL {
        let mut solver = BiCgStab::new(pc);
        let mut x = vec![0.0; m * m];
        let first = solver.solve(&a, &b, &mut x).unwrap();
        assert!(first.iterations > 1);
        let again = solver.solve(&a, &b, &mut x).unwrap();
        assert!(again.iterations <= 1, "{pc:?}: {again:?}");
        assert!(true_residual(&a, &b, &x) <= solver.tolerance);
    }
}

#[test]
fn zero_rhs_gives_zero_solution() {
    let a = poisson(5);
    let mut x = vec![3.0; 25];
    let info = BiCgStab::default().solve(&a, &[0.0; 25], &mut x).unwrap();
    assert_eq!(info.iterations, 0);
    assert_eq!(info.residual, 0.0);
    assert!(x.iter().all(|v| *v == 0.0));
}

#[test]
fn ilu0_on_tridiagonal_is_exact_lu() {
    let n = 50;
    let lower: Vec<f64> = (0..n).map(|i| -1.0 - 0.01 * i as f64).collect();
    let upper: Vec<f64> = (0..n).map(|i| -0.5 + 0.003 * i as f64).collect();
    let diag: Vec<f64> = (0..n).map(|i| 3.0 + (i % 7) as f64 * 0.1).collect();
    let mut e = Vec::new();
    for i in 0..n {
        e.push((i, i, diag[i]));
        if i > 0 {
            e.push((i, i - 1, lower[i]));
        }
        if i + 1 < n {
            e.push((i, i + 1, upper[i]));
        }
    }
    let a = csr(n, n, &e);
    let r: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
    let ilu = Ilu0::new(&a).unwrap();
    let mut z = vec![0.0; n];
    ilu.apply(&r, &mut z).unwrap();
    // Thomas algorithm.
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    c[0] = upper[0] / diag[0];
    d[0] = r[0] / diag[0];
    for i in 1..n {
        let den = diag[i] - lower[i] * c[i - 1];
        c[i] = upper[i] / den;
        d[i] = (r[i] - lower[i] * d[i - 1]) / den;
    }
    let mut t = vec![0.0; n];
    t[n - 1] = d[n - 1];
    for i in (0..n - 1).rev() {
        t[i] = d[i] - c[i] * t[i + 1];
    }
    for i in 0..n {
        assert!(
            (z[i] - t[i]).abs() <= 1e-13 * t[i].abs().max(1.0),
            "row {i}: {} vs {}",
            z[i],
            t[i]
        );
    }
    // And so a solve with ILU(0) converges in one iteration.
    let mut x = vec![0.0; n];
    let info = BiCgStab::default().solve(&a, &r, &mut x).unwrap();
    assert_eq!(info.iterations, 1);
}

#[test]
fn zero_diagonal_with_jacobi_names_the_row() {
    let a = csr(3, 3, &[(0, 0, 2.0), (1, 1, 0.0), (1, 0, 1.0), (2, 2, 1.0)]);
    let mut s = BiCgStab::new(Preconditioner::Jacobi);
    let err = s.solve(&a, &[1.0, 1.0, 1.0], &mut [0.0; 3]).unwrap_err();
    match &err {
        SolveError::Preconditioner(msg) => assert!(msg.contains("row 1"), "{msg}"),
        e => panic!("unexpected {e:?}"),
    }
    // A structurally missing diagonal is reported too.
    let a = csr(2, 2, &[(0, 0, 2.0), (1, 0, 1.0)]);
    assert!(matches!(Jacobi::new(&a), Err(SolveError::Preconditioner(m)) if m.contains("row 1")));
}

#[test]
fn zero_pivot_with_ilu0_names_the_row() {
    // [[1, 1], [1, 1]]: the pivot of row 1 becomes 1 - 1 * 1 = 0.
    let a = csr(2, 2, &[(0, 0, 1.0), (0, 1, 1.0), (1, 0, 1.0), (1, 1, 1.0)]);
    let mut s = BiCgStab::new(Preconditioner::Ilu0);
    match s.solve(&a, &[1.0, 2.0], &mut [0.0; 2]).unwrap_err() {
        SolveError::Preconditioner(msg) => assert!(msg.contains("row 1"), "{msg}"),
        e => panic!("unexpected {e:?}"),
    }
    let a = csr(2, 2, &[(0, 0, 0.0), (0, 1, 1.0), (1, 0, 1.0), (1, 1, 1.0)]);
    assert!(matches!(Ilu0::new(&a), Err(SolveError::Preconditioner(m)) if m.contains("row 0")));
}

#[test]
fn dimension_errors() {
    let a = poisson(3);
    let mut s = BiCgStab::default();
    assert!(matches!(
        s.solve(&a, &[1.0; 8], &mut [0.0; 9]),
        Err(SolveError::Dimension(_))
    ));
    assert!(matches!(
        s.solve(&a, &[1.0; 9], &mut [0.0; 10]),
        Err(SolveError::Dimension(_))
    ));
    let rect = csr(2, 3, &[(0, 0, 1.0), (1, 1, 1.0), (1, 2, 1.0)]);
    for pc in ALL {
        let mut s = BiCgStab::new(pc);
        assert!(matches!(
            s.solve(&rect, &[1.0; 2], &mut [0.0; 2]),
            Err(SolveError::Dimension(_))
        ));
        assert!(matches!(
            s.solve(&rect, &[1.0; 2], &mut [0.0; 3]),
            Err(SolveError::Dimension(_))
        ));
    }
    assert!(matches!(Ilu0::new(&rect), Err(SolveError::Dimension(_))));
    assert!(matches!(Jacobi::new(&rect), Err(SolveError::Dimension(_))));
    let mut y = [0.0; 2];
    assert!(matches!(
        try_spmv(&rect, &[1.0; 2], &mut y),
        Err(SolveError::Dimension(_))
    ));
    let ilu = Ilu0::new(&a).unwrap();
    assert!(matches!(
        ilu.apply(&[1.0; 9], &mut [0.0; 8]),
        Err(SolveError::Dimension(_))
    ));
}

#[test]
fn non_finite_inputs_are_errors() {
    let a = poisson(3);
    let mut s = BiCgStab::default();
    let mut b = [1.0; 9];
    b[4] = f64::NAN;
    match s.solve(&a, &b, &mut [0.0; 9]) {
        Err(SolveError::InvalidInput(m)) => assert!(m.contains("b[4]"), "{m}"),
        r => panic!("unexpected {r:?}"),
    }
    let mut x = [0.0; 9];
    x[2] = f64::INFINITY;
    assert!(matches!(
        s.solve(&a, &[1.0; 9], &mut x),
        Err(SolveError::InvalidInput(_))
    ));
    let bad = csr(2, 2, &[(0, 0, 1.0), (1, 1, f64::NAN)]);
    assert!(matches!(
        s.solve(&bad, &[1.0; 2], &mut [0.0; 2]),
        Err(SolveError::InvalidInput(_))
    ));
    s.tolerance = f64::NAN;
    assert!(matches!(
        s.solve(&a, &[1.0; 9], &mut [0.0; 9]),
        Err(SolveError::InvalidInput(_))
    ));
}

#[test]
fn iteration_limit_gives_not_converged() {
    let m = 40;
    let a = poisson(m);
    let b = mul(&a, &manufactured(m));
    for pc in ALL {
        let mut s = BiCgStab::new(pc).with_max_iterations(1);
        let mut x = vec![0.0; m * m];
        match s.solve(&a, &b, &mut x) {
            Err(SolveError::NotConverged {
                iterations,
                residual,
            }) => {
                assert_eq!(iterations, 1);
                assert!(residual > s.tolerance && residual.is_finite());
                assert!((residual - true_residual(&a, &b, &x)).abs() <= 1e-10 * residual);
            }
            r => panic!("{pc:?}: unexpected {r:?}"),
        }
    }
}

#[test]
fn breakdown_is_detected() {
    // Skew-symmetric: (r0, A r0) = 0 on the first step.
    let a = csr(2, 2, &[(0, 1, 1.0), (1, 0, -1.0)]);
    let mut s = BiCgStab::new(Preconditioner::None);
    assert!(matches!(
        s.solve(&a, &[1.0, 0.0], &mut [0.0; 2]),
        Err(SolveError::Breakdown { .. })
    ));
}

#[test]
fn solves_are_bit_identical_and_thread_count_independent() {
    // 10 000 rows: above the parallel thresholds of spmv, dot products and updates.
    let m = 100;
    let a = convection_diffusion(m, (30.0, 10.0), 1.0);
    let b: Vec<f64> = (0..m * m).map(|i| ((i * 13) % 17) as f64 - 8.0).collect();
    for pc in ALL {
        let solve = || {
            let mut s = BiCgStab::new(pc).with_max_iterations(5000);
            let mut x = vec![0.0; m * m];
            let info = s.solve(&a, &b, &mut x).unwrap();
            (x, info)
        };
        let (x1, i1) = solve();
        let (x2, i2) = solve();
        assert_eq!(i1, i2);
        assert!(x1.iter().zip(&x2).all(|(u, v)| u.to_bits() == v.to_bits()));
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (x3, i3) = pool.install(solve);
            assert_eq!(i1, i3, "{pc:?}, {threads} threads");
            assert!(x1.iter().zip(&x3).all(|(u, v)| u.to_bits() == v.to_bits()));
        }
    }
}

#[test]
fn csc_input_and_spmv_agree_with_csr() {
    let m = 70; // 4900 rows: parallel spmv path
    let a = convection_diffusion(m, (5.0, 3.0), 10.0);
    let x: Vec<f64> = (0..m * m).map(|i| (i as f64).sqrt()).collect();
    let y = mul(&a, &x);
    let c = a.to_csc();
    let mut yc = vec![0.0; m * m];
    try_spmv(&c, &x, &mut yc).unwrap();
    let mut yd = vec![0.0; m * m];
    for (v, (i, j)) in a.iter() {
        let (i, j) = (i as usize, j as usize);
        yd[i] += v * x[j];
    }
    for i in 0..m * m {
        assert!((y[i] - yd[i]).abs() <= 1e-12 * yd[i].abs().max(1.0));
        assert!((yc[i] - yd[i]).abs() <= 1e-12 * yd[i].abs().max(1.0));
    }
    let mut s = BiCgStab::default();
    let mut x1 = vec![0.0; m * m];
    s.solve(&c, &y, &mut x1).unwrap();
    assert!(true_residual(&a, &y, &x1) <= s.tolerance);
}

#[test]
fn name_reports_preconditioner() {
    assert_eq!(BiCgStab::default().name(), "bicgstab+ilu0");
    assert_eq!(
        BiCgStab::new(Preconditioner::Jacobi).name(),
        "bicgstab+jacobi"
    );
    assert_eq!(BiCgStab::new(Preconditioner::None).name(), "bicgstab");
    let d = BiCgStab::default();
    assert_eq!((d.tolerance, d.max_iterations), (1e-8, 1000));
    assert_eq!(d.preconditioner, Preconditioner::Ilu0);
}

fn diag_dominant() -> impl Strategy<Value = (CsrMatrix, Vec<f64>)> {
    (1usize..200).prop_flat_map(|n| {
        let offdiag = proptest::collection::vec((0..n, 0..n, -1.0f64..1.0), 0..(6 * n));
        let diag = proptest::collection::vec((1.05f64..3.0, any::<bool>()), n);
        let b = proptest::collection::vec(-10.0f64..10.0, n);
        (Just(n), offdiag, diag, b).prop_map(|(n, off, diag, b)| {
            let mut t = TriMatI::<f64, u32>::new((n, n));
            let mut row_sum = vec![0.0f64; n];
            for &(i, j, v) in &off {
                if i != j {
                    t.add_triplet(i, j, v);
                    row_sum[i] += v.abs();
                }
            }
            for (i, &(f, neg)) in diag.iter().enumerate() {
                let d = f * row_sum[i].max(0.1);
                t.add_triplet(i, i, if neg { -d } else { d });
            }
            (t.to_csr::<usize>(), b)
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: None,
        ..ProptestConfig::with_cases(64)
    })]
    #[test]
    fn random_diagonally_dominant_systems((a, b) in diag_dominant()) {
        for pc in ALL {
            let mut s = BiCgStab::new(pc);
            let mut x = vec![0.0; a.rows()];
            let info = s.solve(&a, &b, &mut x);
            prop_assert!(info.is_ok(), "{:?}: {:?}", pc, info);
            if norm(&b) > 0.0 {
                let res = true_residual(&a, &b, &x);
                prop_assert!(res <= s.tolerance * (1.0 + 1e-6), "{:?}: {:e}", pc, res);
            }
        }
    }
}

/// Timing of a large system (10^6 rows); run with `cargo test --release -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing_large_poisson() {
    let m = 1000;
    let a = convection_diffusion(m, (20.0, 10.0), 1.0);
    let b = vec![1.0; m * m];
    for pc in ALL {
        let iters: usize = std::env::var("LIN_TIMING_ITERS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(5000);
        let mut s = BiCgStab::new(pc).with_max_iterations(iters);
        let mut x = vec![0.0; m * m];
        let t = std::time::Instant::now();
        let info = s.solve(&a, &b, &mut x);
        eprintln!("{m}x{m} {pc:?}: {info:?} in {:.2?}", t.elapsed());
    }
}
