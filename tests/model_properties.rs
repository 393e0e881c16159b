//! Properties of the whole fit path (library + solver + model) that hold for any data.

use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sins::prelude::*;
use sins_core::Term;

/// A seeded data set: 4 inputs on different scales, 2 targets from a sparse quadratic + noise.
fn data(seed: u64, m: usize) -> Dataset {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = Array2::from_shape_fn((m, 4), |(_, j)| {
        rng.random_range(-1.0..1.0) * [1.0, 5.0, 0.5, 2.0][j] + [0.0, 1.0, -0.5, 0.0][j]
    });
    let y = Array2::from_shape_fn((m, 2), |(i, t)| {
        let r = x.row(i);
        let clean = if t == 0 {
            1.5 + 2.0 * r[0] - 0.7 * r[1] * r[2] + 0.3 * r[3] * r[3]
        } else {
            -0.4 * r[2] + 0.05 * r[0] * r[1]
        };
        clean + 1e-4 * ((i * 7919 + t * 104729) % 1000) as f64 / 1000.0
    });
    let names = |p: &str, n: usize| (0..n).map(|j| format!("{p}{j}")).collect();
    Dataset::new(x, y, names("in", 4), names("out", 2)).unwrap()
}

/// The term `t` with its input indices mapped through `perm` (old index → new index), in the
/// library's canonical form (factors sorted by input).
fn remap(t: &Term, perm: &[usize]) -> Term {
    match t {
        Term::Monomial { factors } => {
            let mut f: Vec<(usize, u32)> = factors.iter().map(|&(i, p)| (perm[i], p)).collect();
            f.sort();
            Term::Monomial { factors: f }
        }
        other => other.clone(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Permuting the input columns permutes the terms, and each term keeps its coefficient.
    #[test]
    fn permuting_inputs_permutes_terms_and_coefficients(seed in 0u64..1000, perm_seed in 0u64..1000) {
        let d = data(seed, 300);
        let mut perm: Vec<usize> = (0..4).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(perm_seed);
        for i in (1..4).rev() {
            perm.swap(i, rng.random_range(0..=i));
        }
        // Column i of the original goes to position perm[i].
        let mut x2 = Array2::<f64>::zeros(d.inputs().dim());
        let mut names2 = vec![String::new(); 4];
        for i in 0..4 {
            x2.column_mut(perm[i]).assign(&d.inputs().column(i));
            names2[perm[i]] = d.input_names()[i].clone();
        }
        let d2 = Dataset::new(x2, d.targets().to_owned(), names2, d.target_names().to_vec()).unwrap();
        let solver = Stlsq::new(0.01).unwrap();
        let a = SparseModel::fit(&d, &Polynomial::default(), &solver).unwrap();
        let b = SparseModel::fit(&d2, &Polynomial::default(), &solver).unwrap();
        prop_assert_eq!(a.fit_report().nonzeros.clone(), b.fit_report().nonzeros.clone());
        let a_names = a.term_names();
        for (j, t) in a.terms().iter().enumerate() {
            let k = b.terms().iter().position(|u| *u == remap(t, &perm)).unwrap();
            // The same function of the same named inputs…
            let mut n1: Vec<&str> = a_names[j].split('*').collect();
            let b_names = b.term_names();
            let mut n2: Vec<&str> = b_names[k].split('*').collect();
            n1.sort();
            n2.sort();
            prop_assert_eq!(n1, n2);
            // …with the same coefficient, up to rounding of the reordered sums.
            for tgt in 0..2 {
                let (ca, cb) = (a.coefficients()[(j, tgt)], b.coefficients()[(k, tgt)]);
                prop_assert!((ca - cb).abs() <= 1e-8 * (1.0 + ca.abs()), "term {}: {} vs {}", a_names[j], ca, cb);
            }
        }
    }
}

#[test]
fn the_planted_support_is_found_and_saved_models_predict_identically() {
    let d = data(11, 2000);
    let m = SparseModel::fit(&d, &Polynomial::default(), &Stlsq::new(0.01).unwrap()).unwrap();
    let names = m.term_names();
    let active = |t: usize| -> Vec<String> {
        names
            .iter()
            .enumerate()
            .filter(|&(j, _)| m.support()[(j, t)])
            .map(|(_, n)| n.clone())
            .collect()
    };
    assert_eq!(active(0), ["1", "in0", "in1*in2", "in3^2"]);
    assert_eq!(active(1), ["in2", "in0*in1"]);
    let path = tempfile::tempdir().unwrap();
    let file = path.path().join("m.json");
    m.save(&file).unwrap();
    let back = SparseModel::load(&file).unwrap();
    assert_eq!(
        back.predict(d.inputs()).unwrap(),
        m.predict(d.inputs()).unwrap()
    );
}
