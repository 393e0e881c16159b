use super::*;
use crate::term::Term;
use ndarray::{Array2, s};
use proptest::prelude::*;

/// Every monomial of degree ≤ `degree` in `n_inputs` inputs, by degree, the constant first
/// (each degree's in lexicographic order: x0², x0x1, …, x1², …).
pub(super) fn polynomial(n_inputs: usize, degree: u32) -> Features {
    let mut terms = vec![Term::Constant];
    let mut last: Vec<Vec<u32>> = vec![vec![0; n_inputs]];
    for _ in 0..degree {
        let mut next = Vec::new();
        for p in &last {
            let from = p.iter().rposition(|&k| k > 0).unwrap_or(0);
            for i in from..n_inputs {
                let mut q = p.clone();
                q[i] += 1;
                next.push(q);
            }
        }
        terms.extend(next.iter().map(|p| {
            Term::Monomial {
                factors: (0..n_inputs)
                    .filter(|&i| p[i] > 0)
                    .map(|i| (i, p[i]))
                    .collect(),
            }
        }));
        last = next;
    }
    Features::new(terms, n_inputs).unwrap()
}

fn quadratic(n_inputs: usize) -> Features {
    polynomial(n_inputs, 2)
}

/// Positions near 1000 mm with a spread of ~10 mm (and drifting), an angle near 0: the
/// raw second moments of the products are ~10⁸ times their spread's.
fn offset_data(m: usize) -> (Array2<f64>, Array2<f64>) {
    let x = Array2::from_shape_fn((m, 3), |(i, j)| {
        let t = i as f64;
        [
            1000.0 + 10.0 * (t / 97.0).sin() + t * 1e-3,
            -1000.0 + 10.0 * (t / 31.0).cos(),
            5.0 * (t / 13.0).sin(),
        ][j]
    });
    let y = Array2::from_shape_fn((m, 2), |(i, t)| {
        1.001 * x[(i, t)] + 1e-4 * x[(i, 0)] * x[(i, 1)] + ((i * 7) % 11) as f64 * 0.01
    });
    (x, y)
}

/// Σ of `values` with Neumaier's compensation.
fn compensated(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut carry) = (0.0_f64, 0.0_f64);
    for v in values {
        let t = sum + v;
        carry += if sum.abs() >= v.abs() {
            (sum - t) + v
        } else {
            (v - t) + sum
        };
        sum = t;
    }
    sum + carry
}

/// The columns of `[Ψ | Y]`, materialised.
fn columns(f: &Features, x: &Array2<f64>, y: &Array2<f64>) -> Vec<Vec<f64>> {
    let psi = f.eval(x.view()).unwrap();
    psi.columns()
        .into_iter()
        .chain(y.columns())
        .map(|c| c.to_vec())
        .collect()
}

/// Entry (i, j) of `[Ψ | Y]`'s centred moments from `ne`, either block.
fn centred_entry(ne: &NormalEquations, i: usize, j: usize) -> f64 {
    let n = ne.n_terms();
    match (i < n, j < n) {
        (true, true) => ne.centered_gram()[(i, j)],
        (true, false) => ne.centered_xty()[(i, j - n)],
        (false, true) => ne.centered_xty()[(j, i - n)],
        (false, false) => ne.centered_yty()[i - n],
    }
}

/// Entry (i, j) of `[Ψ | Y]`'s raw moments from `ne` (the targets' diagonal only).
fn raw_entry(ne: &NormalEquations, i: usize, j: usize) -> f64 {
    let n = ne.n_terms();
    match (i < n, j < n) {
        (true, true) => ne.gram()[(i, j)],
        (true, false) => ne.xty()[(i, j - n)],
        (false, true) => ne.xty()[(j, i - n)],
        (false, false) => ne.yty()[i - n],
    }
}

/// The pairs (i, j) of `[Ψ | Y]` that the normal equations hold.
fn entries(ne: &NormalEquations) -> impl Iterator<Item = (usize, usize)> {
    let (n, k) = (ne.n_terms(), ne.n_targets());
    (0..n + k).flat_map(move |i| {
        (0..n + k)
            .map(move |j| (i, j))
            .filter(move |&(i, j)| i < n || j < n || i == j)
    })
}

