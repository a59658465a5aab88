//! Tests of the block-Jacobi ILU(0) preconditioner (`BlockIlu0`, `Parameters::ppe_ilu_blocks`).

use mdbc_isph::linsolve::{
    BiCgStab, BlockIlu0, CsrMatrix, Ilu0, LinearSolver, Preconditioner, SolveError,
};
use sprs::TriMatI;

fn csr(n: usize, entries: &[(usize, usize, f64)]) -> CsrMatrix {
    let mut t = TriMatI::<f64, u32>::new((n, n));
    for &(i, j, v) in entries {
        t.add_triplet(i, j, v);
    }
    t.to_csr::<usize>()
}

/// Upwinded convection-diffusion on an `m x m` grid, rows in row-major order (so the equal
/// ranges of rows that the partition starts from are bands of the grid): diagonally dominant,
/// non-symmetric, like the PPE.
fn convection_diffusion(m: usize) -> CsrMatrix {
    let id = |i: usize, j: usize| i * m + j;
    let (cx, cy) = (0.3, 0.1);
    let mut e = Vec::new();
    for i in 0..m {
        for j in 0..m {
            e.push((id(i, j), id(i, j), 4.0 + cx + cy));
            if i > 0 {
                e.push((id(i, j), id(i - 1, j), -1.0 - cy));
            }
            if i + 1 < m {
                e.push((id(i, j), id(i + 1, j), -1.0));
            }
            if j > 0 {
                e.push((id(i, j), id(i, j - 1), -1.0 - cx));
            }
            if j + 1 < m {
                e.push((id(i, j), id(i, j + 1), -1.0));
            }
        }
    }
    csr(m * m, &e)
}

fn mul(a: &CsrMatrix, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.rows()];
    mdbc_isph::linsolve::spmv(a, x, &mut y);
    y
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A tridiagonal block of `n` rows starting at row `o`, with row-dependent coefficients.
fn tridiagonal(o: usize, n: usize, seed: f64, e: &mut Vec<(usize, usize, f64)>) {
    for i in 0..n {
        e.push((o + i, o + i, 3.0 + seed + (i % 5) as f64 * 0.1));
        if i > 0 {
            e.push((o + i, o + i - 1, -1.0 - 0.01 * i as f64));
        }
        if i + 1 < n {
            e.push((o + i, o + i + 1, -0.5 + seed * 0.1));
        }
    }
}

#[test]
fn one_block_is_ilu0_bit_for_bit() {
    let a = convection_diffusion(40);
    let n = a.rows();
    let r: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
    let plain = Ilu0::new(&a).unwrap();
    let block = BlockIlu0::new(&a, 1).unwrap();
    assert_eq!(block.blocks(), 1);
    let (mut z1, mut z2) = (vec![0.0; n], vec![0.0; n]);
    plain.apply(&r, &mut z1).unwrap();
    block.apply(&r, &mut z2).unwrap();
    assert!(z1.iter().zip(&z2).all(|(u, v)| u.to_bits() == v.to_bits()));
}

#[test]
fn on_a_block_diagonal_matrix_it_is_the_exact_inverse() {
    // Two uncoupled tridiagonal systems of 60 and 60 rows: ILU(0) of a tridiagonal matrix is its
    // exact LU, so with the two blocks found the preconditioner is A^-1 and BiCGStab converges
    // in one iteration. The search visits the first chain whole (60 rows, the first range),
    // then the second, and no row has weight in the other block, so nothing moves.
    let mut e = Vec::new();
    tridiagonal(0, 60, 0.0, &mut e);
    tridiagonal(60, 60, 0.7, &mut e);
    let a = csr(120, &e);
    let m = BlockIlu0::new(&a, 2).unwrap();
    assert_eq!(m.block_rows(0), (0..60).collect::<Vec<_>>());
    assert_eq!(m.block_rows(1), (60..120).collect::<Vec<_>>());
    let r: Vec<f64> = (0..120).map(|i| (i as f64 * 0.37).sin()).collect();
    let mut z = vec![0.0; 120];
    m.apply(&r, &mut z).unwrap();
    let az = mul(&a, &z);
    let err = norm(&az.iter().zip(&r).map(|(u, v)| u - v).collect::<Vec<_>>());
    // Round-off of two Thomas-like eliminations of 60 rows each, coefficients of order 1.
    assert!(err <= 1e-12 * norm(&r), "|A M^-1 r - r| = {err:e}");
    let mut s = BiCgStab::new(Preconditioner::Ilu0);
    s.ilu_blocks = 2;
    let mut x = vec![0.0; 120];
    assert_eq!(s.solve(&a, &r, &mut x).unwrap().iterations, 1);
}

