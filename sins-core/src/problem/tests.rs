use super::gram::BLOCK_ROWS;
use super::*;
use crate::term::Term;
use ndarray::Array2;

fn features() -> Features {
    Features::new(
        vec![
            Term::Constant,
            Term::linear(0),
            Term::linear(1),
            Term::Monomial {
                factors: vec![(0, 1), (1, 2)],
            },
        ],
        2,
    )
    .unwrap()
}

#[test]
fn blocked_pass_equals_dense_products() {
    // 1300 rows: two full blocks and a partial one.
    let m = 1300;
    let x = Array2::from_shape_fn((m, 2), |(i, j)| ((i * 7 + j * 13) % 17) as f64 / 5.0 - 1.0);
    let y = Array2::from_shape_fn((m, 2), |(i, j)| ((i * 3 + j) % 11) as f64 - 4.0);
    let f = features();
    let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let psi = f.eval(x.view()).unwrap();
    let g = psi.t().dot(&psi);
    let b = psi.t().dot(&y);
    for i in 0..4 {
        for j in 0..4 {
            assert!((ne.gram()[(i, j)] - g[(i, j)]).abs() <= 1e-9 * g[(i, j)].abs().max(1.0));
        }
        for t in 0..2 {
            assert!((ne.xty()[(i, t)] - b[(i, t)]).abs() <= 1e-9 * b[(i, t)].abs().max(1.0));
        }
    }
    let dense = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    for i in 0..4 {
        for j in 0..4 {
            let (a, b) = (dense.gram()[(i, j)], ne.gram()[(i, j)]);
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0));
        }
    }
    let coef = [0.5, -1.0, 2.0, 0.25];
    let r = &y.column(1) - &psi.dot(&ndarray::arr1(&coef));
    assert!((ne.rss(1, &coef) - r.dot(&r)).abs() < 1e-7 * r.dot(&r));
}

#[test]
fn accumulated_sums_equal_the_materialised_design_on_offset_data() {
    // Positions near 1000 mm and angles near 0, a cubic library: the blocked pass and the
    // products of the materialised Ψ must agree to rounding.
    let m = 2500;
    let x = Array2::from_shape_fn((m, 3), |(i, j)| {
        let t = i as f64;
        [
            1000.0 + 300.0 * (t / 97.0).sin(),
            -200.0 + 50.0 * (t / 31.0).cos(),
            5.0 * (t / 13.0).sin(),
        ][j]
    });
    let y = Array2::from_shape_fn((m, 2), |(i, t)| x[(i, t)] * 1.01 + (i % 7) as f64);
    // Every monomial of degree ≤ 3 in 3 inputs (20 terms).
    let mut terms = Vec::new();
    for a in 0..=3u32 {
        for b in 0..=3 - a {
            for c in 0..=3 - a - b {
                let factors: Vec<(usize, u32)> = [(0, a), (1, b), (2, c)]
                    .into_iter()
                    .filter(|&(_, p)| p > 0)
                    .collect();
                terms.push(if factors.is_empty() {
                    Term::Constant
                } else {
                    Term::Monomial { factors }
                });
            }
        }
    }
    assert_eq!(terms.len(), 20);
    let f = Features::new(terms, 3).unwrap();
    let fast = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let psi = f.eval(x.view()).unwrap();
    let reference = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
    let n = f.n_terms();
    for i in 0..n {
        for j in 0..n {
            assert!(
                close(fast.gram()[(i, j)], reference.gram()[(i, j)]),
                "gram {i},{j}"
            );
        }
        for t in 0..2 {
            assert!(
                close(fast.xty()[(i, t)], reference.xty()[(i, t)]),
                "xty {i},{t}"
            );
        }
    }
    for t in 0..2 {
        assert!(close(fast.yty()[t], reference.yty()[t]));
    }
    assert_eq!(fast.n_rows(), m);
    // A strided (row-major) input gives the same sums.
    let xr = x.as_standard_layout().to_owned();
    let again = NormalEquations::accumulate(&f, xr.view(), y.view()).unwrap();
    assert_eq!(again.gram(), fast.gram());
}

