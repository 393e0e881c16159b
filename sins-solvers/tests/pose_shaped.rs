//! Property tests on data shaped like the product's: camera poses with positions in mm at an
//! offset of ~1000 (squares ~10⁶), roll near 0°, near 170° or wrapped around ±180° (values near
//! +170° and −170°), optionally one position in metres (columns 10⁻³ and 10³ apart, their
//! squares 10⁻⁶ and 10⁶), the paper's degree-2 library and the degree-3 one. With roll near 170°
//! the Gram matrix is too ill-conditioned for Cholesky (estimated rcond 5·10⁻⁹ at degree 2,
//! 4·10⁻¹³ at degree 3), so the QR fallback is exercised too.
//!
//! Every solver is checked against an independent reference on the **materialised** design
//! matrix Ψ, never its Gram matrix: faer's column-pivoted QR of Ψ[:, S] (STLSQ's refits, OLS,
//! ridge with `√α·I` stacked under Ψ), and for the LASSO a certificate of optimality from a
//! two-pass centring of Ψ (the KKT conditions on the solver's support and signs, solved by QR).
//! Coefficients are compared in equilibrated units (φ_j·‖ψ_j‖, relative to the norm of that
//! vector), the accuracy a backward-stable solver promises; supports exactly.
//!
//! Seeded (ChaCha8 from a proptest-chosen seed, proptest itself on a fixed seed), so every run
//! checks the same cases; about a second in `--release`.

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use ndarray::{Array2, ArrayView1, Axis};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sins_core::{Diagnostic, Features, LinearProblem, Solution, Solver};
use sins_library::Polynomial;
use sins_solvers::{LassoMethod, LassoParams, OlsParams, StlsqParams};

const ROWS: usize = 2000;
const TARGETS: usize = 2;

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(0x5105_0170),
        ..ProptestConfig::default()
    }
}

/// How the roll angle sits.
#[derive(Debug, Clone, Copy)]
enum Roll {
    /// Near 0° (±12°).
    NearZero,
    /// Near 170° (162°–178°).
    Near170,
    /// Wrapped: near +170° or near −170°, at random.
    Wrapped,
}

/// A data set: inputs X (m × 6) and targets Y (m × 2) from a planted sparse model plus noise.
struct PoseData {
    features: Features,
    x: Array2<f64>,
    y: Array2<f64>,
    psi: Array2<f64>,
}

fn pose_data(seed: u64, roll: Roll, metres: bool, degree: u32) -> PoseData {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = || rng.random_range(-1.0..1.0);
    let mut x = Array2::<f64>::zeros((ROWS, 6));
    for i in 0..ROWS {
        let tz = -100.0 + 400.0 * u();
        let roll = match roll {
            Roll::NearZero => 12.0 * u(),
            Roll::Near170 => 170.0 + 8.0 * u(),
            Roll::Wrapped => {
                let r = 170.0 + 8.0 * u();
                if u() < 0.0 { -r } else { r }
            }
        };
        x.row_mut(i).assign(&ndarray::arr1(&[
            1000.0 + 500.0 * u(),
            300.0 * u(),
            if metres { tz * 1e-3 } else { tz },
            roll,
            10.0 * u(),
            15.0 * u(),
        ]));
    }
    let library = Polynomial {
        degree,
        include_bias: true,
        interaction_only: false,
    };
    let features = Features::from_library(&library, 6).unwrap();
    let psi = features.eval(x.view()).unwrap();
    // Each target: the constant, its own input and four more random terms, each contributing
    // 1–20 target units (coefficient c/rms(ψ_j)), plus noise of 0.05.
    let n = features.n_terms();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7a4e);
    let mut phi = Array2::<f64>::zeros((n, TARGETS));
    for t in 0..TARGETS {
        let mut terms = vec![0, 1 + t];
        terms.extend((0..4).map(|_| rng.random_range(1..n)));
        for j in terms {
            let rms = (psi.column(j).dot(&psi.column(j)) / ROWS as f64).sqrt();
            let c = rng.random_range(1.0..20.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            phi[(j, t)] = c / rms;
        }
    }
    let noise = Normal::new(0.0, 0.05).unwrap();
    let mut y = psi.dot(&phi);
    y.mapv_inplace(|v| v + noise.sample(&mut rng));
    PoseData {
        features,
        x,
        y,
        psi,
    }
}

fn roll_mode(i: u8) -> Roll {
    [Roll::NearZero, Roll::Near170, Roll::Wrapped][usize::from(i % 3)]
}