#[test]
fn rows_at_the_end_join_the_block_they_couple_to() {
    // The PPE's layout: fluid rows ordered by cell (here a 30 x 30 grid, node (i, j) in row
    // 30 i + j), then wall dummies (here one per node (0, j) of the bottom grid row,
    // `p_d - p_j = 0`, appended at the end like a floor's dummies). The search starts at row 0,
    // node (0, 0); the row it reaches last is (29, 29), and the search from there visits the
    // grid by Manhattan distance 58 - i - j from that corner. No grid row has a dummy column, so
    // the search does not reach the dummies: they come last, each row its own search.
    // Levels 0-29 hold 1 + 2 + ... + 30 = 465 = 930 / 2 rows, so the first range is the grid's
    // upper right triangle i + j >= 29, the second the rest and every dummy. Then only a row
    // with no neighbour in its own block moves: every grid node keeps one (the boundary nodes
    // (0, 28), (0, 29), (28, 0), (29, 0) included), and of the dummies only dummy 29, whose
    // node (0, 29) lies in the first block, moves there. So the blocks are exactly: the
    // triangle and dummy 29 (466 rows), the rest (464).
    let m = 30;
    let grid = convection_diffusion(m);
    let mut e: Vec<(usize, usize, f64)> = Vec::new();
    for (v, (i, j)) in grid.iter() {
        e.push((i as usize, j as usize, *v));
    }
    let n = m * m + m;
    for k in 0..m {
        e.push((m * m + k, m * m + k, 1.0));
        e.push((m * m + k, k, -1.0));
    }
    let a = csr(n, &e);
    let pre = BlockIlu0::new(&a, 2).unwrap();
    let mut expected: Vec<usize> = (0..m * m).filter(|r| r / m + r % m >= 29).collect();
    expected.push(m * m + 29);
    let first = pre.block_rows(0);
    assert_eq!(first, expected);
    let second = pre.block_rows(1);
    assert_eq!(second.len(), n - expected.len());
    assert!(second.iter().all(|r| !expected.contains(r)));
    // And the solve converges with the blocks to the tolerance, on the true residual.
    let b: Vec<f64> = (0..n).map(|i| ((i * 13) % 17) as f64 - 8.0).collect();
    let mut s = BiCgStab::new(Preconditioner::Ilu0);
    s.ilu_blocks = 2;
    let mut x = vec![0.0; n];
    s.solve(&a, &b, &mut x).unwrap();
    let res: Vec<f64> = mul(&a, &x).iter().zip(&b).map(|(u, v)| v - u).collect();
    assert!(norm(&res) <= 1e-8 * norm(&b));
}

#[test]
fn blocks_beat_jacobi_and_do_not_depend_on_the_thread_count() {
    // 10 000 rows, above the parallel thresholds. Every block preconditioner keeps all of
    // ILU(0)'s couplings inside a block and drops only those across the (few) block
    // boundaries, so it must do better than point Jacobi, which keeps none of them (176
    // iterations here against 51 for ILU(0); Krylov iterations are not monotone in what a
    // preconditioner keeps, so no bound against ILU(0) follows); and its result is the same
    // bit for bit on any number of threads.
    let m = 100;
    let a = convection_diffusion(m);
    let b: Vec<f64> = (0..m * m).map(|i| ((i * 13) % 17) as f64 - 8.0).collect();
    let iterations = |pc, blocks| {
        let mut s = BiCgStab::new(pc).with_max_iterations(5000);
        s.ilu_blocks = blocks;
        let mut x = vec![0.0; m * m];
        let info = s.solve(&a, &b, &mut x).unwrap();
        (info.iterations, x)
    };
    let (jacobi, _) = iterations(Preconditioner::Jacobi, 1);
    let (ilu, _) = iterations(Preconditioner::Ilu0, 1);
    for blocks in [2, 4, 16] {
        let (it, x) = iterations(Preconditioner::Ilu0, blocks);
        eprintln!("{blocks} blocks: {it} iterations (ILU(0) {ilu}, Jacobi {jacobi})");
        assert!(it < jacobi, "{blocks} blocks: {it}");
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (it_t, x_t) = pool.install(|| iterations(Preconditioner::Ilu0, blocks));
            assert_eq!(it, it_t);
            assert!(x.iter().zip(&x_t).all(|(u, v)| u.to_bits() == v.to_bits()));
        }
    }
}

