//! The whole path through the Rust API: ndarray in, sparse model out, printed, evaluated and
//! applied to new data.
//!
//! Run with `cargo run --release --example quickstart`.

use ndarray::{Array2, s};
use sins::prelude::*;

fn main() -> Result<(), CoreError> {
    // Any m × 6 camera estimates and tracker ground truth will do; here, the simulated experiment.
    let all = sins::experiment::paper_dataset(20_000, 42)?;
    let x: Array2<f64> = all.inputs().to_owned();
    let y: Array2<f64> = all.targets().to_owned();

    // Train on the first 70 % (time order), as the paper does.
    let n = (0.7 * x.nrows() as f64).floor() as usize;
    let train = Dataset::new(
        x.slice(s![..n, ..]).to_owned(),
        y.slice(s![..n, ..]).to_owned(),
        all.input_names().to_vec(),
        all.target_names().to_vec(),
    )?;

    // The paper's configuration: 28-term quadratic library, STLSQ with λ = 0.001, 10 iterations.
    let model = SparseModel::fit(&train, &Polynomial::default(), &Stlsq::new(0.001)?)?;
    println!("{model}");
    println!("nonzeros per target: {:?}", model.fit_report().nonzeros);

    // Apply it to the rows it has not seen and compare with the uncorrected estimate.
    let x_new = x.slice(s![n.., ..]);
    let y_new = y.slice(s![n.., ..]);
    let corrected = model.predict(x_new)?;
    let before = ErrorStats::compute(y_new, x_new)?;
    let after = ErrorStats::compute(y_new, corrected.view())?;
    for (t, name) in model.targets().iter().enumerate() {
        println!(
            "{name:>8}: MAE {:8.4} -> {:8.4}",
            before.mae[t], after.mae[t]
        );
    }

    // Save and load: the JSON round trip is exact.
    let path = std::env::temp_dir().join("sins-quickstart-model.json");
    model.save(&path)?;
    assert_eq!(SparseModel::load(&path)?, model);
    println!("model saved to {}", path.display());
    Ok(())
}