fn norms(psi: &Array2<f64>) -> Vec<f64> {
    psi.columns()
        .into_iter()
        .map(|c| c.dot(&c).sqrt())
        .collect()
}

/// Least squares `min ‖A·z − b‖` on the materialised columns `cols` of `psi`, each scaled by
/// `scale[c]`, with `√α·I` rows under them when `alpha > 0` — faer's column-pivoted QR.
fn qr_reference(
    psi: &Array2<f64>,
    b: ArrayView1<'_, f64>,
    cols: &[usize],
    scale: &[f64],
    alpha: f64,
) -> Vec<f64> {
    let (m, k) = (psi.nrows(), cols.len());
    let extra = if alpha > 0.0 { k } else { 0 };
    let a = Mat::from_fn(m + extra, k, |i, c| {
        if i < m {
            psi[(i, cols[c])] * scale[c]
        } else if i - m == c {
            alpha.sqrt()
        } else {
            0.0
        }
    });
    let rhs = Mat::from_fn(m + extra, 1, |i, _| if i < m { b[i] } else { 0.0 });
    let z = a.col_piv_qr().solve_lstsq(rhs);
    (0..k).map(|c| z[(c, 0)] * scale[c]).collect()
}

/// Asserts `got ≈ want` (full coefficient vectors in the user's units) in equilibrated units:
/// `|got_j − want_j|·‖ψ_j‖ ≤ tol·‖(want_j·‖ψ_j‖)_j‖`.
fn assert_equilibrated_close(
    got: ArrayView1<'_, f64>,
    want: &[f64],
    norms: &[f64],
    tol: f64,
    what: &str,
) {
    let scale = want
        .iter()
        .zip(norms)
        .map(|(w, n)| (w * n).powi(2))
        .sum::<f64>()
        .sqrt()
        .max(1e-300);
    for (j, ((g, w), n)) in got.iter().zip(want).zip(norms).enumerate() {
        let err = (g - w).abs() * n / scale;
        assert!(
            err <= tol,
            "{what}: term {j}: {g} vs {w} (error {err:e} of the norm)"
        );
    }
}

/// STLSQ by the module's definition, every least-squares solve by QR on the materialised
/// columns: the final support, coefficients and number of solves, or `None` when some
/// coefficient of some pass lies within 10⁻⁶ (in equilibrated units) of the threshold, where
/// any two correct implementations may decide differently.
fn reference_stlsq(
    data: &PoseData,
    t: usize,
    lambda: f64,
    normalize: bool,
) -> Option<(Vec<usize>, Vec<f64>, usize)> {
    let norms = norms(&data.psi);
    let n = norms.len();
    let weight = |j: usize| if normalize { norms[j] } else { 1.0 };
    let solve =
        |s: &[usize]| qr_reference(&data.psi, data.y.column(t), s, &vec![1.0; s.len()], 0.0);
    let mut support: Vec<usize> = (0..n).collect();
    let mut coef = solve(&support);
    let mut solves = 1;
    for _ in 0..sins_solvers::stlsq::DEFAULT_MAX_ITER {
        let size: f64 = support
            .iter()
            .zip(&coef)
            .map(|(&j, c)| (c * norms[j]).powi(2))
            .sum::<f64>()
            .sqrt();
        let knife_edge = support.iter().zip(&coef).any(|(&j, c)| {
            ((c * weight(j)).abs() - lambda).abs() * norms[j] / weight(j) <= 1e-6 * size
        });
        if knife_edge {
            return None;
        }
        let kept: Vec<usize> = support
            .iter()
            .zip(&coef)
            .filter(|(j, c)| (*c * weight(**j)).abs() >= lambda)
            .map(|(&j, _)| j)
            .collect();
        if kept.len() == support.len() {
            break;
        }
        support = kept;
        if support.is_empty() {
            coef.clear();
            break;
        }
        coef = solve(&support);
        solves += 1;
    }
    let mut full = vec![0.0; n];
    for (&j, &c) in support.iter().zip(&coef) {
        full[j] = c;
    }
    Some((support, full, solves))
}

fn support_of(sol: &Solution, t: usize) -> Vec<usize> {
    (0..sol.support.nrows())
        .filter(|&j| sol.support[(j, t)])
        .collect()
}

