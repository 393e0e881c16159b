use super::*;
use ndarray::array;
use sins_core::NormalEquations;

/// y0 = 3·c0 + 0.05·c1 (c2 unused), y1 = 0.5·c2; orthogonal columns, so least squares on
/// any support gives exactly these values.
fn problem() -> LinearProblem<'static> {
    let psi = array![
        [1.0, 1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, -1.0],
        [1.0, -1.0, -1.0]
    ];
    let phi = array![[3.0, 0.0], [0.05, 0.0], [0.0, 0.5]];
    let y = psi.dot(&phi);
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    LinearProblem::from_normal(ne, vec![true, false, false]).unwrap()
}

#[test]
fn thresholds_strictly_below_lambda() {
    let p = problem();
    let sol = Stlsq::new(0.1).unwrap().solve(&p).unwrap();
    assert_eq!(sol.support.column(0).to_vec(), [true, false, false]);
    assert_eq!(sol.support.column(1).to_vec(), [false, false, true]);
    assert!((sol.coefficients[(0, 0)] - 3.0).abs() < 1e-14);
    assert!((sol.coefficients[(2, 1)] - 0.5).abs() < 1e-14);
    // Solve, pass 1 (drops, refit), pass 2 (keeps): 2 passes.
    assert_eq!(sol.iterations, [2, 2]);
    assert_eq!(sol.converged, [true, true]);
    assert!(sol.diagnostics.is_empty());
    // A coefficient equal to λ survives: 0.5 at λ = 0.5 (computed exactly here).
    let sol = Stlsq::new(0.5).unwrap().solve(&p).unwrap();
    assert!(sol.support[(2, 1)]);
}

#[test]
fn all_eliminated_is_a_diagnostic_with_zeros() {
    let p = problem();
    let sol = Stlsq::new(10.0).unwrap().solve(&p).unwrap();
    assert!(sol.coefficients.iter().all(|&c| c == 0.0));
    assert!(sol.support.iter().all(|&s| !s));
    assert_eq!(
        sol.diagnostics,
        [
            Diagnostic::AllTermsEliminated {
                target: 0,
                normalized: false,
                ridge_alpha: 0.0
            },
            Diagnostic::AllTermsEliminated {
                target: 1,
                normalized: false,
                ridge_alpha: 0.0
            }
        ]
    );
    assert_eq!(sol.iterations, [1, 1]);
    assert_eq!(sol.nonzeros(), [0, 0]);
}

#[test]
fn per_target_thresholds_and_their_length() {
    let p = problem();
    let s = StlsqParams::new(0.0)
        .per_target_thresholds(vec![0.01, 1.0])
        .check()
        .unwrap();
    let sol = s.solve(&p).unwrap();
    assert_eq!(sol.nonzeros(), [2, 0]);
    let bad = StlsqParams::new(0.0)
        .per_target_thresholds(vec![0.1, 0.1, 0.1])
        .check()
        .unwrap();
    let err = bad.solve(&p).unwrap_err().to_string();
    assert!(
        err.contains("`threshold`") && err.contains("2 targets"),
        "{err}"
    );
    assert_eq!(s.config()["thresholds"], json!([0.01, 1.0]));
}

#[test]
fn not_converged_within_max_iter() {
    // Pass 1 drops term 0; the refit pushes term 1 below λ = 0.5, which pass 2 drops; the
    // refit on {2} is the fixed point ψ₂ᵀy/‖ψ₂‖² = −12/18.
    let psi = array![
        [0.0, -2.0, 2.0],
        [1.0, 2.0, -1.0],
        [1.0, -2.0, 2.0],
        [0.0, 1.0, -1.0],
        [0.0, 0.0, 2.0],
        [-1.0, 2.0, 2.0]
    ];
    let y = array![[0.0], [0.0], [-1.0], [0.0], [-3.0], [-2.0]];
    let ne = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    let p = LinearProblem::from_normal(ne, vec![false; 3]).unwrap();
    let ten = Stlsq::new(0.5).unwrap().solve(&p).unwrap();
    assert_eq!((ten.iterations[0], ten.converged[0]), (3, true));
    assert!(ten.diagnostics.is_empty());
    assert_eq!(ten.support.column(0).to_vec(), [false, false, true]);
    assert!((ten.coefficients[(2, 0)] + 2.0 / 3.0).abs() < 1e-14);
    // One pass: solve, threshold, refit; the refit keeps a |φ| < λ, so the support has not
    // converged, and the refit's values are returned. One pass is one iteration.
    let one = StlsqParams::new(0.5)
        .max_iter(1)
        .check()
        .unwrap()
        .solve(&p)
        .unwrap();
    assert_eq!((one.iterations[0], one.converged[0]), (1, false));
    assert_eq!(
        one.diagnostics,
        [Diagnostic::NotConverged {
            target: 0,
            iterations: 1
        }]
    );
    assert_eq!(one.support.column(0).to_vec(), [false, true, true]);
    assert!(one.coefficients[(1, 0)].abs() < 0.5);
}

#[test]
fn bad_parameters_name_the_option() {
    for (params, name) in [
        (StlsqParams::new(-1.0), "threshold"),
        (StlsqParams::new(f64::NAN), "threshold"),
        (StlsqParams::new(f64::INFINITY), "threshold"),
        (
            StlsqParams::new(0.1).per_target_thresholds(vec![0.1, -0.1]),
            "threshold",
        ),
        (
            StlsqParams::new(0.1).per_target_thresholds(vec![]),
            "threshold",
        ),
        (StlsqParams::new(0.1).max_iter(0), "max_iter"),
        (StlsqParams::new(0.1).ridge_alpha(-1e-3), "ridge_alpha"),
        (StlsqParams::new(0.1).ridge_alpha(f64::NAN), "ridge_alpha"),
    ] {
        let err = params.check().unwrap_err();
        assert!(
            matches!(&err, CoreError::InvalidParameter { name: n, .. } if *n == name),
            "{err}"
        );
    }
}

#[test]
fn config_and_defaults() {
    let s = StlsqParams::default().check().unwrap();
    assert_eq!(s.name(), "stlsq");
    assert_eq!(
        s.config(),
        json!({"solver": "stlsq", "threshold": 0.001, "max_iter": 10, "ridge_alpha": 0.0, "normalize": false})
    );
    assert_eq!(
        (s.max_iter(), s.ridge_alpha(), s.normalize()),
        (10, 0.0, false)
    );
    assert_eq!(s.thresholds(), &Thresholds::Uniform(0.001));
}

#[test]
fn solver_is_send_sync() {
    fn check<T: Send + Sync>() {}
    check::<Stlsq>();
    check::<StlsqParams>();
}

/// The advice of an eliminated target fits the fit: `alpha` is named when a ridge weight was
/// used, `normalize` only when the columns were not normalised already.
#[test]
fn an_eliminated_targets_advice_names_what_was_set() {
    let p = problem();
    let names = ["y".to_owned()];
    let advice = |params: StlsqParams| {
        let sol = params.check().unwrap().solve(&p).unwrap();
        sol.diagnostics[0].describe(&names)
    };
    let plain = advice(StlsqParams::new(1e9));
    assert!(
        plain.contains("(lower `threshold`, or set `normalize`"),
        "{plain}"
    );
    let normalized = advice(StlsqParams::new(1e9).normalize(true));
    assert!(normalized.ends_with("(lower `threshold`)"), "{normalized}");
    let ridge = advice(StlsqParams::new(1e9).ridge_alpha(1e300));
    assert!(ridge.contains("lower `threshold` or `alpha`"), "{ridge}");
}
