//! The Gram pass's inner loop for one block of `Z = [Ψ | Y | 1]` held column by column: the
//! columns themselves (evaluated by the caller, or products of two earlier ones, see
//! [`super::plan`]), the provisional shift `s` (set by the first block), then
//! `A += (Z − 1·sᵀ)ᵀ(Z − 1·sᵀ)`, lower triangle.
//!
//! Forming the columns cost about as much as the sums until each column was shifted as it is
//! written, while its rows are still in L1: a column no product reads is shifted at once (a
//! product is written shifted), and only the products' factors wait, raw, until the products
//! are formed. The first block, whose means are the shift, is formed raw and shifted after.
//! The values are the same either way (`fl(fl(a·b) + s)` in both orders).
//!
//! A block of a polynomial library is formed about the inputs' shift instead
//! ([`super::shared`]): the evaluated columns shifted as they are written, the products formed
//! from those and left unshifted; and only the entries a [`TileList`] names are summed.
//!
//! The block is tall and narrow (hundreds of rows, a few dozen columns), so every entry of the
//! product is a long dot product: the kernel keeps a tile of `MR × NR` entries in SIMD
//! accumulators (one lane per row residue) over all the block's rows and reduces the lanes once
//! per block, so the lanes' reduction is a few per cent of the work. Only tiles on or below the
//! diagonal are computed. The block (~140 KB) lives in L2, so the tile's loads per fused
//! multiply–add set the pace: 5 × 5 tiles load 10 registers per 25 of them where 4 × 4 tiles
//! loaded 8 per 16, which made the pass about a sixth faster. Blocks small enough for L1
//! (64–256 rows, each tile's lanes summed into a buffer per block instead of reduced one by one)
//! measured no faster than 512 rows, before and after the block was aligned to cache lines.
//!
//! The same generic code is compiled three times and chosen at run time, once per process:
//! AVX-512 (8 lanes, 5 × 5 tiles in 25 of its 32 registers, 5 more for a tile's columns),
//! AVX2 with FMA (4 lanes, 3 × 4 tiles so that accumulators and operands fit its 16
//! registers), and a portable version for any other machine. The workspace builds for
//! baseline x86-64 (SSE2), where loops of our own would run at a quarter of the machine's
//! width; general-purpose gemm, which does dispatch, pays its packing and a first-call setup
//! (cache sizes, a thread-local buffer) that costs more than this whole pass on the paper's
//! problem. Results depend on the instruction set (lane count and fused rounding), never on
//! the thread count, the tile shape or the order of calls.

/// A column-major block of `Z`: `ld` values per column (a multiple of [`MAX_LANES`]), of which
/// the kernel writes the first `rows` with data and the rest with zeros.
pub(super) struct Block<'a> {
    pub data: &'a mut [f64],
    pub ld: usize,
    pub width: usize,
    pub rows: usize,
    /// The column of ones, which is never shifted.
    pub ones: usize,
}

/// What the kernel does to one block, beside its data.
pub(super) struct Pass<'a> {
    /// The columns to form as products of earlier columns, and those products read.
    pub plan: &'a ColumnPlan,
    /// `−s`, one per column; when `set_shift`, set first to minus the block's column means
    /// (0 for the ones column).
    pub neg_shift: &'a mut [f64],
    pub set_shift: bool,
    /// The lower triangle of `A`, column-major, `width × width`.
    pub sums: &'a mut [f64],
    /// `Some` for a block formed about the inputs' shift ([`super::shared`]): products formed
    /// from shifted factors and left unshifted, and only the tiles' entries summed.
    pub about_inputs: Option<&'a TileList>,
}

mod columns;

use super::plan::ColumnPlan;
use super::tiles::TileList;
use columns::Columns;

/// Tiles of AVX-512 (8 lanes): 25 accumulators of its 32 registers, 5 more for a tile's columns.
const AVX512_TILE: (usize, usize) = (5, 5);
/// Tiles of AVX2 (4 lanes): accumulators and operands fill its 16 registers.
const AVX2_TILE: (usize, usize) = (3, 4);
/// Tiles of the portable kernel.
const PORTABLE_TILE: (usize, usize) = (2, 2);

