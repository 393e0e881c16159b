//! One `.npy` array's values where they lie (in memory or mapped from the file): its header
//! parsed, its bytes checked against the shape the header gives, and its values decoded into
//! `f64` as they are copied out — float64 or float32, little- or big-endian, C or Fortran order.
//!
//! Decoding on copy instead of viewing the bytes as `f64` in place is what lets a big-endian
//! file (`numpy.save` of a `'>f8'` array, as a conversion from MATLAB or FITS gives) be read
//! like any other, mapped and in runs of rows too, and it needs no alignment of the bytes.

use std::ops::Range;

use ndarray::ArrayViewMut2;
use ndarray_npy::npy::header::{Header, ReadHeaderError};

use crate::error::{CoreError, Result};

/// How an array's values are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Item {
    F64 { big_endian: bool },
    F32 { big_endian: bool },
}

impl Item {
    /// Parses a NumPy type descriptor (`'<f8'`, `'>f4'`, …) as the header prints it; `None`
    /// for any other type.
    pub(crate) fn of(descriptor: &str) -> Option<Self> {
        let text = descriptor.trim_matches('\'');
        let (order, kind) = text.split_at_checked(1)?;
        let big_endian = match order {
            "<" => false,
            ">" => true,
            "=" => cfg!(target_endian = "big"),
            _ => return None,
        };
        match kind {
            "f8" => Some(Self::F64 { big_endian }),
            "f4" => Some(Self::F32 { big_endian }),
            _ => None,
        }
    }

    /// Bytes per value.
    pub(crate) fn size(self) -> usize {
        match self {
            Self::F64 { .. } => 8,
            Self::F32 { .. } => 4,
        }
    }

    /// Decodes `bytes` (whole items) into `out`.
    pub(crate) fn decode(self, bytes: &[u8], out: &mut [f64]) {
        self.decode_strided(bytes, self.size(), out);
    }

    /// Decodes the value at the start of every `stride` bytes of `bytes` into `out`, in order.
    fn decode_strided(self, bytes: &[u8], stride: usize, out: &mut [f64]) {
        fn each<const N: usize>(
            bytes: &[u8],
            stride: usize,
            out: &mut [f64],
            value: impl Fn([u8; N]) -> f64,
        ) {
            for (o, b) in out.iter_mut().zip(bytes.chunks(stride)) {
                // Every chunk starts a whole value: the caller's bytes end with one.
                *o = value(b[..N].try_into().expect("a whole value"));
            }
        }
        match self {
            Self::F64 { big_endian: true } => each(bytes, stride, out, f64::from_be_bytes),
            Self::F64 { big_endian: false } => each(bytes, stride, out, f64::from_le_bytes),
            Self::F32 { big_endian: true } => {
                each(bytes, stride, out, |b| f64::from(f32::from_be_bytes(b)));
            }
            Self::F32 { big_endian: false } => {
                each(bytes, stride, out, |b| f64::from(f32::from_le_bytes(b)));
            }
        }
    }
}

/// The message for values of NumPy type `descriptor`.
pub(crate) fn wrong_type(descriptor: &str) -> String {
    format!(
        "its values are of type {descriptor}; only float64 and float32 arrays can be read \
         (convert with numpy's .astype('float64'))"
    )
}

/// A numeric `.npy` array: its values' bytes, their type, its shape and memory order.
pub(crate) struct Values<'a> {
    /// Exactly the values the shape holds.
    data: &'a [u8],
    item: Item,
    shape: Vec<usize>,
    /// Column-major (Fortran order) rather than row-major.
    fortran: bool,
}

