//! [`SharedMoments`]: a polynomial library's Gram entries that are one moment, summed once.
//!
//! In ΨᵀΨ of a polynomial library the entry of two monomials is the moment of their product,
//! and products repeat: the paper's 28 terms make 406 entries of only 210 moments (degree ≤ 4
//! in 6 inputs). Summing each moment once needs the columns to be the monomials themselves —
//! but the kernel shifts every column by its mean ([`super::moments`]), and
//! `(x_a − s_a)(x_b − s_b)` is no moment of `x`. So the block is formed about a shift of the
//! *inputs* instead: `u = x − c` (c the first block's input means), columns `u^α` (the products
//! formed from shifted factors, unshifted themselves), targets shifted as before. Their sums `W`
//! share moments exactly, and the kernel sums one entry per moment ([`super::tiles`]).
//!
//! The sums are then carried, exactly up to rounding, to the accumulator's usual form about the
//! column shift `s_t = c^{α_t}`: `x^α − c^α = Σ_{0 < β ≤ α} C(α, β)·c^{α−β}·u^β` is a fixed
//! combination of the block's columns (every `u^β` is one: the library must be closed under
//! division), so `A = Lᵀ W L` for a sparse `L`. No large constant is cancelled on the way: `u`
//! is small, and `L` has no constant row (the `β = 0` term is what `s` removes), so `A` is made
//! of sums of the spread alone (measured as accurate as the column shift). The mean of the first block
//! about `s` is `mean(u^α)`-sized against the spread `|∂x^α/∂x|·σ`, so the bound of
//! [`super`] on the centring's cancellation holds within a small factor.

use super::tiles::TileList;
use crate::library::Features;
use crate::term::Term;

/// The moment sharing of one library and target count, for one tile shape.
#[derive(Debug, Clone)]
pub(in crate::problem::gram) struct SharedMoments {
    /// Columns of the block: Ψ's terms, then the targets (the ones are Ψ's constant).
    width: usize,
    /// Ψ's constant column.
    ones: usize,
    /// The terms' monomials.
    keys: Keys,
    /// The column of `x_i`, per input (`None` for an input no term reads).
    linear: Vec<Option<usize>>,
    /// `L` column by column: for column t, `x^α − c^α = Σ L_pt·u_p` as `(p, k)`, the
    /// coefficient `L_pt` being `coefficients[k]`; `(t, ·)` alone for the ones' and the
    /// targets' columns.
    expansion: Vec<Vec<(usize, usize)>>,
    /// The coefficients of `L`, `C(α, β)·c^{α−β}`, as `(C(α, β), α − β)`.
    coefficients: Vec<(f64, Monomial)>,
    /// For each entry `(i, j)` of the whole square (at `i + j·width`), the position in the lower
    /// triangle whose sum holds its moment.
    representative: Vec<u32>,
    /// The representatives, packed for the kernel.
    tiles: TileList,
}