/// The `(MR, NR)` tile of the kernel this CPU runs, for packing tiles ahead of it.
pub(super) fn tile_shape() -> (usize, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        match isa() {
            Isa::Avx512 => return AVX512_TILE,
            Isa::Avx2Fma => return AVX2_TILE,
            Isa::Portable => {}
        }
    }
    PORTABLE_TILE
}

/// The widest SIMD lane count any kernel uses: blocks' column lengths are multiples of it.
pub(super) const MAX_LANES: usize = 8;

/// Column `j` of `[Ψ | Y]` for the block's rows, written by the caller into the slice given
/// (for every column but the ones and the products).
pub(super) type Fill<'a> = dyn FnMut(usize, &mut [f64]) + 'a;

/// Forms the block's columns (`fill` for those neither ones nor products), sets the shift if
/// asked, shifts every column but the ones by it, zeroes the padding rows and adds the lower
/// triangle of the block's `ZᵀZ` to the sums.
pub(super) fn accumulate(block: Block<'_>, pass: Pass<'_>, fill: &mut Fill<'_>) {
    #[cfg(target_arch = "x86_64")]
    {
        match isa() {
            Isa::Avx512 => {
                // SAFETY: the CPU has AVX-512F (checked by `isa`).
                return unsafe { avx512(block, pass, fill) };
            }
            Isa::Avx2Fma => {
                // SAFETY: the CPU has AVX2 and FMA (checked by `isa`).
                return unsafe { avx2_fma(block, pass, fill) };
            }
            Isa::Portable => {}
        }
    }
    kernel::<Portable, { PORTABLE_TILE.0 }, { PORTABLE_TILE.1 }>(block, pass, fill);
}

#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
enum Isa {
    Avx512,
    Avx2Fma,
    Portable,
}