/// x near 1000 with a spread of 0.01 (and a second input near −200): a degree ≤ 3 library
/// whose raw second moments are ~10¹⁰ times the spread's.
fn offset_cubic() -> (Features, Array2<f64>, Array2<f64>) {
    let m = 3000;
    let x = Array2::from_shape_fn((m, 2), |(i, j)| {
        let t = i as f64;
        [
            1000.0 + 0.01 * (t / 37.0).sin(),
            -200.0 + 3.0 * (t / 11.0).cos(),
        ][j]
    });
    let y = Array2::from_shape_fn((m, 2), |(i, t)| 5.0 * x[(i, t)] + (i % 7) as f64 * 1e-3);
    let mut terms = vec![Term::Constant];
    for (a, b) in [(1, 0), (0, 1), (2, 0), (1, 1), (3, 0), (1, 2)] {
        let factors: Vec<(usize, u32)> = [(0, a), (1, b)]
            .into_iter()
            .filter(|&(_, p)| p > 0)
            .collect();
        terms.push(Term::Monomial { factors });
    }
    (Features::new(terms, 2).unwrap(), x, y)
}

#[test]
fn centered_moments_equal_a_two_pass_reference() {
    // Reference: the materialised Ψ, its column means, then Σ(ψ − ψ̄)(ψ − ψ̄) directly.
    let (f, x, y) = offset_cubic();
    let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let psi = f.eval(x.view()).unwrap();
    let m = psi.nrows() as f64;
    let centre = |a: &Array2<f64>| {
        let mean = a.mean_axis(ndarray::Axis(0)).unwrap();
        (a - &mean, mean)
    };
    let (pc, pmean) = centre(&psi);
    let (yc, ymean) = centre(&y);
    let (cg, cb) = (pc.t().dot(&pc), pc.t().dot(&yc));
    let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale;
    let n = f.n_terms();
    let mut naive_worst = 0.0_f64;
    for i in 0..n {
        assert!(rel(ne.means()[i], pmean[i], pmean[i].abs().max(1.0)) < 1e-14);
        for j in 0..n {
            // Relative to √(M_ii M_jj), the scale of the covariance itself.
            let scale = (cg[(i, i)] * cg[(j, j)]).sqrt().max(1e-300);
            assert!(
                rel(ne.centered_gram()[(i, j)], cg[(i, j)], scale) < 1e-10,
                "centred gram {i},{j}: {} vs {}",
                ne.centered_gram()[(i, j)],
                cg[(i, j)]
            );
            let naive = ne.gram()[(i, j)] - m * pmean[i] * pmean[j];
            if i > 0 && j > 0 {
                naive_worst = naive_worst.max(rel(naive, cg[(i, j)], scale));
            }
        }
        for t in 0..2 {
            let scale = (cg[(i, i)] * (yc.column(t).dot(&yc.column(t))))
                .sqrt()
                .max(1e-300);
            assert!(rel(ne.centered_xty()[(i, t)], cb[(i, t)], scale) < 1e-10);
        }
    }
    // The constant's centred row is exactly zero, and the raw sums are recovered from the
    // centred ones.
    assert!((0..n).all(|j| ne.centered_gram()[(0, j)] == 0.0));
    assert_eq!(ne.gram()[(0, 0)], m);
    let raw = psi.t().dot(&psi);
    for i in 0..n {
        for j in 0..n {
            assert!(rel(ne.gram()[(i, j)], raw[(i, j)], raw[(i, j)].abs()) < 1e-13);
        }
    }
    for t in 0..2 {
        assert!(rel(ne.target_means()[t], ymean[t], ymean[t].abs()) < 1e-14);
        let v = yc.column(t).dot(&yc.column(t));
        assert!(rel(ne.centered_yty()[t], v, v) < 1e-10);
    }
    // Centred to about ε·|μ|/σ = 2e-11 above; subtracting raw moments (ε·μ²/σ²) loses
    // five more digits.
    assert!(naive_worst > 1e-7, "naive subtraction error {naive_worst}");
}

#[test]
fn centered_moments_survive_a_first_block_unlike_the_rest() {
    // The first 512 rows (the shift's block) sit 100 below the others, so the shift is far
    // from the mean: (δ/σ)² ≈ 4.9, near its bound m/b ≈ 5.9. The cancellation in
    // M = Σ(ψ − s)² − m·δ² costs at most that many rounding units: the centred moments
    // still match the two-pass reference.
    let m = 3000;
    let x = Array2::from_shape_fn((m, 1), |(i, _)| {
        let wiggle = 0.01 * (i as f64 / 7.0).sin();
        if i < BLOCK_ROWS {
            1000.0 + wiggle
        } else {
            1100.0 + wiggle
        }
    });
    let y = x.mapv(|v| 2.0 * v);
    let f = Features::new(vec![Term::Constant, Term::linear(0)], 1).unwrap();
    let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let mean = x.mean().unwrap();
    let var: f64 = x.iter().map(|v| (v - mean).powi(2)).sum();
    assert!((ne.means()[1] - mean).abs() <= 1e-13 * mean);
    assert!((ne.centered_gram()[(1, 1)] - var).abs() <= 1e-12 * var);
    assert!((ne.centered_xty()[(1, 0)] - 2.0 * var).abs() <= 1e-12 * var);
    assert!((ne.centered_yty()[0] - 4.0 * var).abs() <= 1e-12 * var);
}

