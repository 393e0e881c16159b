//! A Cholesky factor of a principal submatrix that follows the submatrix as its index set
//! changes one index at a time, for active-set methods whose pattern gains or loses a term per
//! step.
//!
//! With `A_MM = L·Lᵀ` for the members M (in the order they joined):
//! - **adding** index j borders the factor with one row, `L·l = A_Mj` and
//!   `λ = √(A_jj − lᵀl)`: one forward substitution, O(k²);
//! - **removing** the member at position r leaves the rows above it alone, drops row and column
//!   r, and turns the trailing block `L₃₃` into the factor of `L₃₃L₃₃ᵀ + l₃₂l₃₂ᵀ` (what column r
//!   contributed to those rows): a rank-one *update*, never a downdate, so Givens rotations do
//!   it stably in O((k − r)·k).
//!
//! A from-scratch factorisation of a k-member set costs O(k³); adding members one by one in
//! index order is that same factorisation (the bordered, row-by-row Cholesky, with the same
//! arithmetic as a left-looking one).

/// The Cholesky factor of `A_MM` for a changing member set M ⊂ {0, …, n − 1} (see the
/// [module documentation](self)), in buffers allocated once for n indices.
#[derive(Debug, Clone)]
pub(crate) struct IncrementalCholesky {
    /// Row-major lower factor with row stride n: row a holds `L[a, 0..=a]`, so adding a row
    /// moves nothing.
    l: Vec<f64>,
    /// The members' indices in factor order.
    members: Vec<usize>,
    /// Whether each index is a member.
    is_member: Vec<bool>,
    /// A removal's Givens rotations (cos, sin), one per row after the removed one.
    rotations: Vec<(f64, f64)>,
}

impl IncrementalCholesky {
    /// An empty factor for submatrices of an `n × n` matrix.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            l: vec![0.0; n * n],
            members: Vec::with_capacity(n),
            is_member: vec![false; n],
            rotations: vec![(1.0, 0.0); n],
        }
    }

    fn stride(&self) -> usize {
        self.is_member.len()
    }

    /// The members' indices, in factor order: entry a of a vector [`solve_in_place`] takes
    /// belongs to index `members()[a]`.
    ///
    /// [`solve_in_place`]: Self::solve_in_place
    pub(crate) fn members(&self) -> &[usize] {
        &self.members
    }

    /// Whether index `j` is a member.
    pub(crate) fn contains(&self, j: usize) -> bool {
        self.is_member[j]
    }

    /// Makes this factor a copy of `other`, a factor for the same n, without allocating.
    pub(crate) fn copy_from(&mut self, other: &Self) {
        debug_assert_eq!(self.stride(), other.stride());
        let used = other.members.len() * other.stride();
        self.l[..used].copy_from_slice(&other.l[..used]);
        self.members.clone_from(&other.members);
        self.is_member.copy_from_slice(&other.is_member);
    }

    /// Removes every member.
    pub(crate) fn clear(&mut self) {
        for &j in &self.members {
            self.is_member[j] = false;
        }
        self.members.clear();
    }

    /// Adds index `j` (not a member) as the last member, `entry(i)` giving `A_ij` for every
    /// member i and for i = j. Returns `false`, and leaves the factor as it was, when
    /// `A_MM` with j added is not positive definite (a non-positive or non-finite pivot).
    pub(crate) fn push(&mut self, j: usize, entry: impl Fn(usize) -> f64) -> bool {
        debug_assert!(!self.is_member[j], "index {j} is already a member");
        let (k, n) = (self.members.len(), self.stride());
        let (done, rest) = self.l.split_at_mut(k * n);
        let row = &mut rest[..=k];
        // Forward substitution L·l = A_Mj, row by row on contiguous slices.
        for (b, &i) in self.members.iter().enumerate() {
            let above = &done[b * n..=b * n + b];
            row[b] = (entry(i) - dot(&row[..b], &above[..b])) / above[b];
        }
        let pivot = entry(j) - dot(&row[..k], &row[..k]);
        if !pivot.is_finite() || pivot <= 0.0 {
            return false;
        }
        row[k] = pivot.sqrt();
        self.members.push(j);
        self.is_member[j] = true;
        true
    }

    /// Removes the member at position `r` of [`members`](Self::members) (the later members
    /// move up one place) and updates the factor to the remaining submatrix.
    pub(crate) fn remove(&mut self, r: usize) {
        let (k, n) = (self.members.len(), self.stride());
        // Row-oriented Givens update of the trailing block by x = L[r+1.., r]: each later row a
        // applies the rotations of the rows between r and a to (L[a, b], x_a), then yields the
        // rotation that zeroes its x_a against its diagonal. The same arithmetic as the usual
        // column sweep, with every access to L contiguous.
        for a in r + 1..k {
            let row = &mut self.l[a * n..a * n + a + 1];
            let mut xa = row[r];
            for (lab, &(c, s)) in row[r + 1..a].iter_mut().zip(&self.rotations[r + 1..a]) {
                let old = *lab;
                *lab = c * old + s * xa;
                xa = c * xa - s * old;
            }
            let diag = row[a];
            // |L_ab| ≤ √A_aa, so the squares overflow only for entries beyond 1e154.
            let radius = (diag * diag + xa * xa).sqrt();
            row[a] = radius;
            self.rotations[a] = (diag / radius, xa / radius);
        }
        // Close the gap: later rows move up a row, their columns after r left one place.
        for a in r + 1..k {
            let (from, to) = (a * n, (a - 1) * n);
            self.l.copy_within(from..from + r, to);
            self.l.copy_within(from + r + 1..from + a + 1, to + r);
        }
        let j = self.members.remove(r);
        self.is_member[j] = false;
    }

    /// Solves `A_MM·z = b` in place, `b` (and z) indexed in factor order.
    pub(crate) fn solve_in_place(&self, b: &mut [f64]) {
        let (k, n) = (self.members.len(), self.stride());
        debug_assert_eq!(b.len(), k);
        for i in 0..k {
            let row = &self.l[i * n..=i * n + i];
            b[i] = (b[i] - dot(&row[..i], &b[..i])) / row[i];
        }
        // Lᵀ's columns are L's rows: the backward sweep subtracts row i times z_i from the
        // entries above it (an axpy on contiguous memory, each entry independent) instead of
        // walking L's columns with a stride of n in one chain of dependent subtractions.
        for i in (0..k).rev() {
            let row = &self.l[i * n..=i * n + i];
            b[i] /= row[i];
            let zi = b[i];
            for (bm, &lim) in b[..i].iter_mut().zip(&row[..i]) {
                *bm -= lim * zi;
            }
        }
    }
}