#[test]
fn a_zero_pivot_names_the_block_and_its_rows() {
    // Rows 0-1 are well posed; rows 2-3 are [[1, 1], [1, 1]], whose second pivot is 1 - 1 = 0.
    let a = csr(
        4,
        &[
            (0, 0, 2.0),
            (0, 1, -1.0),
            (1, 0, -1.0),
            (1, 1, 2.0),
            (2, 2, 1.0),
            (2, 3, 1.0),
            (3, 2, 1.0),
            (3, 3, 1.0),
        ],
    );
    match BlockIlu0::new(&a, 2) {
        Err(SolveError::Preconditioner(msg)) => {
            assert!(
                msg.contains("block 1 of 2") && msg.contains("rows 2..=3"),
                "{msg}"
            )
        }
        other => panic!("unexpected {other:?}"),
    }
    let mut f = BlockIlu0::new(&csr(1, &[(0, 0, 1.0)]), 1).unwrap();
    assert!(f.factor(&a, 2).is_err());
    assert!(f.is_empty(), "a failed factorisation leaves it empty");
    // More blocks than rows: one row per block, each its own exact inverse.
    let d = csr(3, &[(0, 0, 2.0), (1, 1, 4.0), (2, 2, 8.0)]);
    let f = BlockIlu0::new(&d, 10).unwrap();
    assert_eq!(f.blocks(), 3);
    let mut z = vec![0.0; 3];
    f.apply(&[2.0, 2.0, 2.0], &mut z).unwrap();
    assert_eq!(z, vec![1.0, 0.5, 0.25]);
    assert!(matches!(
        f.apply(&[1.0], &mut z),
        Err(SolveError::Dimension(_))
    ));
}

#[test]
fn the_dam_break_with_blocks_matches_ilu0() {
    // As tests/amg.rs does for AMG: both runs solve every PPE to a relative residual of 1e-8, so
    // over the first 100 steps of the dam break at dx = 20 mm they may differ by the solver's
    // tolerance, not by the physics: 1e-4 rho g H in pressure and 1e-6 m in position. A block
    // partition that lost rows or mixed up their order would show differences of order rho g H.
    use mdbc_isph::geometry::presets;
    use mdbc_isph::{Parameters, Solver};
    let run = |blocks| {
        let params = Parameters {
            dx: 0.02,
            ppe_ilu_blocks: blocks,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::lobovsky_tank()).unwrap();
        let mut iterations = 0;
        for _ in 0..100 {
            iterations += s.step().unwrap().ppe_iterations;
        }
        (s, iterations)
    };
    let (one, one_it) = run(1);
    let (four, four_it) = run(4);
    let (p1, p4) = (one.particles(), four.particles());
    let rho_g_h = 1000.0 * 9.81 * 0.3;
    let dp = p1
        .pressure
        .iter()
        .zip(&p4.pressure)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dr = p1
        .position
        .iter()
        .zip(&p4.position)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    eprintln!(
        "dam break, 100 steps: max |dp| = {:.2e} rho g H, max |dr| = {dr:.2e} m; PPE iterations \
         1 block {one_it}, 4 blocks {four_it}",
        dp / rho_g_h
    );
    assert!((one.time() - four.time()).abs() < 1e-12);
    assert!(dp <= 1e-4 * rho_g_h, "{dp}");
    assert!(dr <= 1e-6, "{dr}");
    // Zero blocks is refused with the parameter's name.
    let bad = Parameters {
        ppe_ilu_blocks: 0,
        ..Parameters::default()
    };
    let err = Solver::new(bad, &presets::lobovsky_tank())
        .err()
        .expect("refused");
    assert!(err.to_string().contains("ppe_ilu_blocks"), "{err}");
}
