//! Which columns of Ψ a block can form as the product of two columns it already holds.
//!
//! A polynomial library holds, beside `x_i·x_j`, both `x_i` and `x_j` (and beside a cubic
//! monomial, a quadratic one and a linear one that multiply to it), so most of its columns are
//! one multiplication of two earlier columns of the same block — done at the machine's full
//! SIMD width by the [`super::kernel`] — instead of an evaluation of the term from the inputs.

use std::sync::{Arc, Mutex, PoisonError};

use super::kernel;
use super::shared::SharedMoments;
use crate::library::Features;
use crate::term::Term;

/// Column `dst` of the block is column `left` times column `right`, both before `dst`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Product {
    pub dst: usize,
    pub left: usize,
    pub right: usize,
}

/// The columns of Ψ formed as products, in column order (so a product's factors are formed
/// before it), the columns some product reads, and the moments the library's Gram entries
/// share, if it is polynomial.
#[derive(Debug, Clone, Default)]
pub(super) struct ColumnPlan {
    products: Vec<Product>,
    /// Read by a product: the block keeps these raw until every product is formed.
    is_factor: Vec<bool>,
    shared: Option<Arc<SharedMoments>>,
}

impl ColumnPlan {
    /// For each monomial of degree ≥ 2, the first factorisation `m = m' · x_i` in which both
    /// `m'` and `x_i` are earlier columns of `features`; other terms are evaluated. With
    /// `n_targets` targets beside Ψ, the moments its entries share (for the kernel's tiles),
    /// when the library is polynomial.
    pub fn new(features: &Features, n_targets: usize) -> Self {
        let terms = features.terms();
        // The first column of each monomial, sorted by its factors, for binary searches that
        // take only columns before the one being formed (hashing the factor lists and
        // allocating each cofactor cost more: a few µs warm, tens in a fresh process).
        let mut columns: Vec<(&[(usize, u32)], usize)> = terms
            .iter()
            .enumerate()
            .filter_map(|(j, term)| match term {
                Term::Monomial { factors } => Some((factors.as_slice(), j)),
                _ => None,
            })
            .collect();
        columns.sort_unstable();
        columns.dedup_by_key(|&mut (factors, _)| factors);
        let mut cofactor = Vec::new();
        let mut products = Vec::new();
        for (dst, term) in terms.iter().enumerate() {
            let Term::Monomial { factors } = term else {
                continue;
            };
            if let Some((left, right)) = factorisation(factors, dst, &columns, &mut cofactor) {
                products.push(Product { dst, left, right });
            }
        }
        let mut is_product = vec![false; terms.len()];
        for p in &products {
            is_product[p.dst] = true;
        }
        let mut plan = Self::from_products(terms.len(), products);
        plan.shared = SharedMoments::new(features, n_targets, &is_product, kernel::tile_shape())
            .map(Arc::new);
        plan
    }

    /// The plan forming `products` (in column order, each from earlier columns) among
    /// `n_columns` columns.
    pub fn from_products(n_columns: usize, products: Vec<Product>) -> Self {
        let mut is_factor = vec![false; n_columns];
        for p in &products {
            assert!(p.left < p.dst && p.right < p.dst && p.dst < n_columns);
            is_factor[p.left] = true;
            is_factor[p.right] = true;
        }
        Self {
            products,
            is_factor,
            shared: None,
        }
    }

    /// The products, in column order.
    pub fn products(&self) -> &[Product] {
        &self.products
    }

    /// The moments the library's Gram entries share, when it is polynomial.
    pub fn shared(&self) -> Option<&Arc<SharedMoments>> {
        self.shared.as_ref()
    }

    /// Whether column `j` is a factor of some product.
    pub fn is_factor(&self, j: usize) -> bool {
        self.is_factor.get(j).copied().unwrap_or(false)
    }
}

/// The plans built for one library ([`Features`] owns one cache), by target count.
///
/// A plan depends on the library and the target count alone, yet building the moment sharing
/// and packing its tiles costs tens of µs — as much as summing a few thousand rows. Every push
/// of the same features (a streamed file's chunks, cross-validation's folds, a λ path's refits,
/// `compare`'s variants of one library) takes the plan from here instead of building it again.
#[derive(Default)]
pub(crate) struct PlanCache(Mutex<Vec<(usize, Arc<ColumnPlan>)>>);

impl PlanCache {
    /// The plan of `features` (the cache's owner) with `n_targets` targets, built on first use.
    pub(super) fn get(&self, features: &Features, n_targets: usize) -> Arc<ColumnPlan> {
        let mut plans = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, plan)) = plans.iter().find(|(n, _)| *n == n_targets) {
            return Arc::clone(plan);
        }
        let plan = Arc::new(ColumnPlan::new(features, n_targets));
        plans.push((n_targets, Arc::clone(&plan)));
        plan
    }
}