impl SharedMoments {
    /// The sharing for `features` with `n_targets` targets and the kernel's tile `shape`, or
    /// `None` when the library is not polynomial in the way sharing needs: every term a
    /// monomial (one of them the constant), every monomial's divisors terms too, exactly the
    /// terms of degree ≥ 2 formed by the plan as products (`is_product`, per column), and few
    /// enough inputs, powers and terms to be keyed (see [`PAIR_BITS`]).
    pub fn new(
        features: &Features,
        n_targets: usize,
        is_product: &[bool],
        shape: (usize, usize),
    ) -> Option<Self> {
        let keys = Keys::new(features)?;
        let n = keys.of_term.len();
        let formed = (0..n).all(|t| {
            (keys.degree(keys.of_term[t]) >= 2) == is_product.get(t).copied().unwrap_or(false)
        });
        if !formed {
            return None;
        }
        let ones = keys.column(0)?;
        let linear = (0..keys.n_inputs)
            .map(|i| keys.column(keys.unit(i)))
            .collect();
        let width = n + n_targets;
        let mut coefficients = vec![(1.0, 0)];
        let mut expansion = Vec::with_capacity(width);
        let mut divisors = Vec::new();
        for (t, &alpha) in keys.of_term.iter().enumerate() {
            if t == ones {
                expansion.push(vec![(t, 0)]);
                continue;
            }
            keys.divisors_into(alpha, &mut divisors);
            let mut terms = Vec::with_capacity(divisors.len() - 1);
            for &beta in divisors.iter().filter(|&&beta| beta != 0) {
                coefficients.push((keys.binomial(alpha, beta), alpha - beta));
                terms.push((keys.column(beta)?, coefficients.len() - 1));
            }
            expansion.push(terms);
        }
        // The ones' and the targets' columns are themselves: coefficient 0 is C = 1, c^0.
        expansion.extend((n..width).map(|t| vec![(t, 0)]));
        // One sum per moment of two terms: the product split into its lower and upper half
        // (both terms, in a library closed under division, when degrees allow), held and
        // streamed; every entry with a target is its own, the term held (the paper's library
        // packs into 40 tiles of AVX2's 3 × 4 this way, 42 with the target held).
        // Each product as one integer, (moment, j, i) from the high bits down, so that one
        // plain sort groups the entries of a moment, ordered by (j, i) within it.
        let mut products: Vec<u128> = Vec::with_capacity(n * (n + 1) / 2);
        for j in 0..n {
            for i in j..n {
                let key = keys.of_term[i] + keys.of_term[j];
                products.push(key << PAIR_BITS | (j as u128) << (PAIR_BITS / 2) | i as u128);
            }
        }
        products.sort_unstable();
        let pair = |p: u128| {
            let half = (1 << (PAIR_BITS / 2)) - 1;
            ((p & half) as usize, (p >> (PAIR_BITS / 2) & half) as usize)
        };
        let mut representative = vec![0u32; width * width];
        for j in 0..width {
            for i in 0..width {
                representative[i + j * width] = lower(i, j, width) as u32;
            }
        }
        let mut pairs = Vec::with_capacity(products.len() + n_targets * width);
        for same in products.chunk_by(|a, b| a >> PAIR_BITS == b >> PAIR_BITS) {
            let product = same[0] >> PAIR_BITS;
            let lo = keys.lower_half(product);
            let (held, streamed) = keys
                .column(lo)
                .zip(keys.column(product - lo))
                .unwrap_or_else(|| pair(same[0]));
            pairs.push((held, streamed));
            let at = lower(held, streamed, width) as u32;
            for &p in same {
                let (i, j) = pair(p);
                representative[i + j * width] = at;
                representative[j + i * width] = at;
            }
        }
        for k in n..width {
            pairs.extend((0..n).map(|j| (j, k)));
            pairs.extend((n..=k).map(|j| (k, j)));
        }
        Some(Self {
            width,
            ones,
            keys,
            linear,
            expansion,
            coefficients,
            representative,
            tiles: TileList::pack(&pairs, shape),
        })
    }

    /// The tiles of the moments the kernel sums.
    pub fn tiles(&self) -> &TileList {
        &self.tiles
    }

    /// Whether `other` shares the same library's moments (the same terms and targets).
    pub fn same_as(&self, other: &Self) -> bool {
        self.width == other.width
            && self.keys.bits == other.keys.bits
            && self.keys.of_term == other.keys.of_term
    }

    /// Empty buffers for [`SharedMoments::carry`], sized for this library.
    pub fn carry_scratch(&self) -> CarryScratch {
        let width = self.width;
        let inputs = self.linear.len();
        CarryScratch {
            c: Vec::with_capacity(inputs),
            table: Vec::with_capacity(inputs * (self.keys.highest as usize + 1)),
            coefficient: Vec::with_capacity(self.coefficients.len()),
            whole: Vec::with_capacity(width * width),
            wl: Vec::with_capacity(width * width),
            sums: Vec::with_capacity(width * width),
            shift: Vec::with_capacity(width),
        }
    }

