//! A `.npz` archive of columns read a run of rows at a time, in bounded memory.
//!
//! Each requested column's member is opened on its own file handle, its `.npy` header read,
//! and its values read in order as the runs are asked for: a stored member straight from the
//! file, a deflated one through its own streaming decoder. Nothing is held but one run of rows
//! (and each decoder's window), whatever the archive's size.

use std::fs::File;
use std::io::Read;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ndarray::{Array2, ShapeBuilder};
use ndarray_npy::npy::header::Header;

use crate::error::{CoreError, Result};
use crate::npy::{member_error, missing_key, unequal_columns};
use crate::npy_values::{Item, wrong_type};

/// One requested column: its member and how its values are stored.
#[derive(Debug, Clone)]
struct Member {
    name: String,
    index: usize,
    item: Item,
}

/// The named columns of a `.npz` archive, read in runs of rows.
#[derive(Debug)]
pub struct NpzRows {
    path: PathBuf,
    members: Vec<Member>,
    rows: usize,
}

impl NpzRows {
    /// Opens `path` for the columns `names` and checks their headers, without reading values.
    ///
    /// # Errors
    /// As [`NpzColumns::columns`](crate::npy::NpzColumns::columns): a name that is not a key, a
    /// member that is not a one-dimensional float64 or float32 array, columns of different
    /// lengths, an archive that cannot be read, no names or no rows.
    pub fn open(path: impl AsRef<Path>, names: &[String]) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut archive = open_archive(&path)?;
        let keys: Vec<String> = archive
            .file_names()
            .map(|n| n.strip_suffix(".npy").unwrap_or(n).to_owned())
            .collect();
        let mut members = Vec::with_capacity(names.len());
        let mut rows = None;
        for name in names {
            let Some(index) = keys.iter().position(|k| k == name) else {
                return Err(missing_key(&path, name, &keys));
            };
            let mut member = archive
                .by_index(index)
                .map_err(|e| member_error(&path, name, format!("cannot be read ({e})")))?;
            let header = Header::from_reader(&mut member)
                .map_err(|e| member_error(&path, name, format!("cannot be read ({e})")))?;
            let descriptor = header.type_descriptor.to_string();
            let item = Item::of(&descriptor)
                .ok_or_else(|| member_error(&path, name, wrong_type(&descriptor)))?;
            let [n] = header.shape[..] else {
                return Err(member_error(
                    &path,
                    name,
                    format!(
                        "its array has shape {:?}; an .npz of columns holds one vector per column",
                        header.shape
                    ),
                ));
            };
            match rows {
                None => rows = Some(n),
                Some(first) if first != n => {
                    return Err(unequal_columns(&path, name, n, &names[0], first));
                }
                Some(_) => {}
            }
            members.push(Member {
                name: name.clone(),
                index,
                item,
            });
        }
        match rows {
            Some(rows) if rows > 0 => Ok(Self {
                path,
                members,
                rows,
            }),
            _ => Err(CoreError::Empty(path.display().to_string())),
        }
    }

    /// The number of rows.
    pub fn n_rows(&self) -> usize {
        self.rows
    }

    /// Reads the rows `rows` (clamped to the archive) in runs of `per_run` rows, each a
    /// column-major `run × columns` matrix handed to `each` with its first row, until the rows
    /// end or `each` returns `false`.
    ///
    /// # Errors
    /// A member that cannot be read or ends early (the archive changed since it was opened, or
    /// is corrupt).
    pub fn for_each_run(
        &self,
        rows: Range<usize>,
        per_run: usize,
        each: &mut dyn FnMut(usize, Array2<f64>) -> bool,
    ) -> Result<()> {
        let end = rows.end.min(self.rows);
        let mut start = rows.start.min(end);
        let mut archives = self
            .members
            .iter()
            .map(|_| open_archive(&self.path))
            .collect::<Result<Vec<_>>>()?;
        let mut readers = Vec::with_capacity(self.members.len());
        for (archive, member) in archives.iter_mut().zip(&self.members) {
            let broken = |e: String| member_error(&self.path, &member.name, e);
            let mut reader = archive
                .by_index(member.index)
                .map_err(|e| broken(format!("cannot be read ({e})")))?;
            Header::from_reader(&mut reader)
                .map_err(|e| broken(format!("cannot be read ({e})")))?;
            // The rows before `start` are decoded (a deflated member has no random access) and
            // dropped.
            let skip = (start * member.item.size()) as u64;
            let skipped = std::io::copy(&mut reader.by_ref().take(skip), &mut std::io::sink())
                .map_err(|e| broken(format!("cannot be read ({e})")))?;
            if skipped != skip {
                return Err(broken("it ends before its last value".into()));
            }
            readers.push(reader);
        }
        let mut bytes = Vec::new();
        while start < end {
            let stop = (start + per_run.max(1)).min(end);
            let mut run = Array2::<f64>::zeros((stop - start, self.members.len()).f());
            for ((reader, member), mut column) in
                readers.iter_mut().zip(&self.members).zip(run.columns_mut())
            {
                bytes.resize((stop - start) * member.item.size(), 0);
                reader.read_exact(&mut bytes).map_err(|e| {
                    member_error(
                        &self.path,
                        &member.name,
                        format!("it ends before its last value ({e})"),
                    )
                })?;
                let out = column
                    .as_slice_mut()
                    .expect("a column of a column-major matrix is contiguous");
                member.item.decode(&bytes, out);
            }
            if !each(start, run) {
                break;
            }
            start = stop;
        }
        Ok(())
    }
}

