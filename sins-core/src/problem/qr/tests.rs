use super::*;
use crate::term::Term;
use crate::{GramAccumulator, LinearProblem};
use faer::linalg::solvers::SolveLstsq;
use ndarray::Array2;

/// Every monomial of degree ≤ `degree` in `n_inputs` inputs (the constant first).
fn monomials(n_inputs: usize, degree: u32) -> Features {
    fn extend(prefix: &mut Vec<u32>, left: usize, budget: u32, out: &mut Vec<Vec<u32>>) {
        if left == 0 {
            out.push(prefix.clone());
            return;
        }
        for p in 0..=budget {
            prefix.push(p);
            extend(prefix, left - 1, budget - p, out);
            prefix.pop();
        }
    }
    let mut powers = Vec::new();
    extend(&mut Vec::new(), n_inputs, degree, &mut powers);
    powers.sort_by_key(|p| (p.iter().sum::<u32>(), std::cmp::Reverse(p.clone())));
    let terms = powers
        .into_iter()
        .map(|p| {
            let factors: Vec<(usize, u32)> =
                p.into_iter().enumerate().filter(|&(_, e)| e > 0).collect();
            if factors.is_empty() {
                Term::Constant
            } else {
                Term::Monomial { factors }
            }
        })
        .collect();
    Features::new(terms, n_inputs).unwrap()
}

/// Positions 500 ± 100 mm and an angle of ±40°, a degree-4 library (35 terms), and two
/// targets of a planted model with 2e-3 noise: the equilibrated Gram's condition number is
/// ~10¹¹, Ψ's own ~3·10⁵.
fn ill_conditioned() -> (Features, Array2<f64>, Array2<f64>, Array2<f64>) {
    let m = 7001;
    let x = Array2::from_shape_fn((m, 3), |(i, j)| {
        let t = i as f64;
        [
            500.0 + 100.0 * (t / 97.0).sin(),
            500.0 + 100.0 * (t / 31.0 + 1.0).cos(),
            40.0 * (t / 13.0).sin(),
        ][j]
    });
    let f = monomials(3, 4);
    let psi = f.eval(x.view()).unwrap();
    let n = f.n_terms();
    let phi = Array2::from_shape_fn((n, 2), |(j, t)| {
        let scale = psi.column(j).iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        (1 + (j * 7 + t * 3) % 5) as f64 / scale * [1.0, -2.0][t]
    });
    let noise = Array2::from_shape_fn((m, 2), |(i, t)| ((i * 37 + t * 11) % 19) as f64 * 1e-4);
    let y = psi.dot(&phi) + noise;
    (f, x, psi, y)
}

/// Least squares on all terms from an R of `[Ψ | Y]` by back substitution.
fn solve_from_r(r: MatRef<'_, f64>, n: usize, t: usize) -> Vec<f64> {
    let mut phi = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| r[(i, j)] * phi[j]).sum();
        phi[i] = (r[(i, n + t)] - s) / r[(i, i)];
    }
    phi
}

/// Pushes `x` and `y` in the row blocks `cuts` marks into separate accumulators and merges
/// them in `order`.
fn accumulate(
    f: &Features,
    x: &Array2<f64>,
    y: &Array2<f64>,
    cuts: &[usize],
    order: &[usize],
) -> QrFactor {
    let parts: Vec<QrAccumulator> = cuts
        .windows(2)
        .map(|w| {
            let mut acc = QrAccumulator::for_features(f, y.ncols());
            acc.push(f, x.slice(s![w[0]..w[1], ..]), y.slice(s![w[0]..w[1], ..]))
                .unwrap();
            acc
        })
        .collect();
    let mut acc = QrAccumulator::for_features(f, y.ncols());
    for &p in order {
        acc.merge(&parts[p]).unwrap();
    }
    acc.finish().unwrap()
}