    /// Carries the sums `w` about the inputs' shift (the representatives' entries of the lower
    /// triangle, `neg_shift` holding `−c` at the linear columns and `−s` at the targets') to the
    /// sums about the columns' shift `s_t = c^{α_t}`: leaves that `−s` in `out.shift` and the
    /// full lower triangle of `A = Lᵀ W L` in `out.sums`.
    pub fn carry(&self, w: &[f64], neg_shift: &[f64], out: &mut CarryScratch) {
        let width = self.width;
        let CarryScratch {
            c,
            table,
            coefficient,
            whole,
            wl,
            sums,
            shift,
        } = out;
        // An input no term reads has no column, and no power of it is taken but the zeroth.
        refill(
            c,
            self.linear.iter().map(|j| j.map_or(0.0, |j| -neg_shift[j])),
        );
        // c_i^k for every power of the library, by repeated products.
        let highest = self.keys.highest as usize;
        refill(
            table,
            c.iter().flat_map(|&ci| {
                std::iter::successors(Some(1.0), move |p| Some(p * ci)).take(highest + 1)
            }),
        );
        let power = |key: Monomial| -> f64 {
            (0..c.len())
                .map(|i| table[i * (highest + 1) + self.keys.power(key, i) as usize])
                .product()
        };
        refill(
            coefficient,
            self.coefficients
                .iter()
                .map(|&(binomial, rest)| binomial * power(rest)),
        );
        // W L, all of it (W is symmetric: each entry from its moment's place), then the lower
        // triangle of Lᵀ (W L): two passes of |L| per column, not |L|² per entry, which for
        // wide libraries is many times fewer.
        refill(whole, self.representative.iter().map(|&at| w[at as usize]));
        refill(wl, std::iter::repeat_n(0.0, width * width));
        for (b, terms) in self.expansion.iter().enumerate() {
            let out = &mut wl[b * width..][..width];
            for &(q, k) in terms {
                let l = coefficient[k];
                out.iter_mut()
                    .zip(&whole[q * width..][..width])
                    .for_each(|(v, w)| *v += w * l);
            }
        }
        refill(sums, std::iter::repeat_n(0.0, width * width));
        for b in 0..width {
            let column = &wl[b * width..][..width];
            for a in b..width {
                sums[a + b * width] = self.expansion[a]
                    .iter()
                    .map(|&(p, k)| coefficient[k] * column[p])
                    .fold(0.0, |total, term| total + term);
            }
        }
        let n = self.keys.of_term.len();
        refill(
            shift,
            (0..width).map(|t| match t {
                _ if t == self.ones => 0.0,
                _ if t < n => -power(self.keys.of_term[t]),
                _ => neg_shift[t],
            }),
        );
    }
}

/// The buffers of one thread's carries ([`SharedMoments::carry`]), kept from one chunk to the
/// next so that carrying allocates nothing. A rayon worker allocating them for itself drew
/// fresh pages from its own allocator arena (a first touch costs ~5.5 µs a page on the VM):
/// its carries took 20–60 µs where the caller's took 6–13.
#[derive(Debug, Default)]
pub(in crate::problem::gram) struct CarryScratch {
    c: Vec<f64>,
    table: Vec<f64>,
    coefficient: Vec<f64>,
    whole: Vec<f64>,
    wl: Vec<f64>,
    /// The carried sums, swapped into the moments carried (whose old sums come back here).
    pub(super) sums: Vec<f64>,
    /// The carried shift, swapped likewise.
    pub(super) shift: Vec<f64>,
}

/// `buffer` holding `values`, in its own storage while it has room.
fn refill(buffer: &mut Vec<f64>, values: impl Iterator<Item = f64>) {
    buffer.clear();
    buffer.extend(values);
}

/// A monomial as an integer: a field of [`Keys::bits`] bits per input holding its power, so
/// that the key of a product is the sum of its factors' keys, and of a divisor's cofactor the
/// difference.
type Monomial = u128;

/// Low bits of a sorted product word that hold its pair of terms (16 bits each), below the
/// moment's key: the keys use at most the remaining 96 bits (16 inputs at a product power
/// of 63, 32 inputs at 7), and the libraries with more terms than 16 bits hold do not share.
const PAIR_BITS: u32 = 32;

/// The terms' monomials, and the first column of each.
#[derive(Debug, Clone)]
struct Keys {
    /// Bits per input: enough for the power of any product of two terms.
    bits: u32,
    /// The highest power of an input in a term.
    highest: u32,
    n_inputs: usize,
    of_term: Vec<Monomial>,
    /// `(key, column)`, sorted, the first column of each key.
    columns: Vec<(Monomial, usize)>,
}