/// The widest instruction set this CPU offers the kernel (detected once; the standard
/// library caches the CPU's features).
#[cfg(target_arch = "x86_64")]
fn isa() -> Isa {
    if std::arch::is_x86_feature_detected!("avx512f") {
        Isa::Avx512
    } else if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        Isa::Avx2Fma
    } else {
        Isa::Portable
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn avx512(block: Block<'_>, pass: Pass<'_>, fill: &mut Fill<'_>) {
    kernel::<x86::Avx512, { AVX512_TILE.0 }, { AVX512_TILE.1 }>(block, pass, fill);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn avx2_fma(block: Block<'_>, pass: Pass<'_>, fill: &mut Fill<'_>) {
    kernel::<x86::Avx2Fma, { AVX2_TILE.0 }, { AVX2_TILE.1 }>(block, pass, fill);
}

/// One SIMD register of `LANES` doubles and the three operations the kernel needs. The
/// methods are always inlined into a function compiled for the instruction set (above), so
/// the intrinsics inside them become single instructions.
trait Simd {
    const LANES: usize;
    type V: Copy;
    fn zero() -> Self::V;
    /// # Safety
    /// `p` points to `LANES` readable doubles, and the CPU has the instruction set.
    unsafe fn load(p: *const f64) -> Self::V;
    /// `a·b + c`.
    ///
    /// # Safety
    /// The CPU has the instruction set.
    unsafe fn multiply_add(a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    /// # Safety
    /// The CPU has the instruction set.
    unsafe fn sum(v: Self::V) -> f64;
}

/// Two lanes of plain arithmetic, which compilers vectorise on any target with 128-bit SIMD.
struct Portable;

impl Simd for Portable {
    const LANES: usize = 2;
    type V = [f64; 2];
    #[inline(always)]
    fn zero() -> Self::V {
        [0.0; 2]
    }
    #[inline(always)]
    unsafe fn load(p: *const f64) -> Self::V {
        // SAFETY: the caller guarantees two readable doubles.
        unsafe { [*p, *p.add(1)] }
    }
    #[inline(always)]
    unsafe fn multiply_add(a: Self::V, b: Self::V, c: Self::V) -> Self::V {
        [a[0] * b[0] + c[0], a[1] * b[1] + c[1]]
    }
    #[inline(always)]
    unsafe fn sum(v: Self::V) -> f64 {
        v[0] + v[1]
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::Simd;

    pub(super) struct Avx512;

    impl Simd for Avx512 {
        const LANES: usize = 8;
        type V = __m512d;
        #[inline(always)]
        fn zero() -> Self::V {
            // SAFETY: only called where AVX-512F is enabled (the `avx512` entry point).
            unsafe { _mm512_setzero_pd() }
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> Self::V {
            // SAFETY: the caller guarantees eight readable doubles and AVX-512F.
            unsafe { _mm512_loadu_pd(p) }
        }
        #[inline(always)]
        unsafe fn multiply_add(a: Self::V, b: Self::V, c: Self::V) -> Self::V {
            // SAFETY: the caller guarantees AVX-512F.
            unsafe { _mm512_fmadd_pd(a, b, c) }
        }
        #[inline(always)]
        unsafe fn sum(v: Self::V) -> f64 {
            // SAFETY: the caller guarantees AVX-512F.
            unsafe { _mm512_reduce_add_pd(v) }
        }
    }

    pub(super) struct Avx2Fma;

    impl Simd for Avx2Fma {
        const LANES: usize = 4;
        type V = __m256d;
        #[inline(always)]
        fn zero() -> Self::V {
            // SAFETY: only called where AVX is enabled (the `avx2_fma` entry point).
            unsafe { _mm256_setzero_pd() }
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> Self::V {
            // SAFETY: the caller guarantees four readable doubles and AVX.
            unsafe { _mm256_loadu_pd(p) }
        }
        #[inline(always)]
        unsafe fn multiply_add(a: Self::V, b: Self::V, c: Self::V) -> Self::V {
            // SAFETY: the caller guarantees FMA.
            unsafe { _mm256_fmadd_pd(a, b, c) }
        }
        #[inline(always)]
        unsafe fn sum(v: Self::V) -> f64 {
            // SAFETY: the caller guarantees AVX: (v0 + v2, v1 + v3), then their sum.
            unsafe {
                let pair = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
                _mm_cvtsd_f64(_mm_add_sd(pair, _mm_unpackhi_pd(pair, pair)))
            }
        }
    }
}

/// The whole pass over a block, with `S`'s registers in `MR × NR` tiles.
#[inline(always)]
fn kernel<S: Simd, const MR: usize, const NR: usize>(
    block: Block<'_>,
    pass: Pass<'_>,
    fill: &mut Fill<'_>,
) {
    let Block {
        data,
        ld,
        width,
        rows,
        ones,
    } = block;
    let Pass {
        plan,
        neg_shift,
        set_shift,
        sums,
        about_inputs,
    } = pass;
    assert!(
        ld.is_multiple_of(MAX_LANES)
            && data.len() >= ld * width
            && rows <= ld
            && neg_shift.len() == width
            && sums.len() == width * width
    );
    let columns = Columns {
        data: &mut *data,
        ld,
        rows,
        ones,
    };
    // The rows the tiles run over: the data rounded up to whole registers (the padding is
    // zero), never past the column's end since `ld` is a multiple of every lane count.
    let steps = rows.div_ceil(S::LANES);
    assert!(steps * S::LANES <= ld);
    match about_inputs {
        None => {
            columns.form(plan, (neg_shift, set_shift), false, fill);
            sum_triangle::<S, MR, NR>(data, ld, width, steps, sums);
        }
        Some(tiles) => {
            assert_eq!(tiles.shape(), (MR, NR), "tiles packed for this kernel");
            columns.form(plan, (neg_shift, set_shift), true, fill);
            sum_tiles::<S, MR, NR>(data, ld, width, steps, tiles, sums);
        }
    }
}

/// Adds the lower triangle of the block's `ZᵀZ` to `sums`, tile by tile.
#[inline(always)]
fn sum_triangle<S: Simd, const MR: usize, const NR: usize>(
    data: &[f64],
    ld: usize,
    width: usize,
    steps: usize,
    sums: &mut [f64],
) {
    let base = data.as_ptr();
    for j0 in (0..width).step_by(NR) {
        for i0 in (j0..width).step_by(MR) {
            // Columns past the block's width stand in as repeats of its last (their sums
            // are dropped below), so the tile's shape stays fixed.
            let mut a = [base; MR];
            for (r, p) in a.iter_mut().enumerate() {
                // SAFETY: the column index is below `width`, so the offset is within `data`.
                *p = unsafe { base.add((i0 + r).min(width - 1) * ld) };
            }
            let mut b = [base; NR];
            for (c, p) in b.iter_mut().enumerate() {
                // SAFETY: as above.
                *p = unsafe { base.add((j0 + c).min(width - 1) * ld) };
            }
            // SAFETY: the tile's columns hold `steps·LANES ≤ ld` rows (the caller's check);
            // the entry points only run this with their instruction set.
            let acc = unsafe {
                if i0 == j0 {
                    tile::<S, MR, NR, true>(&a, &b, steps)
                } else {
                    tile::<S, MR, NR, false>(&a, &b, steps)
                }
            };
            for (r, row) in acc.iter().enumerate() {
                for (c, lanes) in row.iter().enumerate() {
                    let (i, j) = (i0 + r, j0 + c);
                    if i < width && j < width && i >= j {
                        // SAFETY: as above.
                        sums[i + j * width] += unsafe { S::sum(*lanes) };
                    }
                }
            }
        }
    }
}

/// Adds the entries of `tiles` (each at its place in the lower triangle) to `sums`.
#[inline(always)]
fn sum_tiles<S: Simd, const MR: usize, const NR: usize>(
    data: &[f64],
    ld: usize,
    width: usize,
    steps: usize,
    tiles: &TileList,
    sums: &mut [f64],
) {
    let base = data.as_ptr();
    for packed in tiles.tiles() {
        assert!(
            packed.held[..MR]
                .iter()
                .chain(&packed.streamed[..NR])
                .all(|&j| j < width)
        );
        // SAFETY: every column index is below `width` (checked), so within `data`.
        let a: [*const f64; MR] = std::array::from_fn(|r| unsafe { base.add(packed.held[r] * ld) });
        // SAFETY: as above.
        let b: [*const f64; NR] =
            std::array::from_fn(|c| unsafe { base.add(packed.streamed[c] * ld) });
        // SAFETY: the columns hold `steps·LANES ≤ ld` rows (the caller's check); the entry
        // points only run this with their instruction set.
        let acc = unsafe { tile::<S, MR, NR, false>(&a, &b, steps) };
        for (r, row) in acc.iter().enumerate() {
            for (c, lanes) in row.iter().enumerate() {
                if packed.wants(r, c) {
                    let (i, j) = (packed.held[r], packed.streamed[c]);
                    // SAFETY: as above.
                    sums[i.max(j) + i.min(j) * width] += unsafe { S::sum(*lanes) };
                }
            }
        }
    }
}

/// The lanes of a tile's `MR × NR` dot products of columns `a[r]` and `b[c]` over `steps`
/// registers of rows. On the diagonal (`DIAGONAL`, where `a` starts at `b`'s first column)
/// only the entries on or below it are computed: a third of a 5 × 5 tile's multiply–adds, and
/// about a tenth of the pass's for the paper's 34 columns.
///
/// Each step holds the `MR` row operands and streams the `NR` column operands one register at
/// a time, so a step needs `MR·NR + MR + 1` registers: 16 for AVX2's 3 × 4, exactly its 16.
/// Holding the column operands instead needed 17, and the compiler kept one accumulator on the
/// stack, a store and a reload in its chain every step: the pass ran at ~60 % of this speed.
///
/// # Safety
/// Every pointer has `steps · S::LANES` readable doubles, and the CPU has `S`'s instructions.
#[inline(always)]
unsafe fn tile<S: Simd, const MR: usize, const NR: usize, const DIAGONAL: bool>(
    a: &[*const f64; MR],
    b: &[*const f64; NR],
    steps: usize,
) -> [[S::V; NR]; MR] {
    let mut acc = [[S::zero(); NR]; MR];
    for step in 0..steps {
        let at = step * S::LANES;
        // SAFETY: `at + LANES ≤ steps·LANES`, within each column (the caller's guarantee).
        unsafe {
            let mut av = [S::zero(); MR];
            for r in 0..MR {
                av[r] = S::load(a[r].add(at));
            }
            for c in 0..NR {
                let bv = S::load(b[c].add(at));
                for r in 0..MR {
                    if !DIAGONAL || c <= r {
                        acc[r][c] = S::multiply_add(av[r], bv, acc[r][c]);
                    }
                }
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests;