/// `Σ a_i·b_i` with four independent partial sums: the forward substitutions are chains of
/// these dot products, and one running sum would wait out a floating-point add's latency per
/// term instead of letting the terms vectorise.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(u, v)| u * v)
        .sum();
    let mut acc = [0.0; 4];
    for (u, v) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += u[l] * v[l];
        }
    }
    (acc[0] + acc[2]) + (acc[1] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use faer::Mat;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::IncrementalCholesky;
    use crate::linalg::cholesky::factor_in_place;

    /// A random symmetric positive definite n × n matrix with unit diagonal and off-diagonal
    /// correlations up to `rho` in size (a correlation matrix of n random vectors mixed with
    /// the identity), conditioned like the LASSO's Gram matrices of few correlated columns.
    fn correlation_matrix(n: usize, rho: f64, rng: &mut ChaCha8Rng) -> Mat<f64> {
        let b = Mat::<f64>::from_fn(n, n + 3, |_, _| rng.random_range(-1.0..1.0));
        let g = &b * b.transpose();
        let d: Vec<f64> = (0..n).map(|i| g[(i, i)].sqrt()).collect();
        Mat::from_fn(n, n, |i, j| {
            if i == j {
                1.0
            } else {
                rho * g[(i, j)] / (d[i] * d[j])
            }
        })
    }

    /// The largest difference between the incremental factor and a from-scratch (right-looking)
    /// factorisation of `A_MM` in the same member order.
    fn distance_to_fresh_factor(f: &IncrementalCholesky, a: &Mat<f64>) -> f64 {
        let m = f.members();
        let mut fresh = Mat::from_fn(m.len(), m.len(), |i, j| a[(m[i], m[j])]);
        assert!(factor_in_place(&mut fresh), "A_MM is positive definite");
        let n = f.stride();
        let mut worst = 0.0_f64;
        for i in 0..m.len() {
            for j in 0..=i {
                worst = worst.max((f.l[i * n + j] - fresh[(i, j)]).abs());
            }
        }
        worst
    }

    /// Applies `ops` to an empty factor of `a`: an index not yet a member joins, a member
    /// leaves (by its position). Returns the factor and its largest distance to a fresh one
    /// over the steps.
    fn follow(a: &Mat<f64>, ops: &[usize]) -> (IncrementalCholesky, f64) {
        let mut f = IncrementalCholesky::new(a.nrows());
        let mut worst = 0.0_f64;
        for &j in ops {
            if f.contains(j) {
                let r = f.members().iter().position(|&m| m == j).expect("member");
                f.remove(r);
            } else {
                assert!(f.push(j, |i| a[(i, j)]));
            }
            worst = worst.max(distance_to_fresh_factor(&f, a));
        }
        (f, worst)
    }

    #[test]
    fn factors_and_solves_a_known_matrix() {
        // A = [[4, 2], [2, 10]]: L = [[2, 0], [1, 3]], and A·[1, −1] = [2, −8].
        let a = Mat::from_fn(2, 2, |i, j| [[4.0, 2.0], [2.0, 10.0]][i][j]);
        let mut f = IncrementalCholesky::new(2);
        assert!(f.push(0, |i| a[(i, 0)]) && f.push(1, |i| a[(i, 1)]));
        assert_eq!(&f.l, &[2.0, 0.0, 1.0, 3.0]);
        let mut b = [2.0, -8.0];
        f.solve_in_place(&mut b);
        assert!(
            (b[0] - 1.0).abs() < 1e-15 && (b[1] + 1.0).abs() < 1e-15,
            "{b:?}"
        );
        // Removing member 0 leaves [[10]]: L = [[√10]].
        f.remove(0);
        assert_eq!(f.members(), [1]);
        assert!((f.l[0] - 10f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn rejects_a_dependent_index_and_keeps_the_factor() {
        // Columns 0 and 2 are equal: A_{0,2} is singular.
        let a = Mat::from_fn(3, 3, |i, j| {
            [[1.0, 0.5, 1.0], [0.5, 1.0, 0.5], [1.0, 0.5, 1.0]][i][j]
        });
        let mut f = IncrementalCholesky::new(3);
        assert!(f.push(0, |i| a[(i, 0)]) && f.push(1, |i| a[(i, 1)]));
        let before = f.l.clone();
        assert!(!f.push(2, |i| a[(i, 2)]));
        assert_eq!(f.members(), [0, 1]);
        assert!(!f.contains(2));
        assert_eq!(f.l[..5], before[..5]);
    }

    #[test]
    fn random_joins_and_leaves_match_a_fresh_factorisation() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for n in [1, 2, 5, 13, 28] {
            let a = correlation_matrix(n, 0.9, &mut rng);
            // Fill up in a shuffled order, then 200 random toggles.
            let mut ops: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                ops.swap(i, rng.random_range(0..=i));
            }
            ops.extend((0..200).map(|_| rng.random_range(0..n)));
            let (_, worst) = follow(&a, &ops);
            assert!(worst < 1e-12, "n = {n}: {worst:e}");
        }
    }

    #[test]
    fn clear_empties_the_member_set() {
        let a = Mat::<f64>::identity(3, 3);
        let mut f = IncrementalCholesky::new(3);
        assert!(f.push(2, |i| a[(i, 2)]) && f.push(0, |i| a[(i, 0)]));
        f.clear();
        assert!(f.members().is_empty() && !f.contains(0) && !f.contains(2));
        assert!(f.push(0, |i| a[(i, 0)]));
        assert_eq!(f.members(), [0]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Any sequence of joins and leaves on any well-posed correlation matrix keeps the
        /// factor equal to a fresh factorisation of the current submatrix, and its solve
        /// inverts that submatrix.
        #[test]
        fn tracks_any_sequence_of_joins_and_leaves(
            n in 1usize..20,
            seed in any::<u64>(),
            ops in prop::collection::vec(any::<prop::sample::Index>(), 1..120),
        ) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let a = correlation_matrix(n, 0.9, &mut rng);
            let ops: Vec<usize> = ops.iter().map(|i| i.index(n)).collect();
            let (f, worst) = follow(&a, &ops);
            prop_assert!(worst < 1e-12, "{worst:e}");
            let m = f.members().to_vec();
            let want: Vec<f64> = (0..m.len()).map(|i| 1.0 + i as f64).collect();
            let mut b: Vec<f64> = m
                .iter()
                .map(|&i| m.iter().zip(&want).map(|(&j, w)| a[(i, j)] * w).sum())
                .collect();
            f.solve_in_place(&mut b);
            for (got, w) in b.iter().zip(&want) {
                prop_assert!((got - w).abs() < 1e-10 * w, "{got} vs {w}");
            }
        }
    }
}
