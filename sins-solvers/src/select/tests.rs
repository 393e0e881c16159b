use super::*;

#[test]
fn expanding_sums_equal_sums_from_row_zero() {
    // Offset, drifting positions, as a pose log's: the shift argument must survive extension.
    let m = 3000;
    let x = ndarray::Array2::from_shape_fn((m, 3), |(i, j)| {
        1000.0 * (j + 1) as f64 + 0.01 * i as f64 + 5.0 * ((i * (j + 3)) as f64 * 0.37).sin()
    });
    let y = ndarray::Array2::from_shape_fn((m, 2), |(i, t)| x[(i, t)] + (i as f64 * 0.11).cos());
    let names = |p: &str, n: usize| (0..n).map(|j| format!("{p}{j}")).collect();
    let data = Dataset::new(x, y, names("x", 3), names("y", 2)).unwrap();
    let features = Features::from_library(&sins_library::Polynomial::new(2).unwrap(), 3).unwrap();
    let folds = split::rolling_origin(m, 5, 7).unwrap();
    let unwrapped: Vec<_> = folds
        .iter()
        .map(|(t, _)| unwrap_angles(&data, t.clone()).unwrap())
        .collect();
    let all = unwrap_angles(&data, 0..m).unwrap();
    for stable in [false, true] {
        let mut sums = ExpandingSums::new(&features, &data, &unwrapped, &all, m, stable).unwrap();
        assert!(sums.shared.is_some());
        for end in folds.iter().map(|(t, _)| t.end).chain([m]) {
            let (x, y) = rows(&data, 0..end);
            let extended = sums.problem(&features, x, y).unwrap();
            let fresh = LinearProblem::new(&features, x, y).unwrap();
            assert_eq!(extended.is_stable(), stable);
            let (a, b) = (extended.normal(), fresh.normal());
            assert_eq!(a.n_rows(), end);
            for i in 0..a.n_terms() {
                for j in 0..a.n_terms() {
                    let scale = (b.centered_gram()[(i, i)] * b.centered_gram()[(j, j)])
                        .sqrt()
                        .max(1.0);
                    let d = (a.centered_gram()[(i, j)] - b.centered_gram()[(i, j)]).abs();
                    assert!(
                        d <= 1e-12 * scale,
                        "rows {end}, ({i}, {j}): {d:e} of {scale:e}"
                    );
                    let raw = (a.gram()[(i, j)] - b.gram()[(i, j)]).abs();
                    assert!(raw <= 1e-12 * b.gram()[(i, j)].abs().max(1.0));
                }
            }
            // The extended R factor is the fresh one (from the data, row 0 on) to rounding.
            let (ra, rb) = (extended.r_factor().unwrap(), fresh.r_factor().unwrap());
            for j in 0..ra.ncols() {
                let norm = rb.col(j).norm_l2();
                for i in 0..ra.nrows() {
                    assert!((ra[(i, j)] - rb[(i, j)]).abs() <= 1e-12 * norm, "R {i},{j}");
                }
            }
        }
    }
}

fn cv(mae: Vec<Vec<Vec<f64>>>, nonzeros: Vec<Vec<Vec<usize>>>) -> CvPath {
    CvPath {
        parameter: "alpha".into(),
        solver: "lasso".into(),
        targets: vec!["y".into()],
        grid: vec![1.0, 0.1, 0.01],
        folds: vec![(0..1, 1..2), (0..2, 2..3)],
        mae,
        nonzeros,
        diagnostics: Vec::new(),
        residual: false,
        uncorrected_mae: None,
    }
}

#[test]
fn min_and_one_standard_error_rules() {
    // Mean MAE 2.0, 1.05, 1.0 with SEs 0, 0.05, 0.1; nonzeros 1, 3, 6.
    let c = cv(
        vec![
            vec![vec![2.0], vec![1.0], vec![0.9]],
            vec![vec![2.0], vec![1.1], vec![1.1]],
        ],
        vec![vec![vec![1], vec![3], vec![6]]; 2],
    );
    assert!((c.standard_error(2, 0) - 0.1).abs() < 1e-12);
    assert_eq!(select(&c, Rule::Min)[0].index, 2);
    // Within 1.0 + 0.1: points 1 and 2; the sparser is point 1.
    let one_se = &select(&c, Rule::OneStandardError)[0];
    assert_eq!((one_se.index, one_se.value), (1, 0.1));
    assert_eq!(one_se.pareto, vec![0, 1, 2]);
}

#[test]
fn pareto_front_drops_dominated_points() {
    let nnz = [1.0, 2.0, 2.0, 3.0, 4.0];
    let err = [5.0, 3.0, 4.0, 3.0, 1.0];
    assert_eq!(pareto_front(&nnz, &err), vec![0, 1, 4]);
}