/// The largest difference of every sum between `a` and `b`, relative to the scale of the
/// entry (√(M_ii·M_jj) for centred moments, √(G_ii·G_jj) for raw ones, |mean| or the spread
/// for means).
fn worst_difference(a: &NormalEquations, b: &NormalEquations) -> f64 {
    assert_eq!((a.n_rows(), a.n_terms()), (b.n_rows(), b.n_terms()));
    let mut worst = 0.0_f64;
    for (i, j) in entries(a) {
        let c = (centred_entry(b, i, i) * centred_entry(b, j, j)).sqrt();
        if c > 0.0 {
            worst = worst.max((centred_entry(a, i, j) - centred_entry(b, i, j)).abs() / c);
        } else {
            assert_eq!(
                centred_entry(a, i, j),
                0.0,
                "the constant's centred {i},{j}"
            );
        }
        let r = (raw_entry(b, i, i) * raw_entry(b, j, j)).sqrt();
        worst = worst.max((raw_entry(a, i, j) - raw_entry(b, i, j)).abs() / r);
    }
    let m = a.n_rows() as f64;
    for (j, (ma, mb)) in a.means().iter().zip(b.means()).enumerate() {
        let spread = (b.centered_gram()[(j, j)] / m).sqrt();
        worst = worst.max((ma - mb).abs() / mb.abs().max(spread));
    }
    for (t, (ma, mb)) in a.target_means().iter().zip(b.target_means()).enumerate() {
        let spread = (b.centered_yty()[t] / m).sqrt();
        worst = worst.max((ma - mb).abs() / mb.abs().max(spread));
    }
    worst
}

/// `a` and `b` hold the same sums, bit for bit.
fn assert_same(a: &NormalEquations, b: &NormalEquations) {
    assert_eq!(a.n_rows(), b.n_rows());
    assert_eq!(a.gram(), b.gram());
    assert_eq!(a.xty(), b.xty());
    assert_eq!(a.yty(), b.yty());
    assert_eq!(a.centered_gram(), b.centered_gram());
    assert_eq!(a.centered_xty(), b.centered_xty());
    assert_eq!(a.centered_yty(), b.centered_yty());
    assert_eq!(a.means(), b.means());
    assert_eq!(a.target_means(), b.target_means());
}

fn rows(a: &Array2<f64>, r: std::ops::Range<usize>) -> ArrayView2<'_, f64> {
    a.slice(s![r, ..])
}

/// Accumulators of the consecutive row ranges cut at `cuts` (sorted, within 0..=m).
fn parts(f: &Features, x: &Array2<f64>, y: &Array2<f64>, cuts: &[usize]) -> Vec<GramAccumulator> {
    let bounds: Vec<usize> = std::iter::once(0)
        .chain(cuts.iter().copied())
        .chain(std::iter::once(x.nrows()))
        .collect();
    bounds
        .windows(2)
        .map(|w| {
            let mut acc = GramAccumulator::for_features(f, y.ncols()).unwrap();
            acc.push(f, rows(x, w[0]..w[1]), rows(y, w[0]..w[1]))
                .unwrap();
            acc
        })
        .collect()
}

#[test]
fn centred_moments_match_a_compensated_two_pass_reference_after_merges() {
    // The paper's kind of library, a cubic one (moments shared up to degree 6) and one no
    // moment is shared in (x0² before x0: not formed from earlier columns).
    let mut reordered = quadratic(3).terms().to_vec();
    reordered.swap(1, 4);
    for f in [
        quadratic(3),
        polynomial(3, 3),
        Features::new(reordered, 3).unwrap(),
    ] {
        against_the_reference(&f);
    }
}

fn against_the_reference(f: &Features) {
    let (x, y) = offset_data(5000);
    let f = f.clone();
    let cols = columns(&f, &x, &y);
    let m = x.nrows() as f64;
    let means: Vec<f64> = cols
        .iter()
        .map(|c| compensated(c.iter().copied()) / m)
        .collect();
    let moment = |i: usize, j: usize| {
        compensated(
            cols[i]
                .iter()
                .zip(&cols[j])
                .map(|(a, b)| (a - means[i]) * (b - means[j])),
        )
    };
    let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    // Seven parts of uneven sizes merged out of order: the last first, then the rest.
    let mut p = parts(&f, &x, &y, &[3, 700, 701, 2048, 3333, 4999]);
    let mut merged = p.pop().unwrap();
    for part in p.iter().rev() {
        merged.merge(part).unwrap();
    }
    let merged = merged.finish().unwrap();
    for ne in [&once, &merged] {
        let mut worst = 0.0_f64;
        for (i, j) in entries(ne) {
            let reference = if i == 0 || j == 0 { 0.0 } else { moment(i, j) };
            let scale = (moment(i, i) * moment(j, j)).sqrt().max(f64::MIN_POSITIVE);
            worst = worst.max((centred_entry(ne, i, j) - reference).abs() / scale);
        }
        // ε·|μ|/σ ≈ 2e-16·10⁶/10⁴ for the products of positions, formed as columns: ~1e-14
        // at worst; measured, a few ε either way (about the inputs' shift 3.6e-16 and
        // 9.4e-16, once and merged; about the columns' 3.7e-16 and 8.3e-16).
        assert!(worst < 1e-11, "centred moments off by {worst:e}");
        for (j, mean) in ne.means().iter().enumerate() {
            // Relative to the mean or, where it is small against the column's spread (x0²·x2
            // with x2 about 0), to the spread.
            let spread = (moment(j, j) / m).sqrt();
            let error = (mean - means[j]).abs() / means[j].abs().max(spread).max(1.0);
            // Summation over 5000 rows: a few ε·√m.
            assert!(error < 1e-13, "mean {j} off by {error:e}");
        }
    }
    assert!(worst_difference(&merged, &once) < 1e-12);
}