#[test]
fn tsqr_solves_as_qr_on_the_materialised_design() {
    let (f, x, psi, y) = ill_conditioned();
    let (m, n) = (psi.nrows(), f.n_terms());
    // The Gram squares κ(Ψ) (~3·10⁵ equilibrated): its reciprocal condition, ~10⁻¹¹, is
    // far below the solvers' 10⁻⁸ tolerance, where Cholesky keeps ~5 digits and QR ~10.
    let full = Mat::from_fn(
        m,
        n + 2,
        |i, j| {
            if j < n { psi[(i, j)] } else { y[(i, j - n)] }
        },
    );
    let norms: Vec<f64> = (0..n).map(|j| full.col(j).norm_l2()).collect();
    let scaled = Mat::from_fn(m, n, |i, j| full[(i, j)] / norms[j]);
    let sv = scaled.singular_values().unwrap();
    let kappa = sv[0] / sv[n - 1];
    assert!(kappa * kappa > 1e10, "κ(Ψ) {kappa:e}");
    let reference_r = full.qr().R().to_owned();
    let a = full.as_ref().subcols(0, n);
    let chunkings: [(&[usize], &[usize]); 4] = [
        (&[0, m], &[0]),
        (&[0, 1000, 4500, m], &[0, 1, 2]),
        (&[0, 1000, 4500, m], &[2, 0, 1]),
        (&[0, 17, 5000, 6999, m], &[3, 1, 0, 2]),
    ];
    for (cuts, order) in chunkings {
        let qr = accumulate(&f, &x, &y, cuts, order);
        let r = qr.r_factor();
        for i in 0..n + 2 {
            let (got, want) = (r[(i, i)], reference_r[(i, i)].abs());
            assert!(got >= 0.0);
            assert!(
                (got - want).abs() <= 1e-10 * want,
                "{cuts:?} {order:?}: |R_{i}{i}| {got:e} vs {want:e}"
            );
        }
        for t in 0..2 {
            let b = Mat::from_fn(m, 1, |i, _| y[(i, t)]);
            let want = a.qr().solve_lstsq(b);
            let got = solve_from_r(r, n, t);
            // Normwise in the equilibrated space (each φ_j times ‖ψ_j‖): the digits a
            // backward-stable solve keeps at κ(Ψ) ≈ 3·10⁵.
            let size = (0..n).fold(0.0_f64, |a, j| a.max((want[(j, 0)] * norms[j]).abs()));
            for j in 0..n {
                assert!(
                    (got[j] - want[(j, 0)]).abs() * norms[j] <= 1e-10 * size,
                    "{cuts:?} {order:?} target {t} φ_{j}: {} vs {}",
                    got[j],
                    want[(j, 0)]
                );
            }
        }
    }
}

#[test]
fn merged_factor_equals_one_push() {
    let (f, x, _, y) = ill_conditioned();
    let m = x.nrows();
    let once = accumulate(&f, &x, &y, &[0, m], &[0]);
    let n = f.n_terms() + 2;
    for (cuts, order) in [
        (&[0, 3000, m][..], &[1, 0][..]),
        (&[0, 5, 2048, 4097, m], &[2, 3, 0, 1]),
    ] {
        let merged = accumulate(&f, &x, &y, cuts, order);
        let (a, b) = (merged.r_factor(), once.r_factor());
        for j in 0..n {
            // Relative to the column's norm (‖R[:, j]‖ = ‖[Ψ | Y][:, j]‖).
            let norm = b.col(j).norm_l2();
            for i in 0..n {
                assert!(
                    (a[(i, j)] - b[(i, j)]).abs() <= 1e-12 * norm,
                    "R {i},{j}: {} vs {}",
                    a[(i, j)],
                    b[(i, j)]
                );
            }
        }
    }
}

#[test]
fn normal_equations_from_r_equal_the_gram_accumulators() {
    let (f, x, _, y) = ill_conditioned();
    let qr = accumulate(&f, &x, &y, &[0, 2500, x.nrows()], &[0, 1]);
    let mut gram = GramAccumulator::for_features(&f, 2).unwrap();
    gram.push(&f, x.view(), y.view()).unwrap();
    let (a, b) = (qr.normal(), &gram.finish().unwrap());
    let n = f.n_terms();
    assert_eq!(a.n_rows(), b.n_rows());
    let close = |p: f64, q: f64, scale: f64| (p - q).abs() <= 1e-9 * scale;
    for i in 0..n {
        assert!(close(a.means()[i], b.means()[i], b.means()[i].abs()));
        for j in 0..n {
            let raw = (b.gram()[(i, i)] * b.gram()[(j, j)]).sqrt();
            assert!(close(a.gram()[(i, j)], b.gram()[(i, j)], raw), "G {i},{j}");
            let spread = (b.centered_gram()[(i, i)] * b.centered_gram()[(j, j)]).sqrt();
            assert!(
                close(a.centered_gram()[(i, j)], b.centered_gram()[(i, j)], spread),
                "M {i},{j}: {} vs {}",
                a.centered_gram()[(i, j)],
                b.centered_gram()[(i, j)]
            );
        }
        for t in 0..2 {
            let raw = (b.gram()[(i, i)] * b.yty()[t]).sqrt();
            assert!(close(a.xty()[(i, t)], b.xty()[(i, t)], raw));
        }
    }
    assert!((0..n).all(|j| a.centered_gram()[(0, j)] == 0.0));
    for t in 0..2 {
        assert!(close(
            a.centered_yty()[t],
            b.centered_yty()[t],
            b.centered_yty()[t]
        ));
        assert!(close(a.target_means()[t], b.target_means()[t], 1.0));
    }
    // The residual norms are those of the reference least-squares fit on every term.
    let psi = f.eval(x.view()).unwrap();
    for (t, got) in qr.residual_norms().into_iter().enumerate() {
        let phi = solve_from_r(qr.r_factor(), n, t);
        let fitted = psi.dot(&ndarray::Array1::from(phi));
        let want = (&y.column(t) - &fitted).mapv(|v| v * v).sum().sqrt();
        assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
    }
}

