use super::*;
use proptest::prelude::*;
use std::path::Path;

fn any_finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        proptest::num::f64::NORMAL | proptest::num::f64::SUBNORMAL | proptest::num::f64::ZERO,
        -1e3..1e3f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn json_round_trip_is_exact(
        coef in proptest::collection::vec(any_finite(), 6 * 2),
        freq in 0.1..10.0f64,
    ) {
        let terms = vec![
            Term::Constant,
            Term::linear(0),
            Term::Monomial { factors: vec![(0, 1), (1, 2)] },
            Term::Sin { input: 1, frequency: freq, degrees: true },
            Term::Cos { input: 0, frequency: 1.0, degrees: false },
            Term::Product { factors: vec![Term::linear(1), Term::Sin { input: 0, frequency: freq, degrees: false }] },
        ];
        let m = SparseModel::from_parts(
            vec!["a".into(), "b".into()],
            vec!["y".into(), "z".into()],
            terms,
            Array2::from_shape_vec((6, 2), coef).unwrap(),
        ).unwrap();
        let back = SparseModel::from_json(&m.to_json().unwrap(), Path::new("m.json")).unwrap();
        prop_assert_eq!(&back, &m);
        // Bit-exact, including the sign of zero.
        for (a, b) in back.coefficients().iter().zip(m.coefficients().iter()) {
            prop_assert_eq!(a.to_bits(), b.to_bits());
        }
    }
}

/// y_roll = 1.0·x_roll + 2.0 as a model file; `angles` is inserted when given.
fn roll_model_json(angles: Option<serde_json::Value>) -> String {
    let m = SparseModel::from_parts(
        vec!["x_tx".into(), "x_roll".into()],
        vec!["y_roll".into()],
        vec![Term::Constant, Term::linear(1)],
        ndarray::array![[2.0], [1.0]],
    )
    .unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&m.to_json().unwrap()).unwrap();
    assert!(
        v.get("angles").is_none(),
        "no field for a model without angles"
    );
    assert!(v["fit"].get("angle_diagnostics").is_none());
    if let Some(a) = angles {
        v["angles"] = a;
    }
    v.to_string()
}

#[test]
fn model_files_without_angles_load_and_predict_as_before() {
    let m = SparseModel::from_json(&roll_model_json(None), Path::new("old.json")).unwrap();
    assert!(m.angles().is_empty());
    let p = m
        .predict(ndarray::array![[0.0, 179.0], [0.0, -179.0]].view())
        .unwrap();
    // No wrapping: 181 stays 181.
    assert_eq!(p, ndarray::array![[181.0], [-177.0]]);
    assert_eq!(
        SparseModel::from_json(&m.to_json().unwrap(), Path::new("m.json")).unwrap(),
        m
    );
}

#[test]
fn stored_angles_unwrap_inputs_and_wrap_predictions() {
    let angles = serde_json::json!({
        "inputs": [{"column": "x_roll", "centre": 179.0}],
        "targets": [{"column": "y_roll", "centre": -178.5}]
    });
    let m = SparseModel::from_json(&roll_model_json(Some(angles)), Path::new("a.json")).unwrap();
    assert_eq!(m.angles().inputs()[0].centre, 179.0);
    let p = m
        .predict(ndarray::array![[0.0, 179.0], [0.0, -179.0], [5.0, 10.0]].view())
        .unwrap();
    // About 179°, −179 is unwrapped to 181; 179 + 2 and 181 + 2 wrap back to −179 and
    // −177; 10 is within 180° of 179 and stays, and so does 10 + 2.
    assert_eq!(p, ndarray::array![[-179.0], [-177.0], [12.0]]);
    let back = SparseModel::from_json(&m.to_json().unwrap(), Path::new("m.json")).unwrap();
    assert_eq!(back, m);
    for (bad, needle) in [
        (
            serde_json::json!({"inputs": [{"column": "x_yaw", "centre": 1.0}]}),
            "inputs",
        ),
        (
            serde_json::json!({"targets": [{"column": "x_roll", "centre": 1.0}]}),
            "targets",
        ),
        (
            serde_json::json!({"inputs": [{"column": "x_roll"}]}),
            "centre",
        ),
        (
            serde_json::json!({"inputs": [{"column": "x_roll", "centre": null}]}),
            "null",
        ),
    ] {
        let e =
            SparseModel::from_json(&roll_model_json(Some(bad)), Path::new("b.json")).unwrap_err();
        assert!(matches!(e, CoreError::BadModel { .. }), "{e}");
        assert!(e.to_string().contains(needle), "{e}");
    }
}