#[test]
fn finish_leaves_the_sums_to_extend() {
    // An expanding window: finish after 2000 rows, push the next 1000, finish again.
    let (x, y) = offset_data(3000);
    let f = quadratic(3);
    let mut acc = GramAccumulator::for_features(&f, 2).unwrap();
    acc.push(&f, rows(&x, 0..2000), rows(&y, 0..2000)).unwrap();
    let first = acc.finish().unwrap();
    acc.push(&f, rows(&x, 2000..3000), rows(&y, 2000..3000))
        .unwrap();
    let second = acc.finish().unwrap();
    assert_eq!(first.n_rows(), 2000);
    let head = NormalEquations::accumulate(&f, rows(&x, 0..2000), rows(&y, 0..2000)).unwrap();
    assert_eq!(first.gram(), head.gram());
    let all = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    // Rows 1536..2000 waited for the next push to complete their block: the same blocks and
    // chunks as one push of all rows, so the same sums bit for bit.
    assert_same(&second, &all);
    assert_eq!(acc.n_rows(), 3000);
}

#[test]
fn the_design_path_equals_the_features_path() {
    let (x, y) = offset_data(1500);
    let f = quadratic(3);
    let psi = f.eval(x.view()).unwrap();
    let by_features = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    let by_design = NormalEquations::from_design(psi.view(), y.view()).unwrap();
    assert!(worst_difference(&by_design, &by_features) < 1e-12);
    // The design's constant column can serve as the ones.
    let mut acc = GramAccumulator::new(f.n_terms(), 2, Some(0)).unwrap();
    acc.push_design(psi.view(), y.view()).unwrap();
    assert!(worst_difference(&acc.finish().unwrap(), &by_features) < 1e-12);
}

#[test]
fn rows_of_a_design_extend_sums_begun_from_inputs() {
    // A push of inputs that ends inside a chunk and a block, then the next rows as a design
    // (no moments shared): the open sums are carried to the columns' shift and extended.
    let (x, y) = offset_data(PARALLEL_CHUNK_ROWS + 1500);
    let f = quadratic(3);
    let psi = f.eval(x.view()).unwrap();
    let cut = PARALLEL_CHUNK_ROWS + 700;
    let mut acc = GramAccumulator::for_features(&f, 2).unwrap();
    acc.push(&f, rows(&x, 0..cut), rows(&y, 0..cut)).unwrap();
    let m = x.nrows();
    acc.push_design(rows(&psi, cut..m), rows(&y, cut..m))
        .unwrap();
    let all = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();
    assert!(worst_difference(&acc.finish().unwrap(), &all) < 1e-12);
}

#[test]
fn parallel_accumulation_does_not_depend_on_the_thread_count() {
    // Whole chunks, a partial one and pending rows; pushed whole, and in pieces that start
    // inside chunks and blocks.
    let m = 3 * PARALLEL_CHUNK_ROWS + 700;
    let (x, y) = offset_data(m);
    let f = quadratic(3);
    let in_pool = |threads: usize, cuts: &[usize], wave_bytes: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut acc = GramAccumulator::for_features(&f, 2)
                .unwrap()
                .with_wave_bytes(wave_bytes);
            let mut start = 0;
            for &cut in cuts.iter().chain(std::iter::once(&m)) {
                acc.push(&f, rows(&x, start..cut), rows(&y, start..cut))
                    .unwrap();
                start = cut;
            }
            acc.finish().unwrap()
        })
    };
    let one = in_pool(1, &[], usize::MAX);
    // A wave budget of one byte: the chunks summed a thread's worth at a time.
    for (threads, cuts, wave_bytes) in [
        (3, &[][..], usize::MAX),
        (2, &[100, PARALLEL_CHUNK_ROWS + 1, m - 5][..], usize::MAX),
        (2, &[][..], 1),
        (1, &[][..], 1),
    ] {
        assert_same(&one, &in_pool(threads, cuts, wave_bytes));
    }
    assert_same(
        &one,
        &NormalEquations::accumulate(&f, x.view(), y.view()).unwrap(),
    );
}

