//! Every library: terms alone equal their block columns, names are unique, counts follow the
//! closed forms, planted models are recovered, configs rebuild the library, models with custom
//! terms round-trip through JSON only with their registry.

use std::path::Path;
use std::sync::Arc;

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sins_core::{CustomRegistry, Dataset, Features, Library, SparseModel};
use sins_library::{
    CustomTerm, CustomTerms, LibraryConfig, Polynomial, Restricted, Selected, Trigonometric, spec,
};
use sins_solvers::StlsqParams;

const NAMES: [&str; 6] = ["x_tx", "x_ty", "x_tz", "x_roll", "x_pitch", "x_yaw"];

fn names(n: usize) -> Vec<String> {
    NAMES[..n].iter().map(|s| s.to_string()).collect()
}

/// Pose-like inputs: positions in ±500 mm about (1500, 0, 800), angles in ±30°.
fn poses(m: usize, seed: u64) -> Array2<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centre = [1500.0, 0.0, 800.0, 0.0, 0.0, 0.0];
    let half = [500.0, 300.0, 450.0, 30.0, 30.0, 30.0];
    Array2::from_shape_fn((m, 6), |(_, c)| {
        centre[c] + half[c] * rng.random_range(-1.0..1.0)
    })
}

fn registry() -> CustomRegistry {
    let mut r = CustomRegistry::new();
    r.register("tanh", 1, Arc::new(|a: &[f64]| a[0].tanh()))
        .unwrap();
    r.register("ratio", 2, Arc::new(|a: &[f64]| a[0] / (1.0 + a[1].abs())))
        .unwrap();
    r
}

fn binom(n: usize, k: usize) -> usize {
    (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
}

fn custom() -> CustomTerms {
    CustomTerms::new(
        vec![
            CustomTerm {
                function: "tanh".into(),
                inputs: vec![3],
            },
            CustomTerm {
                function: "ratio".into(),
                inputs: vec![0, 4],
            },
        ],
        &registry(),
    )
    .unwrap()
}

/// Every kind of library, built by the API, with a label.
fn all_libraries() -> Vec<(&'static str, Box<dyn Library>)> {
    let angles = Trigonometric::with_angle_names(2, &names(6)).unwrap();
    vec![
        ("poly:3", Box::new(Polynomial::new(3).unwrap())),
        ("trig:2", Box::new(angles.clone())),
        ("custom", Box::new(custom())),
        (
            "poly:2+trig:1",
            Box::new(Polynomial::default() + Trigonometric::new(1).unwrap()),
        ),
        (
            "poly:2*trig:1",
            Box::new(Polynomial::default() * angles.clone()),
        ),
        (
            "poly:1*custom",
            Box::new(Polynomial::new(1).unwrap() * custom()),
        ),
        (
            "poly:2@roll,yaw",
            Box::new(
                Restricted::by_name(
                    Box::new(Polynomial::default()),
                    &["x_roll", "x_yaw"],
                    &names(6),
                )
                .unwrap(),
            ),
        ),
        (
            "selected",
            Box::new(Selected::new(
                Box::new(Polynomial::default()),
                names(6),
                None,
                vec!["x_tx^2".into(), "1".into()],
            )),
        ),
    ]
}

#[test]
fn each_term_alone_reproduces_its_block_column_and_names_are_unique() {
    let x = poses(1500, 1);
    let mut col = vec![0.0; x.nrows()];
    for (label, lib) in all_libraries() {
        let terms = lib.terms(6).unwrap();
        let f = Features::new(terms.clone(), 6).unwrap();
        let psi = f.eval(x.view()).unwrap();
        for (j, t) in terms.iter().enumerate() {
            t.eval_into(x.view(), &mut col);
            for (r, &v) in col.iter().enumerate() {
                assert_eq!(
                    psi[(r, j)].to_bits(),
                    v.to_bits(),
                    "{label} {}",
                    t.name(&names(6))
                );
            }
        }
        let shown = f.names(&names(6));
        let mut unique = shown.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), shown.len(), "{label}: {shown:?}");
        for t in &terms {
            assert_eq!(t.check(), Ok(()), "{label}");
            assert_eq!(*t, t.canonical(), "{label}");
        }
    }
}