#[test]
fn r_factor_equals_qr_of_the_materialised_design() {
    // 9000 rows: the TSQR takes three chunks. Compare with faer's QR of [Ψ | Y], rows
    // normalised to a positive diagonal (R is unique up to the signs of its rows).
    let (f, _, _) = offset_cubic();
    let x = Array2::from_shape_fn((9000, 2), |(i, j)| {
        let t = i as f64;
        [
            1000.0 + 300.0 * (t / 37.0).sin(),
            -200.0 + 50.0 * (t / 11.0).cos(),
        ][j]
    });
    let y = Array2::from_shape_fn((9000, 2), |(i, t)| 5.0 * x[(i, t)] + (i % 7) as f64);
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let r = p.r_factor().unwrap().to_owned();
    let psi = f.eval(x.view()).unwrap();
    let (n, k) = (f.n_terms(), 2);
    let full = Mat::from_fn(x.nrows(), n + k, |i, j| {
        if j < n { psi[(i, j)] } else { y[(i, j - n)] }
    });
    let reference = full.qr().R().to_owned();
    let positive = |r: &Mat<f64>| Mat::from_fn(n + k, n + k, |i, j| r[(i, j)] * r[(i, i)].signum());
    let (a, b) = (positive(&r), positive(&reference));
    for j in 0..n + k {
        // Column j of R has the norm of column j of [Ψ | Y]: errors relative to it.
        let norm: f64 = (0..=j).map(|i| b[(i, j)] * b[(i, j)]).sum::<f64>().sqrt();
        for i in 0..n + k {
            assert!(
                (a[(i, j)] - b[(i, j)]).abs() <= 1e-9 * norm,
                "R {i},{j}: {} vs {}",
                a[(i, j)],
                b[(i, j)]
            );
            if i > j {
                assert_eq!(a[(i, j)], 0.0);
            }
        }
    }
    // Computed once: the second call returns the same matrix.
    assert_eq!(p.r_factor().unwrap(), r.as_ref());
    let ne = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    assert!(
        LinearProblem::from_normal(ne, vec![false; n])
            .unwrap()
            .r_factor()
            .is_none()
    );
}

#[test]
fn r_factor_with_fewer_rows_than_columns() {
    // 2 rows, 4 terms and 1 target: RᵀR still equals [Ψ | Y]ᵀ[Ψ | Y].
    let f = features();
    let x = ndarray::array![[1.0, 2.0], [3.0, -1.0]];
    let y = ndarray::array![[0.5], [2.0]];
    let p = LinearProblem::new(&f, x.view(), y.view()).unwrap();
    let r = p.r_factor().unwrap();
    let psi = f.eval(x.view()).unwrap();
    let full = ndarray::concatenate(ndarray::Axis(1), &[psi.view(), y.view()]).unwrap();
    let gram = full.t().dot(&full);
    let rtr = r.transpose() * r;
    for i in 0..5 {
        for j in 0..5 {
            assert!((rtr[(i, j)] - gram[(i, j)]).abs() <= 1e-12 * (1.0 + gram[(i, j)].abs()));
        }
    }
}

#[test]
fn shape_errors() {
    let f = features();
    let x = Array2::<f64>::zeros((3, 2));
    assert!(NormalEquations::accumulate(&f, x.view(), Array2::zeros((2, 1)).view()).is_err());
    assert!(
        NormalEquations::accumulate(
            &f,
            Array2::zeros((3, 3)).view(),
            Array2::zeros((3, 1)).view()
        )
        .is_err()
    );
    let ne = NormalEquations::accumulate(&f, x.view(), Array2::zeros((3, 1)).view()).unwrap();
    assert!(LinearProblem::from_normal(ne, vec![true]).is_err());
}