#[test]
fn a_library_without_a_leading_constant_gets_its_factor_in_term_order() {
    // Terms x, 1, x² (constant second) and x, x² (none): RᵀR is [Ψ | Y]ᵀ[Ψ | Y] either way.
    let x = Array2::from_shape_fn((50, 1), |(i, _)| 10.0 + (i as f64 / 3.0).sin());
    let y = x.mapv(|v| 2.0 - v + 0.5 * v * v + 0.01 * (v * 9.0).cos());
    let square = Term::Monomial {
        factors: vec![(0, 2)],
    };
    for terms in [
        vec![Term::linear(0), Term::Constant, square.clone()],
        vec![Term::linear(0), square.clone()],
    ] {
        let f = Features::new(terms, 1).unwrap();
        let qr = accumulate(&f, &x, &y, &[0, 20, 50], &[1, 0]);
        let psi = f.eval(x.view()).unwrap();
        let full = ndarray::concatenate(ndarray::Axis(1), &[psi.view(), y.view()]).unwrap();
        let gram = full.t().dot(&full);
        let r = qr.r_factor();
        let w = f.n_terms() + 1;
        assert_eq!((r.nrows(), r.ncols()), (w, w));
        let rtr = r.transpose() * r;
        for i in 0..w {
            assert!(r[(i, i)] >= 0.0);
            for j in 0..w {
                let scale = (gram[(i, i)] * gram[(j, j)]).sqrt();
                assert!((rtr[(i, j)] - gram[(i, j)]).abs() <= 1e-12 * scale);
            }
        }
        assert!(LinearProblem::from_qr(qr).is_ok());
    }
}

#[test]
fn shapes_are_checked() {
    let f = monomials(2, 1);
    let x = Array2::<f64>::zeros((4, 2));
    let mut acc = QrAccumulator::for_features(&f, 1);
    assert!(acc.finish().is_err());
    assert!(
        acc.push(&f, x.view(), Array2::zeros((3, 1)).view())
            .is_err()
    );
    assert!(
        acc.push(&f, x.view(), Array2::zeros((4, 2)).view())
            .is_err()
    );
    assert!(
        acc.push(&monomials(2, 2), x.view(), Array2::zeros((4, 1)).view())
            .is_err()
    );
    assert!(
        acc.push_design(Array2::zeros((4, 3)).view(), Array2::zeros((4, 1)).view())
            .is_err()
    );
    assert!(acc.merge(&QrAccumulator::new(3, 1, None).unwrap()).is_err());
    assert!(QrAccumulator::new(3, 1, Some(3)).is_err());
    // Zero rows change nothing; the design path takes a constant column of ones only.
    acc.push(&f, x.slice(s![..0, ..]), Array2::zeros((0, 1)).view())
        .unwrap();
    assert_eq!(acc.n_rows(), 0);
    let psi = ndarray::array![[1.0, 2.0, 3.0], [1.0, 0.0, 1.0]];
    acc.push_design(psi.view(), ndarray::array![[1.0], [2.0]].view())
        .unwrap();
    assert_eq!(acc.finish().unwrap().n_rows(), 2);
    let bad = ndarray::array![[1.0, 2.0, 3.0], [0.5, 0.0, 1.0]];
    assert!(
        acc.push_design(bad.view(), ndarray::array![[1.0], [2.0]].view())
            .is_err()
    );
}