fn open_archive(path: &Path) -> Result<zip::ZipArchive<File>> {
    let file = File::open(path).map_err(|source| CoreError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    zip::ZipArchive::new(file).map_err(|e| CoreError::Npy {
        path: path.to_path_buf(),
        message: format!("not a readable .npz archive ({e})"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::npy::NpzColumns;
    use ndarray::{Array1, array};
    use ndarray_npy::NpzWriter;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// Every run of every size, from every start, equals the archive read whole, for stored and
    /// deflated archives and both value types.
    #[test]
    fn runs_equal_the_archive_read_whole() {
        let dir = tempfile::tempdir().unwrap();
        let a: Array1<f64> = (0..37).map(|i| f64::from(i) * 0.37 - 3.0).collect();
        let b: Array1<f32> = (0..37).map(|i| i as f32 * -1.5e-3).collect();
        for compressed in [false, true] {
            let path = dir.path().join(format!("c{compressed}.npz"));
            let file = File::create(&path).unwrap();
            let mut npz = if compressed {
                NpzWriter::new_compressed(file)
            } else {
                NpzWriter::new(file)
            };
            npz.add_array("b", &b).unwrap();
            npz.add_array("a", &a).unwrap();
            npz.finish().unwrap();
            let wanted = names(&["a", "b"]);
            let whole = NpzColumns::open(&path).unwrap().columns(&wanted).unwrap();
            let source = NpzRows::open(&path, &wanted).unwrap();
            assert_eq!(source.n_rows(), 37);
            for per_run in [1, 5, 36, 37, 100] {
                for start in [0, 1, 17, 36] {
                    let mut got = Vec::new();
                    source
                        .for_each_run(start..30, per_run, &mut |first, run| {
                            got.push((first, run));
                            true
                        })
                        .unwrap();
                    let mut row = start.min(30);
                    for (first, run) in got {
                        assert_eq!(first, row);
                        assert!(run.nrows() <= per_run);
                        let expected = whole.slice(ndarray::s![first..first + run.nrows(), ..]);
                        assert_eq!(run, expected, "{compressed} {per_run} {start}");
                        row += run.nrows();
                    }
                    assert_eq!(row, 30, "every row up to the end");
                }
            }
        }
    }

    #[test]
    fn bad_archives_are_refused_as_when_read_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.npz");
        let mut npz = NpzWriter::new(File::create(&path).unwrap());
        npz.add_array("a", &array![1.0, 2.0]).unwrap();
        npz.add_array("short", &array![1.0]).unwrap();
        npz.add_array("m", &array![[1.0, 2.0]]).unwrap();
        npz.add_array("i", &array![1_i64, 2]).unwrap();
        npz.finish().unwrap();
        let both = |wanted: &[&str]| {
            let streamed = NpzRows::open(&path, &names(wanted))
                .unwrap_err()
                .to_string();
            let whole = NpzColumns::open(&path)
                .unwrap()
                .columns(&names(wanted))
                .unwrap_err()
                .to_string();
            (streamed, whole)
        };
        let (streamed, whole) = both(&["a", "nope"]);
        assert_eq!(streamed, whole);
        let (streamed, whole) = both(&["a", "short"]);
        assert_eq!(streamed, whole);
        let (streamed, whole) = both(&["m"]);
        assert_eq!(streamed, whole);
        let (streamed, _) = both(&["i"]);
        assert!(streamed.contains("only float64 and float32"), "{streamed}");
    }
}