impl Clone for PlanCache {
    /// A copy of the library is the same library: it shares what was built.
    fn clone(&self) -> Self {
        Self(Mutex::new(
            self.0
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .clone(),
        ))
    }
}

impl PartialEq for PlanCache {
    /// Derived data only: two equal libraries are equal whatever either has built.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for PlanCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanCache").finish_non_exhaustive()
    }
}

/// `(m', x_i)` columns before column `dst` with `m'·x_i = m`, for a monomial `m` of degree ≥ 2:
/// the first input of `m` (in its factors' order) whose column and cofactor's column both come
/// before `dst` (`columns`: each monomial's first column, sorted by factors; `cofactor` is
/// scratch).
fn factorisation(
    factors: &[(usize, u32)],
    dst: usize,
    columns: &[(&[(usize, u32)], usize)],
    cofactor: &mut Vec<(usize, u32)>,
) -> Option<(usize, usize)> {
    let degree: u32 = factors.iter().map(|&(_, p)| p).sum();
    if degree < 2 {
        return None;
    }
    let earlier = |key: &[(usize, u32)]| {
        let at = columns.binary_search_by(|&(k, _)| k.cmp(key)).ok()?;
        Some(columns[at].1).filter(|&j| j < dst)
    };
    factors.iter().enumerate().find_map(|(k, &(input, power))| {
        let linear = earlier(&[(input, 1)])?;
        cofactor.clear();
        cofactor.extend_from_slice(factors);
        if power == 1 {
            cofactor.remove(k);
        } else {
            cofactor[k].1 -= 1;
        }
        Some((earlier(cofactor)?, linear))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cubic_library_forms_every_monomial_of_degree_two_and_more_from_earlier_columns() {
        let library = |n: usize| {
            let mut terms = vec![Term::Constant];
            terms.extend((0..n).map(Term::linear));
            for i in 0..n {
                for j in i..n {
                    terms.push(Term::Monomial {
                        factors: if i == j {
                            vec![(i, 2)]
                        } else {
                            vec![(i, 1), (j, 1)]
                        },
                    });
                }
            }
            terms.push(Term::Monomial {
                factors: vec![(0, 2), (1, 1)],
            });
            terms.push(Term::Monomial {
                factors: vec![(2, 3)],
            });
            Features::new(terms, n).unwrap()
        };
        let f = library(3);
        let plan = ColumnPlan::new(&f, 1);
        // 1, x0, x1, x2, x0², x0x1, x0x2, x1², x1x2, x2², x0²x1, x2³.
        let expected = [
            (4, 1, 1),
            (5, 2, 1),
            (6, 3, 1),
            (7, 2, 2),
            (8, 3, 2),
            (9, 3, 3),
            (10, 5, 1),
            (11, 9, 3),
        ];
        let got: Vec<_> = plan
            .products()
            .iter()
            .map(|p| (p.dst, p.left, p.right))
            .collect();
        assert_eq!(got, expected);
        for p in plan.products() {
            assert!(p.left < p.dst && p.right < p.dst);
        }
        // x0..x2, x0x1 (for x0²x1) and x2² (for x2³) are read by products; x2³ by none.
        let factors: Vec<usize> = (0..12).filter(|&j| plan.is_factor(j)).collect();
        assert_eq!(factors, [1, 2, 3, 5, 9]);
    }

    #[test]
    fn terms_without_their_factors_in_the_library_are_evaluated() {
        let terms = vec![
            Term::Monomial {
                factors: vec![(0, 1), (1, 1)],
            },
            Term::linear(0),
            Term::Sin {
                input: 0,
                frequency: 1.0,
                degrees: false,
            },
        ];
        let plan = ColumnPlan::new(&Features::new(terms, 2).unwrap(), 1);
        assert!(plan.products().is_empty());
    }

    #[test]
    fn a_library_builds_its_plan_once_per_target_count() {
        let f = crate::problem::gram::tests::polynomial(3, 2);
        let first = f.gram_plans().get(&f, 2);
        assert!(Arc::ptr_eq(&first, &f.gram_plans().get(&f, 2)));
        let other = f.gram_plans().get(&f, 3);
        assert!(!Arc::ptr_eq(&first, &other));
        // A copy of the library shares what was built; the cache takes no part in equality.
        let copy = f.clone();
        assert!(Arc::ptr_eq(&first, &copy.gram_plans().get(&copy, 2)));
        assert_eq!(copy, crate::problem::gram::tests::polynomial(3, 2));
        // The cached plan is the one a fresh build gives.
        let fresh = ColumnPlan::new(&f, 2);
        assert_eq!(first.products(), fresh.products());
        assert_eq!(
            format!("{:?}", first.shared()),
            format!("{:?}", fresh.shared())
        );
    }
}
