//! Forming one block's columns of `Z = [Ψ | Y | 1]` for the [`super`] kernel: the ones, the
//! products of earlier columns ([`super::super::plan`]), the rest through the caller's fill,
//! each shifted about the columns' or the inputs' shift as it is written where it can be.
//! Always inlined into the kernel's instruction-set entry points, so its loops are compiled
//! for that instruction set.

use super::Fill;
use crate::problem::gram::plan::{ColumnPlan, Product};

/// The block's columns being formed: `ld` values per column, `rows` of them data.
pub(super) struct Columns<'a> {
    pub data: &'a mut [f64],
    pub ld: usize,
    pub rows: usize,
    pub ones: usize,
}

impl Columns<'_> {
    /// Column `j`'s data rows, its padding zeroed, and the columns before it.
    #[inline(always)]
    fn split(&mut self, j: usize) -> (&[f64], &mut [f64]) {
        let (earlier, later) = self.data.split_at_mut(j * self.ld);
        let (values, padding) = later[..self.ld].split_at_mut(self.rows);
        padding.fill(0.0);
        (earlier, values)
    }

    /// Writes the block's columns: the ones, the products, the rest through `fill`, shifted.
    ///
    /// About the columns' shift, `z − s` for every column but the ones: products of raw
    /// factors, each column shifted by `s` (set first from the block's means when
    /// `set_shift`) — as it is written, unless it sets the shift or a later product reads it
    /// raw. About the inputs' shift, every evaluated column is shifted (by its own mean in the
    /// first block) as it is written, and the products of those shifted factors are left
    /// unshifted (their `neg_shift` stays 0).
    #[inline(always)]
    pub(super) fn form(
        mut self,
        plan: &ColumnPlan,
        (neg_shift, set_shift): (&mut [f64], bool),
        about_inputs: bool,
        fill: &mut Fill<'_>,
    ) {
        let (ld, rows, ones) = (self.ld, self.rows, self.ones);
        let mut products = plan.products().iter().peekable();
        for (j, shift) in neg_shift.iter_mut().enumerate() {
            let (earlier, values) = self.split(j);
            let deferred = !about_inputs && (set_shift || plan.is_factor(j));
            if j == ones {
                values.fill(1.0);
            } else if let Some(product) = products.next_if(|p| p.dst == j) {
                let shift = (!about_inputs && !deferred).then_some(*shift);
                write_product(values, earlier, ld, product, shift);
            } else {
                fill(j, values);
                if !deferred {
                    if about_inputs && set_shift {
                        *shift = -lane_sum(values) / rows as f64;
                    }
                    let shift = *shift;
                    values.iter_mut().for_each(|v| *v += shift);
                }
            }
        }
        if about_inputs {
            return;
        }
        // The columns left raw: every one in the first block (their means are the shift), the
        // products' factors in the others.
        for (j, (col, shift)) in self.data.chunks_exact_mut(ld).zip(neg_shift).enumerate() {
            if j == ones || !(set_shift || plan.is_factor(j)) {
                continue;
            }
            let values = &mut col[..rows];
            if set_shift {
                *shift = -lane_sum(values) / rows as f64;
            }
            let shift = *shift;
            values.iter_mut().for_each(|v| *v += shift);
        }
    }
}

/// Writes `product`'s column into `values`: its two factors (columns of `earlier`, `ld` values
/// each) multiplied, plus `shift` if given.
#[inline(always)]
fn write_product(
    values: &mut [f64],
    earlier: &[f64],
    ld: usize,
    &Product { dst, left, right }: &Product,
    shift: Option<f64>,
) {
    assert!(left < dst && right < dst);
    let rows = values.len();
    let factors = earlier[left * ld..][..rows]
        .iter()
        .zip(&earlier[right * ld..][..rows]);
    match shift {
        Some(shift) => values
            .iter_mut()
            .zip(factors)
            .for_each(|(v, (a, b))| *v = a * b + shift),
        None => values
            .iter_mut()
            .zip(factors)
            .for_each(|(v, (a, b))| *v = a * b),
    }
}

/// The sum of `values` in eight interleaved partial sums, which vectorise (a plain sum is one
/// chain of dependent additions: a tenth of the pass where it set the shift of a chunk's first
/// block). The order is fixed, so the sum is the same on every call.
#[inline(always)]
fn lane_sum(values: &[f64]) -> f64 {
    let mut lanes = [0.0; 8];
    let mut rows = values.chunks_exact(8);
    for row in &mut rows {
        for (lane, v) in lanes.iter_mut().zip(row) {
            *lane += v;
        }
    }
    for (lane, v) in lanes.iter_mut().zip(rows.remainder()) {
        *lane += v;
    }
    let [a, b, c, d, e, f, g, h] = lanes;
    ((a + e) + (c + g)) + ((b + f) + (d + h))
}