impl Keys {
    /// `None` when a term is not a monomial, or products of two terms do not fit in 128 bits.
    fn new(features: &Features) -> Option<Self> {
        let n_inputs = features.n_inputs();
        let monomials: Vec<&[(usize, u32)]> = features
            .terms()
            .iter()
            .map(|term| match term {
                Term::Constant => Some(&[][..]),
                Term::Monomial { factors } => Some(factors.as_slice()),
                _ => None,
            })
            .collect::<Option<_>>()?;
        let highest = monomials
            .iter()
            .flat_map(|m| m.iter().map(|&(_, k)| k))
            .max()
            .unwrap_or(0);
        let bits = (2 * highest + 1).ilog2() + 1;
        if bits as usize * n_inputs > (Monomial::BITS - PAIR_BITS) as usize
            || monomials.len() >= 1 << (PAIR_BITS / 2)
        {
            return None;
        }
        let of_term: Vec<Monomial> = monomials
            .iter()
            .map(|m| {
                m.iter().fold(0, |key, &(i, k)| {
                    key | Monomial::from(k) << (i as u32 * bits)
                })
            })
            .collect();
        let mut columns: Vec<(Monomial, usize)> = of_term.iter().copied().zip(0..).collect();
        columns.sort_unstable();
        columns.dedup_by_key(|(key, _)| *key);
        Some(Self {
            bits,
            highest,
            n_inputs,
            of_term,
            columns,
        })
    }

    /// `x_i`.
    fn unit(&self, i: usize) -> Monomial {
        1 << (i as u32 * self.bits)
    }

    /// The power of input `i` in `key`.
    fn power(&self, key: Monomial, i: usize) -> u32 {
        ((key >> (i as u32 * self.bits)) & ((1 << self.bits) - 1)) as u32
    }

    fn degree(&self, key: Monomial) -> u32 {
        (0..self.n_inputs).map(|i| self.power(key, i)).sum()
    }

    /// The first column holding `key`.
    fn column(&self, key: Monomial) -> Option<usize> {
        let at = self.columns.binary_search_by_key(&key, |&(k, _)| k).ok()?;
        Some(self.columns[at].1)
    }

    /// Every divisor of `key` into `out` (replacing its contents), the constant first.
    fn divisors_into(&self, key: Monomial, out: &mut Vec<Monomial>) {
        out.clear();
        out.push(0);
        for i in 0..self.n_inputs {
            let (unit, below) = (self.unit(i), out.len());
            for k in 1..=self.power(key, i) {
                for d in 0..below {
                    out.push(out[d] + Monomial::from(k) * unit);
                }
            }
        }
    }

    /// `C(α, β)`, input by input: exact for the small powers of a library.
    fn binomial(&self, alpha: Monomial, beta: Monomial) -> f64 {
        (0..self.n_inputs)
            .map(|i| {
                let (a, b) = (self.power(alpha, i), self.power(beta, i));
                (0..b).fold(1.0, |acc, k| acc * f64::from(a - k) / f64::from(k + 1))
            })
            .product()
    }

    /// The product of the lower half of `key`'s factors (inputs in order, ⌈degree/2⌉ of
    /// them): `u_i·u_j` of `u_i·u_j·u_k·u_l` (i ≤ j ≤ k ≤ l), so that a quadratic `u_i·u_j`
    /// pairs with the quadratics from `u_j` on — nested sets, which pack densely.
    fn lower_half(&self, key: Monomial) -> Monomial {
        let mut take = self.degree(key).div_ceil(2);
        let mut half = 0;
        for i in 0..self.n_inputs {
            let k = self.power(key, i).min(take);
            take -= k;
            half += Monomial::from(k) * self.unit(i);
        }
        half
    }
}