proptest! {
    #![proptest_config(config())]

    /// STLSQ equals STLSQ-by-QR on Ψ: same supports and solve counts, coefficients to 1e-7 of
    /// their norm; degree 3 takes the reported QR fallback.
    #[test]
    fn stlsq_equals_qr_stlsq_on_psi(
        seed in any::<u64>(), roll in 0u8..3, metres in any::<bool>(), normalize in any::<bool>(),
        degree in 2u32..=3, log_lambda in -1.0f64..1.0,
    ) {
        let data = pose_data(seed, roll_mode(roll), metres, degree);
        // λ spans the planted coefficients: 10⁻⁴·10^(±1) raw (they range from ~10⁻⁶ for x² to
        // ~20 for the constant), 10²·10^(±1) on unit-norm columns (planted ≈ 45–900).
        let lambda = 10f64.powf(log_lambda) * if normalize { 100.0 } else { 1e-4 };
        let problem = LinearProblem::new(&data.features, data.x.view(), data.y.view()).unwrap();
        let sol = StlsqParams::new(lambda).normalize(normalize).check().unwrap().solve(&problem).unwrap();
        let norms = norms(&data.psi);
        for t in 0..TARGETS {
            let Some((support, coef, solves)) = reference_stlsq(&data, t, lambda, normalize) else {
                continue;
            };
            prop_assert_eq!(&support_of(&sol, t), &support, "target {}", t);
            prop_assert_eq!(sol.iterations[t], solves);
            assert_equilibrated_close(sol.coefficients.column(t), &coef, &norms, 1e-7, "STLSQ");
            if support.is_empty() {
                let eliminated = sol.diagnostics.iter().any(
                    |d| matches!(d, Diagnostic::AllTermsEliminated { target, .. } if *target == t),
                );
                prop_assert!(eliminated);
            }
        }
        // With roll near 170° (±8°), the full degree-3 support is beyond Cholesky (estimated
        // rcond ~4e-13): the QR fallback made the decisions checked above.
        if degree == 3 && matches!(roll_mode(roll), Roll::Near170) {
            prop_assert!(
                sol.diagnostics.iter().any(|d| matches!(d, Diagnostic::IllConditioned { fallback, .. } if fallback == "column-pivoted QR on Ψ")),
                "{:?}", sol.diagnostics
            );
        }
    }

    /// OLS and ridge equal QR on `[Ψ·D; √α·I]` (D = I, or the unit-norm scaling).
    #[test]
    fn ols_and_ridge_equal_qr_on_psi(
        seed in any::<u64>(), roll in 0u8..3, metres in any::<bool>(), normalize in any::<bool>(),
        degree in 2u32..=3, ridge in any::<bool>(), log_alpha in -4.0f64..2.0,
    ) {
        let data = pose_data(seed, roll_mode(roll), metres, degree);
        let alpha = if ridge { 10f64.powf(log_alpha) } else { 0.0 };
        let problem = LinearProblem::new(&data.features, data.x.view(), data.y.view()).unwrap();
        let sol = OlsParams::ridge(alpha).normalize(normalize).check().unwrap().solve(&problem).unwrap();
        let norms = norms(&data.psi);
        let all: Vec<usize> = (0..norms.len()).collect();
        let scale: Vec<f64> = norms.iter().map(|n| if normalize { 1.0 / n } else { 1.0 }).collect();
        for t in 0..TARGETS {
            let want = qr_reference(&data.psi, data.y.column(t), &all, &scale, alpha);
            assert_equilibrated_close(sol.coefficients.column(t), &want, &norms, 1e-7, "OLS/ridge");
        }
        prop_assert!(sol.support.iter().all(|&s| s));
    }

    /// The LASSO's solution is certified on the materialised, two-pass-centred Ψ: on its support
    /// and signs, the KKT equations solved by QR give its coefficients, every zero satisfies
    /// `|ψ_cjᵀ r|/m ≤ α·w_j`, every sign agrees, and the intercept is ȳ − ψ̄ᵀφ.
    #[test]
    fn lasso_is_certified_on_centred_psi(
        seed in any::<u64>(), roll in 0u8..3, metres in any::<bool>(), normalize in any::<bool>(),
        frac in 0.001f64..0.3, clarabel in any::<bool>(),
    ) {
        let data = pose_data(seed, roll_mode(roll), metres, 2);
        let m = ROWS as f64;
        let norms = norms(&data.psi);
        let n = norms.len();
        // Two-pass centring of the penalised columns (1..n) and the targets.
        let cols: Vec<usize> = (1..n).collect();
        let psi_p = data.psi.select(Axis(1), &cols);
        let mean = psi_p.mean_axis(Axis(0)).unwrap();
        let pc = &psi_p - &mean;
        let ymean = data.y.mean_axis(Axis(0)).unwrap();
        let yc = &data.y - &ymean;
        let sd: Vec<f64> = pc.columns().into_iter().map(|c| (c.dot(&c) / m).sqrt()).collect();
        // Penalty weights: α·w_j·|φ_j|, w_j = ‖ψ_j‖ on unit-norm columns.
        let w: Vec<f64> = cols.iter().map(|&j| if normalize { norms[j] } else { 1.0 }).collect();
        let alpha_max = (0..TARGETS)
            .map(|t| (0..cols.len()).map(|i| (pc.column(i).dot(&yc.column(t)) / m / w[i]).abs()).fold(0.0, f64::max))
            .fold(f64::INFINITY, f64::min);
        let alpha = frac * alpha_max;
        let method = if clarabel { LassoMethod::Clarabel } else { LassoMethod::CoordinateDescent };
        let problem = LinearProblem::new(&data.features, data.x.view(), data.y.view()).unwrap();
        let sol = LassoParams::new(alpha).method(method).normalize(normalize).check().unwrap().solve(&problem).unwrap();
        prop_assert!(sol.converged.iter().all(|&c| c), "{:?}", sol.diagnostics);
        for t in 0..TARGETS {
            let phi: Vec<f64> = cols.iter().map(|&j| sol.coefficients[(j, t)]).collect();
            let active: Vec<usize> = (0..cols.len()).filter(|&i| phi[i] != 0.0).collect();
            prop_assert_eq!(active.iter().map(|&i| sol.support[(cols[i], t)]).filter(|&s| s).count(), active.len());
            // KKT on the active set: Pc_Sᵀ(yc − Pc_S φ_S)/m = α·w_S∘σ_S, i.e. the least squares of
            // [Pc_S; 0]·φ = [yc; …] shifted: φ_S = φ_ls − m·α·(Pc_SᵀPc_S)⁻¹(w∘σ). Solve both parts
            // by QR on the centred columns, in standardised units (columns / sd).
            let k = active.len();
            let a = Mat::from_fn(ROWS, k, |r, c| pc[(r, active[c])] / sd[active[c]]);
            let qr = a.qr();
            let rhs = Mat::from_fn(ROWS, 1, |r, _| yc[(r, t)]);
            let ls = qr.solve_lstsq(rhs);
            let r_factor = qr.R();
            // (RᵀR)⁻¹ v: forward with Rᵀ, back with R.
            let mut v: Vec<f64> = active.iter().map(|&i| m * alpha * w[i] / sd[i] * phi[i].signum()).collect();
            for i in 0..k {
                let s: f64 = (0..i).map(|j| r_factor[(j, i)] * v[j]).sum();
                v[i] = (v[i] - s) / r_factor[(i, i)];
            }
            for i in (0..k).rev() {
                let s: f64 = (i + 1..k).map(|j| r_factor[(i, j)] * v[j]).sum();
                v[i] = (v[i] - s) / r_factor[(i, i)];
            }
            let theta_ref: Vec<f64> = (0..k).map(|c| ls[(c, 0)] - v[c]).collect();
            let size = theta_ref.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
            for (c, &i) in active.iter().enumerate() {
                let theta = phi[i] * sd[i];
                prop_assert!((theta - theta_ref[c]).abs() <= 1e-7 * size,
                    "target {} term {}: θ {} vs {}", t, cols[i], theta, theta_ref[c]);
                prop_assert!(theta_ref[c].signum() == phi[i].signum(), "sign of term {}", cols[i]);
            }
            // Zeros: the correlation with the residual within α·w_j (plus the solver's KKT
            // tolerance, 1e-9 of the target's spread in standardised units, with room).
            let resid: Vec<f64> = (0..ROWS)
                .map(|r| yc[(r, t)] - active.iter().map(|&i| pc[(r, i)] * phi[i]).sum::<f64>())
                .collect();
            let y_sd = (yc.column(t).dot(&yc.column(t)) / m).sqrt();
            for i in (0..cols.len()).filter(|&i| phi[i] == 0.0) {
                let g = pc.column(i).iter().zip(&resid).map(|(a, b)| a * b).sum::<f64>() / m;
                prop_assert!(g.abs() <= alpha * w[i] * (1.0 + 1e-7) + 1e-7 * y_sd * sd[i],
                    "zero term {}: |g| {} > α·w {}", cols[i], g.abs(), alpha * w[i]);
            }
            let intercept = ymean[t] - (0..cols.len()).map(|i| mean[i] * phi[i]).sum::<f64>();
            prop_assert!((sol.coefficients[(0, t)] - intercept).abs() <= 1e-9 * (y_sd + ymean[t].abs()),
                "intercept {} vs {}", sol.coefficients[(0, t)], intercept);
        }
    }
}
