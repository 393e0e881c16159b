//! Model variants against the paper's 28 × 6 baseline, in Rust: what `sins compare` does.
//!
//! Simulates the paper's experiment, then fits the baseline (poly:2, STLSQ λ = 0.001), the
//! cubic library at the same λ, and the LASSO and STLSQ with levels chosen by rolling-origin
//! cross-validation on the training rows, and validates each on the last 30 % of the rows.
//!
//! Run with `cargo run --release --example compare_variants`.

use sins::compare::{BASELINE, CompareOptions, Variant, compare};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = sins::experiment::paper_dataset(63_551, 1)?;
    let specs = [
        BASELINE,
        ("cubic", "poly:3/stlsq:0.001"),
        ("stlsq-cv", "poly:2/stlsq:cv/normalize"),
        ("lasso-cv", "poly:2/lasso:cv/normalize"),
    ];
    let variants = specs
        .iter()
        .map(|(name, spec)| Variant::parse(name, spec, data.input_names(), &data.angle_columns()))
        .collect::<Result<Vec<_>, _>>()?;
    let comparison = compare(&data, &variants, &CompareOptions::default())?;
    print!("{}", comparison.render());

    // The variant with the lowest mean ratio to the baseline over the six axes.
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len() as f64;
    if let Some(best) = comparison
        .variants
        .iter()
        .min_by(|a, b| mean(&a.ratio_to_baseline).total_cmp(&mean(&b.ratio_to_baseline)))
    {
        println!(
            "\nlowest mean MAE ratio to the baseline: {} ({:.3})",
            best.name,
            mean(&best.ratio_to_baseline)
        );
    }
    Ok(())
}