impl<'a> Values<'a> {
    /// The array a whole `.npy` file's `bytes` hold; `fail` turns a message into the caller's
    /// error (naming the file or the member).
    ///
    /// # Errors
    /// A header that cannot be parsed, values of another type than float64 and float32, an
    /// array too large to exist, or bytes missing or left over after it.
    pub(crate) fn parse(bytes: &'a [u8], fail: &dyn Fn(String) -> CoreError) -> Result<Self> {
        let mut rest = bytes;
        let header = Header::from_reader(&mut rest).map_err(|e| match e {
            ReadHeaderError::Io(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => fail(
                "not a readable .npy file (it ends within the header its first bytes announce)"
                    .into(),
            ),
            e => fail(format!("not a readable .npy file ({e})")),
        })?;
        let descriptor = header.type_descriptor.to_string();
        let item = Item::of(&descriptor).ok_or_else(|| fail(wrong_type(&descriptor)))?;
        let len = header
            .shape
            .iter()
            .try_fold(item.size(), |n, &d| n.checked_mul(d))
            .ok_or_else(|| fail("its header describes an array too large to exist".into()))?;
        match rest.len().cmp(&len) {
            std::cmp::Ordering::Less => Err(fail(format!(
                "it is truncated: {} bytes of the array its header describes are missing",
                len - rest.len()
            ))),
            std::cmp::Ordering::Greater => Err(fail(format!(
                "{} bytes follow the array its header describes; the file is not one .npy array",
                rest.len() - len
            ))),
            std::cmp::Ordering::Equal => Ok(Self {
                data: rest,
                item,
                shape: header.shape,
                fortran: header.layout.is_fortran(),
            }),
        }
    }

    pub(crate) fn shape(&self) -> &[usize] {
        &self.shape
    }

    pub(crate) fn item(&self) -> Item {
        self.item
    }

    /// Whether each row's values lie together (C order, or a vector).
    pub(crate) fn is_row_major(&self) -> bool {
        !self.fortran || self.shape.len() < 2
    }

    /// Copies rows `rows` of every column of the (rows × cols) matrix this array is — a vector
    /// being one column — into `out` (`rows.len()` × cols).
    pub(crate) fn copy_rows(&self, rows: Range<usize>, mut out: ArrayViewMut2<'_, f64>) {
        let (n_rows, n_cols) = (self.shape[0], self.shape.get(1).copied().unwrap_or(1));
        debug_assert!(rows.end <= n_rows && out.dim() == (rows.len(), n_cols));
        if rows.is_empty() {
            return;
        }
        let size = self.item.size();
        let mut scratch = Vec::new();
        for (j, mut column) in out.columns_mut().into_iter().enumerate() {
            let (bytes, stride) = if self.is_row_major() {
                let row = n_cols * size;
                (&self.data[rows.start * row + j * size..], row)
            } else {
                let at = (j * n_rows + rows.start) * size;
                (&self.data[at..at + rows.len() * size], size)
            };
            match column.as_slice_mut() {
                Some(out) => self.item.decode_strided(bytes, stride, out),
                None => {
                    scratch.resize(rows.len(), 0.0);
                    self.item.decode_strided(bytes, stride, &mut scratch);
                    column.iter_mut().zip(&scratch).for_each(|(o, v)| *o = *v);
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ndarray::{Array2, ShapeBuilder};

    /// A `.npy` file of `values` (row-major in the file unless `fortran`) of type `descr`.
    pub(crate) fn npy(descr: &str, shape: &str, fortran: bool, values: &[u8]) -> Vec<u8> {
        let mut dict = format!(
            "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
            if fortran { "True" } else { "False" }
        );
        while !(10 + dict.len() + 1).is_multiple_of(64) {
            dict.push(' ');
        }
        dict.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend((dict.len() as u16).to_le_bytes());
        out.extend(dict.as_bytes());
        out.extend(values);
        out
    }

    fn read(bytes: &[u8]) -> Result<Array2<f64>> {
        let values = Values::parse(bytes, &|m| CoreError::Npy {
            path: "t.npy".into(),
            message: m,
        })?;
        let (rows, cols) = (
            values.shape()[0],
            values.shape().get(1).copied().unwrap_or(1),
        );
        let mut out = Array2::zeros((rows, cols).f());
        values.copy_rows(0..rows, out.view_mut());
        Ok(out)
    }

    #[test]
    fn every_byte_order_type_and_memory_order_gives_the_same_matrix() {
        let m = ndarray::array![[1.5, -2.0, 0.1], [3.25, 1e-30, 7.0]];
        let row_major: Vec<f64> = m.iter().copied().collect();
        let col_major: Vec<f64> = m.t().iter().copied().collect();
        let bytes = |v: &[f64], f: fn(f64) -> Vec<u8>| -> Vec<u8> {
            v.iter().flat_map(|&x| f(x)).collect()
        };
        let le8 = |x: f64| x.to_le_bytes().to_vec();
        let be8 = |x: f64| x.to_be_bytes().to_vec();
        let le4 = |x: f64| (x as f32).to_le_bytes().to_vec();
        let be4 = |x: f64| (x as f32).to_be_bytes().to_vec();
        let single = m.mapv(|v| f64::from(v as f32));
        for (descr, f, expected) in [
            ("<f8", le8 as fn(f64) -> Vec<u8>, &m),
            (">f8", be8, &m),
            ("<f4", le4, &single),
            (">f4", be4, &single),
        ] {
            let c = npy(descr, "(2, 3)", false, &bytes(&row_major, f));
            let fortran = npy(descr, "(2, 3)", true, &bytes(&col_major, f));
            assert_eq!(&read(&c).unwrap(), expected, "{descr} C order");
            assert_eq!(&read(&fortran).unwrap(), expected, "{descr} Fortran order");
        }
        // A vector is one column.
        let v = npy(">f8", "(3,)", false, &bytes(&[1.0, 2.0, 3.0], be8));
        assert_eq!(read(&v).unwrap(), ndarray::array![[1.0], [2.0], [3.0]]);
    }

    #[test]
    fn a_run_of_rows_is_the_same_rows_of_the_whole() {
        let m = Array2::from_shape_fn((7, 3), |(i, j)| (i * 10 + j) as f64 - 0.5);
        for fortran in [false, true] {
            let order: Vec<f64> = if fortran {
                m.t().iter().copied().collect()
            } else {
                m.iter().copied().collect()
            };
            let raw: Vec<u8> = order.iter().flat_map(|x| x.to_be_bytes()).collect();
            let file = npy(">f8", "(7, 3)", fortran, &raw);
            let values = Values::parse(&file, &|m| CoreError::Npy {
                path: "t.npy".into(),
                message: m,
            })
            .unwrap();
            // Row-major output too: its columns are strided, and go through the scratch.
            let mut out = Array2::zeros((3, 3));
            values.copy_rows(2..5, out.view_mut());
            assert_eq!(out, m.slice(ndarray::s![2..5, ..]));
        }
    }

    #[test]
    fn sizes_that_do_not_match_the_header_are_refused() {
        let short = npy("<f8", "(2, 2)", false, &[0u8; 24]);
        assert!(read(&short).unwrap_err().to_string().contains("8 bytes"));
        let long = npy("<f8", "(2, 2)", false, &[0u8; 40]);
        assert!(
            read(&long)
                .unwrap_err()
                .to_string()
                .contains("8 bytes follow")
        );
        let huge = npy("<f8", "(4611686018427387904, 4)", false, &[]);
        assert!(read(&huge).unwrap_err().to_string().contains("too large"));
        let cut = npy("<f8", "(2, 2)", false, &[0u8; 32]);
        let cut = read(&cut[..40]).unwrap_err().to_string();
        assert!(cut.contains("ends within the header"), "{cut}");
        let ints = npy("<i8", "(1,)", false, &[0u8; 8]);
        assert!(read(&ints).unwrap_err().to_string().contains("'<i8'"));
    }
}