#[test]
fn bad_shapes_and_constants_are_refused_naming_what_is_wrong() {
    let f = quadratic(2);
    let x = Array2::<f64>::ones((4, 2));
    let y = Array2::<f64>::ones((4, 1));
    let e = GramAccumulator::new(3, 1, Some(3)).unwrap_err().to_string();
    assert!(e.contains("`constant`") && e.contains("n_terms = 3"), "{e}");
    let mut acc = GramAccumulator::for_features(&f, 1).unwrap();
    let e = acc.finish().unwrap_err().to_string();
    assert!(e.contains("no data rows"), "{e}");
    let e = acc
        .push(&quadratic(3), x.view(), y.view())
        .unwrap_err()
        .to_string();
    assert!(e.contains("6 terms but the library has 10"), "{e}");
    let e = acc
        .push(&f, x.view(), Array2::ones((4, 2)).view())
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 targets but the data have 2"), "{e}");
    let e = acc
        .push(&f, x.view(), Array2::ones((3, 1)).view())
        .unwrap_err()
        .to_string();
    assert!(e.contains("4 rows but targets have 3"), "{e}");
    let mut psi = f.eval(x.view()).unwrap();
    psi[(2, 0)] = 0.5;
    let e = acc
        .push_design(psi.view(), y.view())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`psi`") && e.contains("row 2, column 0"), "{e}");
    let other = GramAccumulator::new(6, 1, None).unwrap();
    let e = acc.merge(&other).unwrap_err().to_string();
    assert!(e.contains("cannot merge"), "{e}");
    // The library's constant must be where the accumulator takes it.
    let mut acc = GramAccumulator::new(6, 1, Some(1)).unwrap();
    let e = acc.push(&f, x.view(), y.view()).unwrap_err().to_string();
    assert!(e.contains("term 1 is not constant"), "{e}");
}

/// Rows for the property below: two whole chunks, a partial one and pending rows.
const ROWS: usize = 2 * PARALLEL_CHUNK_ROWS + 900;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Pushing all rows at once and pushing them in pieces cut anywhere give the same sums bit
    /// for bit; merging the pieces' accumulators in any order agrees to 1e-12 relative.
    #[test]
    fn pushes_and_merges_in_any_order_agree(
        mut cuts in proptest::collection::vec(0usize..=ROWS, 0..6),
        order_seed in any::<u64>(),
    ) {
        let (x, y) = offset_data(ROWS);
        let f = quadratic(3);
        cuts.sort_unstable();
        let once = NormalEquations::accumulate(&f, x.view(), y.view()).unwrap();

        let mut pushed = GramAccumulator::for_features(&f, 2).unwrap();
        let mut start = 0;
        for &cut in cuts.iter().chain(std::iter::once(&ROWS)) {
            pushed.push(&f, rows(&x, start..cut), rows(&y, start..cut)).unwrap();
            start = cut;
        }
        let pushed = pushed.finish().unwrap();
        assert_same(&pushed, &once);

        // The parts in an order drawn from the seed (a deterministic shuffle).
        let mut p = parts(&f, &x, &y, &cuts);
        let mut state = order_seed | 1;
        for i in (1..p.len()).rev() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            p.swap(i, (state % (i as u64 + 1)) as usize);
        }
        let mut merged = GramAccumulator::for_features(&f, 2).unwrap();
        for part in &p {
            merged.merge(part).unwrap();
        }
        let merged = merged.finish().unwrap();
        prop_assert!(worst_difference(&merged, &once) < 1e-12);
    }
}

#[test]
fn the_helpers_counted_ahead_are_those_a_first_push_sums_with() {
    // keep_awake is told this count before the push; a wrong count either spins workers for
    // nothing (small fits) or leaves one to park.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    pool.install(|| {
        for rows in [
            0, 1, 511, 512, 4095, 4096, 4607, 4608, 8192, 8704, 44_485, 100_000,
        ] {
            assert_eq!(
                helpers_for(rows),
                helpers(chunks(0, rows).len()),
                "{rows} rows"
            );
        }
        assert_eq!(helpers_for(4096 + 511), 0);
        assert_eq!(helpers_for(4096 + 512), 1);
        assert_eq!(helpers_for(44_485), 2);
    });
}
