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
use std::sync::atomic::{AtomicBool, Ordering};

use ndarray::{Array2, ShapeBuilder};
use ndarray_npy::npy::header::Header;

use crate::error::{CoreError, Result};
use crate::npy::{member_error, member_index, unequal_columns};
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
    /// Whether a pass has read every member to its end, which checks their CRCs and lengths.
    verified: AtomicBool,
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
            let index = member_index(&path, &keys, name)?;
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
                verified: AtomicBool::new(false),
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
        // The rows read from each member so far.
        let mut read_to = start;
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
            read_to = stop;
            if !each(start, run) {
                break;
            }
            start = stop;
        }
        if !self.verified.load(Ordering::Relaxed) {
            for (reader, member) in readers.iter_mut().zip(&self.members) {
                let left = ((self.rows - read_to) * member.item.size()) as u64;
                verify_rest(reader, left).map_err(|e| member_error(&self.path, &member.name, e))?;
            }
            self.verified.store(true, Ordering::Relaxed);
        }
        Ok(())
    }
}

/// Reads a member on to its end, which must come after exactly `left` more bytes: only a
/// read that reaches the end checks its CRC, so a pass that stops early (the training rows)
/// reads on once, and a member corrupted or longer than its header says is refused as when it
/// is read whole.
fn verify_rest(reader: &mut impl Read, left: u64) -> std::result::Result<(), String> {
    let rest =
        std::io::copy(reader, &mut std::io::sink()).map_err(|e| format!("cannot be read ({e})"))?;
    match rest.cmp(&left) {
        std::cmp::Ordering::Equal => Ok(()),
        std::cmp::Ordering::Less => Err("it ends before its last value".into()),
        std::cmp::Ordering::Greater => Err(format!(
            "it holds {} bytes after the values its header declares; the archive is corrupt",
            rest - left
        )),
    }
}

fn open_archive(path: &Path) -> Result<zip::ZipArchive<File>> {
    let file = crate::npy::open_regular(path)?;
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

    /// A member whose bytes no longer match its CRC, or that holds more than its header says,
    /// is refused by a pass, as when it is read whole — also by a pass that stops early; a
    /// key held twice is refused by name.
    #[test]
    fn corrupt_members_and_repeated_keys_are_refused() {
        use ndarray_npy::WriteNpyExt;
        use std::io::Write;
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, members: &[(&str, Vec<u8>)]| {
            let path = dir.path().join(name);
            let mut zip = zip::ZipWriter::new(File::create(&path).unwrap());
            let stored = zip::write::SimpleFileOptions::default()
                .compression_method(zip::CompressionMethod::Stored);
            for (key, bytes) in members {
                zip.start_file(format!("{key}.npy"), stored).unwrap();
                zip.write_all(bytes).unwrap();
            }
            zip.finish().unwrap();
            path
        };
        let npy = |values: &Array1<f64>| {
            let mut bytes = Vec::new();
            values.write_npy(&mut bytes).unwrap();
            bytes
        };
        let values: Array1<f64> = (0..100).map(f64::from).collect();
        let good = npy(&values);
        let path = write("flipped.npz", &[("a", good.clone())]);
        // One bit of the last value flipped in the file, the CRC left as written.
        let mut file = std::fs::read(&path).unwrap();
        let last = 99.0f64.to_le_bytes();
        let at = file.windows(8).position(|w| w == last).unwrap();
        file[at] ^= 1;
        std::fs::write(&path, &file).unwrap();
        let whole = NpzColumns::open(&path).unwrap().columns(&names(&["a"]));
        assert!(whole.unwrap_err().to_string().contains("checksum"));
        let source = NpzRows::open(&path, &names(&["a"])).unwrap();
        for rows in [0..100, 0..10] {
            let e = source
                .for_each_run(rows, 16, &mut |_, _| true)
                .unwrap_err()
                .to_string();
            assert!(e.contains("member \"a\"") && e.contains("checksum"), "{e}");
        }
        let e = source
            .for_each_run(0..100, 16, &mut |_, _| false)
            .unwrap_err();
        assert!(e.to_string().contains("checksum"), "{e}");
        // 16 bytes after the values.
        let mut long = good.clone();
        long.extend_from_slice(&[0; 16]);
        let path = write("long.npz", &[("a", long)]);
        assert!(
            NpzColumns::open(&path)
                .unwrap()
                .columns(&names(&["a"]))
                .is_err()
        );
        let e = NpzRows::open(&path, &names(&["a"]))
            .unwrap()
            .for_each_run(0..100, 30, &mut |_, _| true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("16 bytes after the values"), "{e}");
        // An intact archive passes, and its check is made once.
        let path = write("fine.npz", &[("a", good.clone()), ("b", good)]);
        let source = NpzRows::open(&path, &names(&["b", "a"])).unwrap();
        source.for_each_run(0..40, 7, &mut |_, _| true).unwrap();
        assert!(source.verified.load(Ordering::Relaxed));
        source.for_each_run(0..100, 7, &mut |_, _| true).unwrap();
        // A key twice.
        let key = "twice".to_string();
        let keys = [key.clone(), "other".into(), key.clone()];
        let e = member_index(Path::new("d.npz"), &keys, &key).unwrap_err();
        assert!(e.to_string().contains("two members of this name"), "{e}");
        assert_eq!(member_index(Path::new("d.npz"), &keys, "other").unwrap(), 1);
    }
}