#[test]
fn a_file_without_library_config_still_loads() {
    // A model file as written before `library_config` (and before custom terms) existed.
    let old = r#"{
  "format": "sins-model",
  "format_version": 1,
  "inputs": ["a", "b"],
  "targets": ["y"],
  "library": "polynomial(degree=1, include_bias=true, interaction_only=false)",
  "terms": ["1", "a", "sin(b)"],
  "term_definitions": [
    {"kind": "constant"},
    {"kind": "monomial", "factors": [[0, 1]]},
    {"kind": "sin", "input": 1, "frequency": 1.0}
  ],
  "coefficients": [[0.5], [2.0], [0.0]],
  "support": [[true], [true], [false]],
  "solver": {"name": "stlsq", "threshold": 0.001},
  "fit": {"seconds": 0.1, "iterations": 2, "iterations_per_target": [2], "nonzeros": [2],
          "converged": [true], "n_rows": 10, "diagnostics": []}
}"#;
    let m = SparseModel::from_json(old, Path::new("old.json")).unwrap();
    assert_eq!(m.library_config(), None);
    assert_eq!(m.equations(), ["y = 0.5 + 2 a"]);
    // Written back, it still has no `library_config` (nothing was invented).
    assert!(!m.to_json().unwrap().contains("library_config"));
}

#[test]
fn from_parts_validates_and_prints_equations() {
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let terms = vec![
        Term::Constant,
        Term::linear(0),
        Term::Monomial {
            factors: vec![(1, 2)],
        },
    ];
    let coef = ndarray::array![[-2.34268], [0.934572], [0.0]];
    let m = SparseModel::from_parts(
        names(&["x_tz", "roll"]),
        names(&["y_tz"]),
        terms.clone(),
        coef.clone(),
    )
    .unwrap();
    assert_eq!(m.equations(), ["y_tz = -2.34268 + 0.934572 x_tz"]);
    assert_eq!(m.fit_report().nonzeros, vec![2]);
    let p = m.predict(ndarray::array![[10.0, 3.0]].view()).unwrap();
    assert!((p[(0, 0)] - (-2.34268 + 9.34572)).abs() < 1e-12);
    assert!(m.predict(ndarray::array![[1.0]].view()).is_err());
    assert!(m.predict(ndarray::array![[1.0, f64::NAN]].view()).is_err());
    assert!(
        SparseModel::from_parts(
            names(&["a", "b"]),
            names(&["y"]),
            terms.clone(),
            ndarray::array![[1.0], [2.0]]
        )
        .is_err()
    );
    assert!(
        SparseModel::from_parts(
            names(&["a", "a"]),
            names(&["y"]),
            terms.clone(),
            coef.clone()
        )
        .is_err()
    );
    assert!(SparseModel::from_parts(names(&["a"]), names(&["y"]), terms, coef).is_err());
}

/// A term listed twice is refused; a model of many terms, most unused, predicts in blocks of
/// a few rows (Ψ is never formed whole).
#[test]
fn a_term_listed_twice_is_refused_and_unused_terms_cost_nothing() {
    let mut v: serde_json::Value = serde_json::from_str(&roll_model_json(None)).unwrap();
    let extra = 5_000;
    for key in ["terms", "term_definitions", "coefficients", "support"] {
        let last = v[key].as_array().unwrap().last().unwrap().clone();
        let list = v[key].as_array_mut().unwrap();
        list.push(last);
    }
    let e = SparseModel::from_json(&v.to_string(), Path::new("twice.json"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the term x_roll is listed twice") && e.contains("twice.json"),
        "{e}"
    );
    // The same model with 5 000 more terms it does not use: sin(k·x_tx), k = 1 … 5 000.
    let mut v: serde_json::Value = serde_json::from_str(&roll_model_json(None)).unwrap();
    let terms: Vec<Term> = (1..=extra)
        .map(|k| Term::Sin {
            input: 0,
            frequency: k as f64,
            degrees: false,
        })
        .collect();
    let names = ["x_tx".to_string(), "x_roll".to_string()];
    for t in &terms {
        v["terms"]
            .as_array_mut()
            .unwrap()
            .push(t.name(&names).into());
        v["term_definitions"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::to_value(t).unwrap());
        v["coefficients"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!([0.0]));
        v["support"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!([false]));
    }
    let m = SparseModel::from_json(&v.to_string(), Path::new("wide.json")).unwrap();
    let x = ndarray::Array2::from_shape_fn((3_000, 2), |(r, c)| (r + c) as f64);
    let p = m.predict(x.view()).unwrap();
    assert_eq!(p[(5, 0)], 2.0 + 6.0);
    assert_eq!(p[(2_999, 0)], 2.0 + 3_000.0);
}

/// A binary file given as a model is named as not being one.
#[test]
fn a_binary_file_is_not_a_model() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame.png");
    std::fs::write(&path, b"\x89PNG\r\n\x1a\n\xff\xfe").unwrap();
    let e = SparseModel::load(&path).unwrap_err().to_string();
    assert!(e.contains("frame.png") && e.contains("not a model"), "{e}");
}
