use super::*;
use crate::problem::gram::plan::Product;

fn product(dst: usize, left: usize, right: usize) -> Product {
    Product { dst, left, right }
}

/// Small integers in the data rows (exact products and sums) and ones in the last column,
/// garbage below them that the kernel must clear.
fn block_data(rows: usize, width: usize, ld: usize) -> Vec<f64> {
    (0..width * ld)
        .map(|k| {
            let (j, i) = (k / ld, k % ld);
            if i >= rows {
                f64::NAN
            } else if j == width - 1 {
                1.0
            } else {
                ((i * 7 + j * 3) % 11) as f64 - 5.0
            }
        })
        .collect()
}

/// The lower triangle of `(Z − 1·sᵀ)ᵀ(Z − 1·sᵀ)` by the plain triple loop.
fn reference(z: &[f64], rows: usize, width: usize, ld: usize, neg_shift: &[f64]) -> Vec<f64> {
    let at = |i: usize, j: usize| z[j * ld + i] + neg_shift[j];
    let mut sums = vec![0.0; width * width];
    for j in 0..width {
        for i in j..width {
            sums[i + j * width] = (0..rows).map(|r| at(r, i) * at(r, j)).sum();
        }
    }
    sums
}

/// Runs `kernel_of` on a block whose columns `fill` copies from `z` (`z`'s own product
/// columns are ignored: the kernel forms them); returns the sums and the block.
fn run(
    kernel_of: impl Fn(Block<'_>, Pass<'_>, &mut Fill<'_>),
    z: &[f64],
    shape: (usize, usize, usize),
    products: &[Product],
    neg_shift: &mut [f64],
    set_shift: bool,
    about_inputs: Option<&TileList>,
) -> (Vec<f64>, Vec<f64>) {
    let (rows, width, ld) = shape;
    let mut sums = vec![0.0; width * width];
    let mut data = vec![f64::NAN; z.len()];
    let plan = ColumnPlan::from_products(width, products.to_vec());
    let block = Block {
        data: &mut data,
        ld,
        width,
        rows,
        ones: width - 1,
    };
    let pass = Pass {
        plan: &plan,
        neg_shift,
        set_shift,
        sums: &mut sums,
        about_inputs,
    };
    kernel_of(block, pass, &mut |j, col| {
        col.copy_from_slice(&z[j * ld..][..col.len()]);
    });
    (sums, data)
}

#[test]
fn every_width_and_row_count_matches_the_plain_sums() {
    // Integers: every product and partial sum is exact, so any kernel and lane count must
    // give exactly the plain loop's lower triangle (and zeros above it). The last column is
    // the ones column: never shifted.
    for width in [1usize, 2, 3, 4, 5, 7, 13, 34, 35] {
        for rows in [0usize, 1, 7, 8, 9, 63, 512] {
            let ld = rows.div_ceil(MAX_LANES).max(1) * MAX_LANES;
            let mut neg_shift: Vec<f64> = (0..width).map(|j| (j % 3) as f64 - 1.0).collect();
            neg_shift[width - 1] = 0.0;
            let z = block_data(rows, width, ld);
            let expected = reference(&z, rows, width, ld, &neg_shift);
            let (sums, block) = run(
                accumulate,
                &z,
                (rows, width, ld),
                &[],
                &mut neg_shift,
                false,
                None,
            );
            assert_eq!(sums, expected, "width {width}, rows {rows}");
            for j in 0..width {
                assert!(block[j * ld + rows..(j + 1) * ld].iter().all(|&v| v == 0.0));
            }
        }
    }
}

#[test]
fn products_and_the_shift_come_before_the_sums() {
    // Columns 2 = 0·1 and 3 = 2·0, the shift set from the block's means (exact here: the
    // means of 8 small integers are multiples of 1/8).
    let (rows, width, ld) = (8, 5, 8);
    let z = block_data(rows, width, ld);
    let products = [product(2, 0, 1), product(3, 2, 0)];
    let mut expected_z = z.clone();
    for r in 0..rows {
        expected_z[2 * ld + r] = z[r] * z[ld + r];
        expected_z[3 * ld + r] = expected_z[2 * ld + r] * z[r];
    }
    let mut expected_shift: Vec<f64> = (0..width)
        .map(|j| -expected_z[j * ld..j * ld + rows].iter().sum::<f64>() / rows as f64)
        .collect();
    expected_shift[width - 1] = 0.0;
    let expected = reference(&expected_z, rows, width, ld, &expected_shift);
    // The first block sets the shift; a later one, the shift known, shifts columns as they
    // are written and the factors (0 and 2) only after the products that read them raw —
    // the same sums.
    let mut neg_shift = vec![0.0; width];
    for set_shift in [true, false] {
        let (sums, _) = run(
            accumulate,
            &z,
            (rows, width, ld),
            &products,
            &mut neg_shift,
            set_shift,
            None,
        );
        assert_eq!(neg_shift, expected_shift, "set_shift {set_shift}");
        assert_eq!(sums, expected, "set_shift {set_shift}");
    }
}

#[test]
fn the_portable_kernel_agrees_with_the_dispatched_one() {
    let (rows, width, ld) = (300, 34, 304);
    let z: Vec<f64> = (0..width * ld)
        .map(|k| ((k as f64) * 0.618_033_988_7).fract() - 0.5)
        .collect();
    let products = [product(7, 1, 2)];
    let (mut sa, mut sb) = (vec![0.0; width], vec![0.0; width]);
    let (fast, _) = run(
        accumulate,
        &z,
        (rows, width, ld),
        &products,
        &mut sa,
        true,
        None,
    );
    let (portable, _) = run(
        kernel::<Portable, 2, 2>,
        &z,
        (rows, width, ld),
        &products,
        &mut sb,
        true,
        None,
    );
    for (x, y) in fast.iter().zip(&portable).chain(sa.iter().zip(&sb)) {
        assert!((x - y).abs() <= 1e-13 * x.abs().max(1.0), "{x} vs {y}");
    }
}

#[test]
fn about_the_inputs_shift_every_kernel_sums_the_tiles_entries_of_the_formed_columns() {
    // Columns 0, 1 evaluated, 2 = 0·1 and 3 = 0·0 (products of the shifted factors, left
    // unshifted), 4 a target, 5 the ones; entries scattered over the triangle.
    let (rows, width, ld) = (300, 6, 304);
    let z: Vec<f64> = (0..width * ld)
        .map(|k| 100.0 + ((k as f64) * 0.618_033_988_7).fract())
        .collect();
    let products = [product(2, 0, 1), product(3, 0, 0)];
    let pairs = [(2, 3), (0, 1), (4, 4), (4, 0), (5, 5), (3, 5), (1, 4)];
    for (shape, kernel_of) in [
        (
            tile_shape(),
            accumulate as fn(Block<'_>, Pass<'_>, &mut Fill<'_>),
        ),
        (PORTABLE_TILE, kernel::<Portable, 2, 2>),
    ] {
        let tiles = TileList::pack(&pairs, shape);
        let mut neg_shift = vec![0.0; width];
        let (sums, block) = run(
            kernel_of,
            &z,
            (rows, width, ld),
            &products,
            &mut neg_shift,
            true,
            Some(&tiles),
        );
        let col = |j: usize| &block[j * ld..][..rows];
        for j in [0, 1, 4] {
            let mean = z[j * ld..][..rows].iter().sum::<f64>() / rows as f64;
            assert!((neg_shift[j] + mean).abs() < 1e-12, "shift of {j}");
            for (v, raw) in col(j).iter().zip(&z[j * ld..]) {
                assert_eq!(*v, raw + neg_shift[j]);
            }
        }
        assert_eq!((neg_shift[2], neg_shift[3], neg_shift[5]), (0.0, 0.0, 0.0));
        for r in 0..rows {
            assert_eq!(col(2)[r], col(0)[r] * col(1)[r]);
            assert_eq!(col(3)[r], col(0)[r] * col(0)[r]);
            assert_eq!(col(5)[r], 1.0);
        }
        for i in 0..width {
            for j in 0..=i {
                let wanted = pairs.iter().any(|&(a, b)| (a.max(b), a.min(b)) == (i, j));
                let got = sums[i + j * width];
                if wanted {
                    let plain: f64 = (0..rows).map(|r| col(i)[r] * col(j)[r]).sum();
                    assert!(
                        (got - plain).abs() <= 1e-12 * plain.abs().max(1.0),
                        "{i},{j}"
                    );
                } else {
                    assert_eq!(got, 0.0, "{i},{j} not wanted");
                }
            }
        }
    }
}
