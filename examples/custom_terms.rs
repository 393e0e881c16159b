//! Custom candidate terms: a user function, registered by name, joined to the polynomial
//! library, fitted, saved, and loaded back where the same registry is given.
//!
//! The planted law is `y = 1 + 2·x0 − 0.5·x1 + 3·tanh(x0·x1)`: no polynomial of low degree
//! holds `tanh(x0·x1)`, so the registry provides it as `tanh2(x0,x1)`, and STLSQ finds the four
//! terms among the polynomial's ten and the custom one. A file that uses the term is refused by
//! `SparseModel::load` (no registry) with the function named, and read by `load_with`.
//!
//! Run with `cargo run --release --example custom_terms`; `cargo test --example custom_terms`
//! checks the recovery and the round trip.

use std::sync::Arc;

use ndarray::Array2;
use sins::core::CustomRegistry;
use sins::library::{CustomTerm, CustomTerms, Polynomial};
use sins::prelude::*;

/// The registry of this program's functions: `tanh2(a, b) = tanh(a·b)`.
fn registry() -> Result<CustomRegistry, CoreError> {
    let mut registry = CustomRegistry::new();
    registry.register("tanh2", 2, Arc::new(|a: &[f64]| (a[0] * a[1]).tanh()))?;
    Ok(registry)
}

/// 2 000 seeded points on [−2, 2]² (a fixed low-discrepancy sequence: no RNG needed) and the
/// planted law.
fn data() -> Result<Dataset, CoreError> {
    let m = 2_000;
    let x = Array2::from_shape_fn((m, 2), |(i, j)| {
        let golden = [0.754_877_666_2, 0.569_840_290_9][j];
        ((i as f64 * golden).fract() - 0.5) * 4.0
    });
    let y = Array2::from_shape_fn((m, 1), |(i, _)| {
        let (a, b) = (x[(i, 0)], x[(i, 1)]);
        1.0 + 2.0 * a - 0.5 * b + 3.0 * (a * b).tanh()
    });
    Dataset::new(x, y, vec!["x0".into(), "x1".into()], vec!["y".into()])
}

/// Fits poly:3 + tanh2(x0,x1) with STLSQ, λ = 0.01.
fn identify(registry: &CustomRegistry) -> Result<SparseModel, CoreError> {
    let custom = CustomTerms::new(
        vec![CustomTerm {
            function: "tanh2".into(),
            inputs: vec![0, 1],
        }],
        registry,
    )?;
    let library = Polynomial::new(3)? + custom;
    SparseModel::fit(&data()?, &library, &Stlsq::new(0.01)?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let registry = registry()?;
    let model = identify(&registry)?;
    println!("{model}");
    let path = std::env::temp_dir().join("sins-custom-terms-model.json");
    model.save(&path)?;
    match SparseModel::load(&path) {
        Ok(_) => println!("unexpected: loaded without the registry"),
        Err(e) => println!("without the registry: {e}"),
    }
    let back = SparseModel::load_with(&path, &registry)?;
    println!(
        "with the registry: loaded, predictions equal: {}",
        back.predict(data()?.inputs())? == model.predict(data()?.inputs())?
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_custom_term_is_found_and_the_model_round_trips_only_with_its_registry() {
        let registry = registry().unwrap();
        let model = identify(&registry).unwrap();
        let names = model.term_names();
        let coef = |name: &str| {
            let row = names.iter().position(|n| n == name).unwrap();
            model.coefficients()[(row, 0)]
        };
        for (name, truth) in [("1", 1.0), ("x0", 2.0), ("x1", -0.5), ("tanh2(x0,x1)", 3.0)] {
            assert!((coef(name) - truth).abs() < 1e-9, "{name}: {}", coef(name));
        }
        assert_eq!(model.fit_report().nonzeros, vec![4]);
        let path = std::env::temp_dir().join("sins-custom-terms-test-model.json");
        model.save(&path).unwrap();
        let refused = SparseModel::load(&path).unwrap_err().to_string();
        assert!(refused.contains("tanh2"), "{refused}");
        let back = SparseModel::load_with(&path, &registry).unwrap();
        let x = data().unwrap();
        assert_eq!(
            back.predict(x.inputs()).unwrap(),
            model.predict(x.inputs()).unwrap()
        );
    }
}