/// Position of entry (i, j) in the lower triangle, column-major.
fn lower(i: usize, j: usize, width: usize) -> usize {
    i.max(j) + i.min(j) * width
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::gram::plan::ColumnPlan;
    use crate::problem::gram::tests::polynomial;

    fn is_product(f: &Features) -> Vec<bool> {
        let plan = ColumnPlan::new(f, 0);
        (0..f.n_terms())
            .map(|j| plan.products().iter().any(|p| p.dst == j))
            .collect()
    }

    #[test]
    fn the_papers_library_sums_each_moment_once_in_fewer_multiply_adds() {
        // 28 terms and 6 targets: 210 moments of degree ≤ 4 in 6 inputs, 168 of ΨᵀY, 21 of
        // YᵀY — against 595 entries of the whole triangle of 34 columns.
        let f = polynomial(6, 2);
        assert_eq!(f.n_terms(), 28);
        let wanted = |s: &SharedMoments| -> u32 {
            s.tiles()
                .tiles()
                .iter()
                .map(|t| t.wanted.count_ones())
                .sum()
        };
        for (shape, most) in [((3, 4), 480), ((5, 5), 575), ((2, 2), 444)] {
            let shared = SharedMoments::new(&f, 6, &is_product(&f), shape).unwrap();
            assert_eq!(wanted(&shared), 210 + 168 + 21, "{shape:?}");
            assert!(
                shared.tiles().slots() <= most,
                "{shape:?}: {}",
                shared.tiles().slots()
            );
        }
        // The same moment, one place: x0·x1·x1·x2 is (x0x1)(x1x2) and (x0x2)(x1²).
        let shared = SharedMoments::new(&f, 6, &is_product(&f), (3, 4)).unwrap();
        let column = |p: &[(usize, u32)]| {
            let term = Term::Monomial {
                factors: p.to_vec(),
            };
            f.terms().iter().position(|t| *t == term).unwrap()
        };
        let (a, b) = (column(&[(0, 1), (1, 1)]), column(&[(1, 1), (2, 1)]));
        let (c, d) = (column(&[(0, 1), (2, 1)]), column(&[(1, 2)]));
        let at = |i: usize, j: usize| shared.representative[i + j * 34];
        assert_eq!(at(a, b), at(c, d));
        assert_ne!(at(a, b), at(a, c));
    }

    #[test]
    fn libraries_that_cannot_share_are_told_apart() {
        let cubic = polynomial(3, 3);
        assert!(SharedMoments::new(&cubic, 2, &is_product(&cubic), (3, 4)).is_some());
        // x0² without x0: x0² − c² needs u0, which no column holds.
        let gap = Features::new(
            vec![
                Term::Constant,
                Term::Monomial {
                    factors: vec![(0, 2)],
                },
            ],
            1,
        )
        .unwrap();
        assert!(SharedMoments::new(&gap, 1, &[false, true], (3, 4)).is_none());
        // No constant; a sine; a product the plan would not form.
        let no_constant = Features::new(vec![Term::linear(0)], 1).unwrap();
        assert!(SharedMoments::new(&no_constant, 1, &[false], (3, 4)).is_none());
        let sine = Features::new(
            vec![
                Term::Constant,
                Term::Sin {
                    input: 0,
                    frequency: 1.0,
                    degrees: false,
                },
            ],
            1,
        )
        .unwrap();
        assert!(SharedMoments::new(&sine, 1, &[false, false], (3, 4)).is_none());
        let quadratic = polynomial(2, 2);
        let mut unformed = is_product(&quadratic);
        unformed[3] = false;
        assert!(SharedMoments::new(&quadratic, 1, &unformed, (3, 4)).is_none());
        // An input no term reads is no obstacle.
        let unused = Features::new(vec![Term::Constant, Term::linear(1)], 3).unwrap();
        assert!(SharedMoments::new(&unused, 1, &[false, false], (3, 4)).is_some());
        // Keys of 3 bits an input (products of quadratics): 32 inputs fill the 96 bits above
        // the pair, 33 do not fit and take the column shift.
        for (inputs, shares) in [(32, true), (33, false)] {
            let f = polynomial(inputs, 2);
            let shared = SharedMoments::new(&f, 1, &is_product(&f), (3, 4));
            assert_eq!(shared.is_some(), shares, "{inputs} inputs");
        }
    }

    #[test]
    fn binomials_and_halves() {
        let f = polynomial(3, 2);
        let keys = Keys::new(&f).unwrap();
        let key =
            |p: [u32; 3]| -> Monomial { (0..3).map(|i| Monomial::from(p[i]) * keys.unit(i)).sum() };
        assert_eq!(keys.binomial(key([2, 1, 0]), key([1, 1, 0])), 2.0);
        assert_eq!(keys.binomial(key([4, 0, 3]), key([2, 0, 1])), 18.0);
        assert_eq!(keys.lower_half(key([1, 2, 1])), key([1, 1, 0]));
        assert_eq!(keys.lower_half(key([0, 3, 0])), key([0, 2, 0]));
        let mut divisors = Vec::new();
        keys.divisors_into(key([1, 0, 2]), &mut divisors);
        assert_eq!(divisors.len(), 6);
        assert_eq!(divisors[0], 0);
        assert_eq!(keys.degree(key([1, 2, 1])), 4);
    }
}