#[test]
fn counts_follow_the_closed_forms() {
    let count = |lib: &dyn Library, n| lib.terms(n).unwrap().len();
    for n in 1..=6 {
        for d in 1..=3u32 {
            let d_ = d as usize;
            // The full polynomial: C(n + d, d).
            assert_eq!(count(&Polynomial::new(d).unwrap(), n), binom(n + d_, d_));
            // A product of polynomials is the polynomial of the summed degree.
            let p = Polynomial::new(d).unwrap() * Polynomial::new(1).unwrap();
            assert_eq!(count(&p, n), binom(n + d_ + 1, d_ + 1));
            // Concatenation: the lower degree adds nothing.
            let s = Polynomial::new(d).unwrap() + Polynomial::new(1).unwrap();
            assert_eq!(count(&s, n), binom(n + d_, d_));
            // Harmonics: 2Kn; trig:1 + trig:d is trig:d.
            let t = Trigonometric::new(1).unwrap() + Trigonometric::new(d).unwrap();
            assert_eq!(count(&t, n), 2 * d_ * n);
        }
        // poly:2 + trig:1: one constant, no overlap.
        let s = Polynomial::default() + Trigonometric::new(1).unwrap();
        assert_eq!(count(&s, n), binom(n + 2, 2) + 2 * n);
        // poly:2 * trig:1: the constant times each trig term, and every (monomial, trig) pair.
        let p = Polynomial::default() * Trigonometric::new(1).unwrap();
        assert_eq!(count(&p, n), (binom(n + 2, 2) - 1) * 2 * n + 2 * n);
        // (poly:1 + trig:1) * (poly:1 + trig:1): 1, x_i, s_i, and the distinct pairs.
        let a = || Polynomial::new(1).unwrap() + Trigonometric::new(1).unwrap();
        let u = n + 2 * n; // non-constant factors
        let sq = a() * a();
        // pairs of non-constant factors {f, g} with f ≤ g: u(u+1)/2, where x_i*x_j are
        // monomials (still distinct), plus the 1 + u factors alone.
        assert_eq!(count(&sq, n), 1 + u + u * (u + 1) / 2);
    }
    // The paper's degree-2 library is untouched.
    assert_eq!(count(&Polynomial::default(), 6), 28);
}

#[test]
fn restriction_places_terms_among_all_inputs() {
    let r = Restricted::new(Box::new(Polynomial::default()), vec![4, 1]).unwrap();
    let shown: Vec<String> = r
        .terms(6)
        .unwrap()
        .iter()
        .map(|t| t.name(&names(6)))
        .collect();
    assert_eq!(
        shown,
        [
            "1",
            "x_pitch",
            "x_ty",
            "x_pitch^2",
            "x_ty*x_pitch",
            "x_ty^2"
        ]
    );
    assert!(r.terms(3).is_err());
    assert!(Restricted::new(Box::new(Polynomial::default()), vec![1, 1]).is_err());
    let e = Restricted::by_name(Box::new(Polynomial::default()), &["x_rol"], &names(6))
        .unwrap_err()
        .to_string();
    assert!(e.contains("x_rol") && e.contains("x_roll"), "{e}");
}

#[test]
fn selection_by_name() {
    let keep = Selected::new(
        Box::new(Polynomial::default()),
        names(2),
        Some(vec!["x_ty".into(), "1".into()]),
        vec![],
    );
    let shown: Vec<String> = keep
        .terms(2)
        .unwrap()
        .iter()
        .map(|t| t.name(&names(2)))
        .collect();
    assert_eq!(shown, ["1", "x_ty"]);
    let bad = Selected::new(
        Box::new(Polynomial::default()),
        names(2),
        None,
        vec!["x_tz".into()],
    );
    let e = bad.terms(2).unwrap_err().to_string();
    assert!(e.contains("x_tz") && e.contains("x_tx*x_ty"), "{e}");
}

