//! [`PendingBlock`]: the last rows of a push that do not fill a block, held until the next
//! push completes it, so that blocks — and the sums — do not depend on where pushes end.

use std::ops::Range;

use super::BLOCK_LD;
use super::moments::{BlockBuffer, Moments};
use super::plan::{ColumnPlan, Product};
use super::source::Filler;

/// Fewer than a block of rows of `Z`, raw: every column written (products formed, the ones
/// column left to the kernel), nothing shifted — what the kernel's own columns would hold
/// before shifting, so the block they complete sums exactly as one formed in a single push.
#[derive(Debug, Default)]
pub(super) struct PendingBlock {
    /// `width` columns of `BLOCK_LD` doubles, allocated on first use.
    data: Vec<f64>,
    rows: usize,
}

/// Copies only the pending rows' room when there are any (copies of accumulators are taken at
/// every fold's end).
impl Clone for PendingBlock {
    fn clone(&self) -> Self {
        Self {
            data: if self.rows > 0 {
                self.data.clone()
            } else {
                Vec::new()
            },
            rows: self.rows,
        }
    }
}

impl PendingBlock {
    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    /// Appends `rows` of a push (no more than the block has room for) to the `width` columns,
    /// the products of `plan` formed from their factors and column `ones` skipped.
    pub(super) fn append(
        &mut self,
        (width, ones): (usize, usize),
        plan: &ColumnPlan,
        filler: &mut Filler<'_>,
        rows: Range<usize>,
    ) {
        let (at, len) = (self.rows, rows.len());
        debug_assert!(at + len <= BLOCK_LD);
        if len == 0 {
            return;
        }
        if self.data.len() < width * BLOCK_LD {
            self.data = vec![0.0; width * BLOCK_LD];
        }
        let mut products = plan.products().iter().peekable();
        for j in 0..width {
            let (earlier, later) = self.data.split_at_mut(j * BLOCK_LD);
            let column = &mut later[at..at + len];
            if j == ones {
                continue;
            }
            if let Some(&Product { left, right, .. }) = products.next_if(|p| p.dst == j) {
                let factor = |c: usize| &earlier[c * BLOCK_LD + at..][..len];
                column
                    .iter_mut()
                    .zip(factor(left).iter().zip(factor(right)))
                    .for_each(|(v, (a, b))| *v = a * b);
            } else {
                filler.fill(rows.clone(), j, column);
            }
        }
        self.rows += len;
    }

    /// Adds the pending rows to `moments` as one block (formed in `scratch`), the kernel
    /// forming `plan`'s products again from their factors as it would for rows of a push (about
    /// the inputs' shift, a product of raw factors is not the one it sums).
    pub(super) fn add_to(
        &self,
        plan: &ColumnPlan,
        moments: &mut Moments,
        scratch: &mut BlockBuffer,
    ) {
        let rows = self.rows;
        if rows == 0 {
            return;
        }
        let data = &self.data;
        moments.add_block(scratch, rows, plan, &mut |j, column| {
            column[..rows].copy_from_slice(&data[j * BLOCK_LD..][..rows]);
        });
    }

    pub(super) fn clear(&mut self) {
        self.rows = 0;
    }
}
