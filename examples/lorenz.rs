//! SINDy on the Lorenz system: the toolkit's sparse regression recovering a known dynamical law
//! from a trajectory, the classic check of the method (Brunton, Proctor and Kutz, 2016).
//!
//! ẋ = σ(y − x), ẏ = x(ρ − z) − y, ż = xy − βz with σ = 10, ρ = 28, β = 8/3: seven nonzero
//! coefficients among the ten monomials of degree ≤ 2 in (x, y, z). The trajectory is
//! integrated with RK4; the derivatives are taken from the samples alone by a fourth-order
//! central difference, as one would from measured data, and STLSQ with λ = 0.1 finds the law.
//!
//! Run with `cargo run --release --example lorenz`; `cargo test --example lorenz` checks that
//! the seven true coefficients, and only they, are recovered.

use ndarray::{Array2, s};
use sins::prelude::*;

const SIGMA: f64 = 10.0;
const RHO: f64 = 28.0;
const BETA: f64 = 8.0 / 3.0;
/// Sampling step, s: small enough that the finite difference's error (∝ dt⁴) is far below λ.
const DT: f64 = 0.002;
/// Samples: 20 s of the attractor, both wings visited many times.
const SAMPLES: usize = 10_000;

fn lorenz(p: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = p;
    [SIGMA * (y - x), x * (RHO - z) - y, x * y - BETA * z]
}

/// The trajectory from (−8, 8, 27), one classic RK4 step per sample.
fn trajectory() -> Array2<f64> {
    let mut out = Array2::zeros((SAMPLES, 3));
    let mut p = [-8.0, 8.0, 27.0];
    let along =
        |p: [f64; 3], k: [f64; 3], h: f64| [p[0] + h * k[0], p[1] + h * k[1], p[2] + h * k[2]];
    for mut row in out.rows_mut() {
        row.assign(&ndarray::aview1(&p));
        let k1 = lorenz(p);
        let k2 = lorenz(along(p, k1, DT / 2.0));
        let k3 = lorenz(along(p, k2, DT / 2.0));
        let k4 = lorenz(along(p, k3, DT));
        for i in 0..3 {
            p[i] += DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    out
}

/// The states at the interior samples and their derivatives by the five-point stencil
/// (f(t−2h) − 8f(t−h) + 8f(t+h) − f(t+2h)) / 12h.
fn states_and_derivatives(path: &Array2<f64>) -> (Array2<f64>, Array2<f64>) {
    let m = path.nrows() - 4;
    let at = |k: usize| path.slice(s![k..k + m, ..]);
    let derivative = (&at(0) - &(8.0 * &at(1)) + &(8.0 * &at(3)) - at(4)) / (12.0 * DT);
    (at(2).to_owned(), derivative)
}

/// Fits the degree-2 library to the trajectory's derivatives with STLSQ, λ = 0.1.
fn identify() -> Result<SparseModel, CoreError> {
    let (states, derivatives) = states_and_derivatives(&trajectory());
    let names = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let data = Dataset::new(
        states,
        derivatives,
        names(&["x", "y", "z"]),
        names(&["dx", "dy", "dz"]),
    )?;
    SparseModel::fit(&data, &Polynomial::new(2)?, &Stlsq::new(0.1)?)
}

/// The law's coefficients as (target, term name, value).
const TRUTH: [(usize, &str, f64); 7] = [
    (0, "x", -SIGMA),
    (0, "y", SIGMA),
    (1, "x", RHO),
    (1, "y", -1.0),
    (1, "x*z", -1.0),
    (2, "x*y", 1.0),
    (2, "z", -BETA),
];

fn main() -> Result<(), CoreError> {
    let model = identify()?;
    println!("{model}");
    let names = model.term_names();
    println!("\n{:>4} {:>6} {:>12} {:>12}", "", "term", "found", "true");
    for (target, term, truth) in TRUTH {
        let row = names
            .iter()
            .position(|n| n == term)
            .expect("a degree-2 term");
        let found = model.coefficients()[(row, target)];
        let name = &model.targets()[target];
        println!("{name:>4} {term:>6} {found:>12.6} {truth:>12.6}");
    }
    println!("nonzeros per target: {:?}", model.fit_report().nonzeros);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seven_true_coefficients_and_only_they_are_recovered() {
        let model = identify().unwrap();
        let names = model.term_names();
        let mut expected = Array2::<f64>::zeros((names.len(), 3));
        for (target, term, truth) in TRUTH {
            let row = names.iter().position(|n| n == term).unwrap();
            expected[(row, target)] = truth;
        }
        for ((row, target), &truth) in expected.indexed_iter() {
            let found = model.coefficients()[(row, target)];
            assert_eq!(
                found != 0.0,
                truth != 0.0,
                "{} in {}: found {found}, true {truth}",
                names[row],
                model.targets()[target]
            );
            // The finite difference and the integrator leave errors of order dt⁴ relative.
            assert!(
                (found - truth).abs() <= 1e-4 * truth.abs().max(1.0),
                "{} in {}: found {found}, true {truth}",
                names[row],
                model.targets()[target]
            );
        }
    }
}