#[test]
fn configs_rebuild_every_library() {
    for (label, lib) in all_libraries() {
        let config = LibraryConfig::from_value(&lib.config()).unwrap();
        let rebuilt = config.build(&registry()).unwrap();
        assert_eq!(rebuilt.terms(6).unwrap(), lib.terms(6).unwrap(), "{label}");
        assert_eq!(rebuilt.config(), lib.config(), "{label}");
        assert!(config.max_terms(6).unwrap() >= lib.terms(6).unwrap().len());
    }
    let e = LibraryConfig::from_value(&custom().config())
        .unwrap()
        .build(&CustomRegistry::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tanh") && e.contains("registry"), "{e}");
}

/// Fits `library` by STLSQ to targets planted as `truth` (term name, coefficient) and checks
/// every planted coefficient is found and nothing else survives.
fn recovers(library: &dyn Library, truth: &[(&str, f64)], x: Array2<f64>) {
    let n = names(6);
    let terms = library.terms(6).unwrap();
    let f = Features::new(terms, 6).unwrap();
    let shown = f.names(&n);
    let psi = f.eval(x.view()).unwrap();
    let mut coef = ndarray::Array1::<f64>::zeros(shown.len());
    for (name, c) in truth {
        let j = shown
            .iter()
            .position(|s| s == name)
            .unwrap_or_else(|| panic!("{name}"));
        coef[j] = *c;
    }
    let y = psi.dot(&coef).insert_axis(ndarray::Axis(1)).to_owned();
    let data = Dataset::new(x, y, n, vec!["y".into()]).unwrap();
    let solver = StlsqParams::new(1e-3).normalize(true).check().unwrap();
    let model = SparseModel::fit(&data, library, &solver).unwrap();
    for (j, name) in shown.iter().enumerate() {
        let got = model.coefficients()[(j, 0)];
        assert!(
            (got - coef[j]).abs() <= 1e-6 * coef[j].abs().max(1.0),
            "{name}: {got} against {}",
            coef[j]
        );
    }
}

#[test]
fn planted_trigonometric_cross_and_custom_terms_are_recovered() {
    let x = poses(4000, 7);
    let angles = Trigonometric::with_angle_names(2, &names(6)).unwrap();
    recovers(
        &(Polynomial::default() + angles.clone()),
        &[
            ("1", 2.0),
            ("x_tz", 0.99),
            ("x_tx*x_roll", 0.003),
            ("sin(x_roll)", 1.5),
            ("cos(2*x_yaw)", -0.8),
        ],
        x.clone(),
    );
    recovers(
        &(Polynomial::new(1).unwrap() * angles),
        &[("x_tx*sin(x_pitch)", 0.01), ("cos(x_roll)", 3.0)],
        x.clone(),
    );
    recovers(
        &(Polynomial::new(1).unwrap() + custom()),
        &[
            ("x_ty", 1.0),
            ("tanh(x_roll)", 0.5),
            ("ratio(x_tx,x_pitch)", -0.25),
        ],
        x,
    );
}

#[test]
fn a_model_with_custom_terms_needs_its_registry() {
    let x = poses(500, 3);
    let lib = Polynomial::new(1).unwrap() + custom();
    let f = Features::from_library(&lib, 6).unwrap();
    let y = f
        .eval(x.view())
        .unwrap()
        .column(7)
        .to_owned()
        .insert_axis(ndarray::Axis(1));
    let data = Dataset::new(x.clone(), y, names(6), vec!["y".into()]).unwrap();
    let solver = StlsqParams::new(1e-3).check().unwrap();
    let model = SparseModel::fit(&data, &lib, &solver).unwrap();
    let json = model.to_json().unwrap();
    assert!(json.contains("\"library_config\""), "{json}");
    assert!(json.contains("ratio(x_tx,x_pitch)"));
    let path = Path::new("custom.json");
    let back = SparseModel::from_json_with(&json, path, &registry()).unwrap();
    assert_eq!(back, model);
    assert_eq!(
        back.predict(x.view()).unwrap(),
        model.predict(x.view()).unwrap()
    );
    // The stored config rebuilds the same library.
    let rebuilt = LibraryConfig::from_value(back.library_config().unwrap())
        .unwrap()
        .build(&registry())
        .unwrap();
    assert_eq!(rebuilt.terms(6).unwrap(), back.terms());
    // Without the registry: refused, naming the function.
    let e = SparseModel::from_json(&json, path).unwrap_err().to_string();
    assert!(e.starts_with("custom.json: "), "{e}");
    assert!(e.contains("tanh") && e.contains("registered: none"), "{e}");
}

#[test]
fn spec_precedence_parentheses_and_restriction() {
    let n = names(6);
    let terms = |s: &str| {
        spec::parse(s, &n)
            .unwrap()
            .build(&CustomRegistry::new())
            .unwrap()
            .terms(6)
            .unwrap()
    };
    // '*' binds tighter than '+'.
    assert_eq!(
        terms("poly:1+poly:1*trig:1"),
        (Polynomial::new(1).unwrap()
            + Polynomial::new(1).unwrap() * Trigonometric::with_angle_names(1, &n).unwrap())
        .terms(6)
        .unwrap()
    );
    assert_ne!(
        terms("(poly:1+poly:1)*trig:1"),
        terms("poly:1+poly:1*trig:1")
    );
    assert_eq!(
        terms(" ( poly:2 ) "),
        Polynomial::default().terms(6).unwrap()
    );
    // '@' binds to the atom before it: poly:2 on all inputs, trig:1 on the angles.
    let t = terms("poly:2+trig:1@x_roll,x_pitch,x_yaw");
    assert_eq!(t.len(), 28 + 6);
    let shown: Vec<String> = t.iter().map(|t| t.name(&n)).collect();
    assert_eq!(
        shown[28..],
        [
            "sin(x_roll)",
            "cos(x_roll)",
            "sin(x_pitch)",
            "cos(x_pitch)",
            "sin(x_yaw)",
            "cos(x_yaw)"
        ]
    );
    // Angles are in degrees: sin(x_roll) at 90 is 1.
    let x = ndarray::array![[0.0, 0.0, 0.0, 90.0, 0.0, 0.0]];
    let psi = Features::new(t, 6).unwrap().eval(x.view()).unwrap();
    assert!((psi[(0, 28)] - 1.0).abs() < 1e-15);
    // Restricted parenthesised sums.
    assert_eq!(terms("(poly:1+trig:1)@x_tx").len(), 4);
}

#[test]
fn spec_errors_point_at_the_offending_character() {
    let n = names(6);
    let err = |s: &str| spec::parse(s, &n).unwrap_err();
    for (s, column, words) in [
        ("poly:2+tirg:1", 8, "unknown library \"tirg\""),
        ("poly:7", 6, "from 1 to 6"),
        ("poly:", 6, "degree"),
        ("poly2", 5, "expected ':'"),
        ("trig:0", 6, "harmonics"),
        ("poly:2+", 8, "expected a library"),
        ("(poly:2", 8, "expected ')'"),
        ("poly:2)", 7, "expected '+'"),
        ("poly:2@x_rol", 8, "\"x_rol\" is not an input"),
        ("poly:2@x_roll,", 15, "expected an input name"),
        ("poly:2@x_tx,x_tx", 13, "chosen twice"),
        ("poly:99999999999", 6, "from 1 to 6"),
        ("", 1, "expected a library"),
        ("poly:6*poly:6", 1, "more than the limit"),
    ] {
        let e = err(s);
        assert_eq!(e.column, column, "{s}: {e}");
        assert!(e.message.contains(words), "{s}: {e}");
    }
    assert_eq!(
        err("poly:2+tirg:1").to_string(),
        "unknown library \"tirg\"; expected poly:D, trig:K or a spec in parentheses \
         (column 8):\n  poly:2+tirg:1\n         ^"
    );
    let deep = format!("{}poly:1{}", "(".repeat(40), ")".repeat(40));
    assert!(err(&deep).message.contains("nested"));
}
