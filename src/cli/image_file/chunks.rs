//! A PNG's chunk list checked as the decoder reads it: the `png` crate skips every chunk it
//! does not know, critical or not, but the PNG specification (§ 5.4) requires a decoder to
//! refuse an unknown *critical* chunk (upper-case first letter), since the image cannot be
//! shown correctly without it. [`ChunkGuard`] watches the bytes pass and fails the read there.

use std::io::{Error, ErrorKind, Read};

/// The critical chunks of a grayscale PNG the decoder understands.
const KNOWN_CRITICAL: [&[u8; 4]; 4] = [b"IHDR", b"PLTE", b"IDAT", b"IEND"];

/// A reader of a PNG file (from its signature) that fails on an unknown critical chunk.
pub(super) struct ChunkGuard<R> {
    inner: R,
    /// The bytes of the current chunk header read so far (length and type).
    header: [u8; 8],
    filled: usize,
    /// Bytes of the signature, or of a chunk's data and CRC, still to pass before the next
    /// header.
    skip: u64,
}

impl<R: Read> ChunkGuard<R> {
    pub(super) fn new(inner: R) -> Self {
        Self {
            inner,
            header: [0; 8],
            filled: 0,
            skip: 8,
        }
    }

    /// Follows the chunk structure through `bytes`, the next ones read.
    fn follow(&mut self, mut bytes: &[u8]) -> std::io::Result<()> {
        while !bytes.is_empty() {
            if self.skip > 0 {
                let n = usize::try_from(self.skip).map_or(bytes.len(), |s| s.min(bytes.len()));
                self.skip -= n as u64;
                bytes = &bytes[n..];
                continue;
            }
            let n = (8 - self.filled).min(bytes.len());
            self.header[self.filled..self.filled + n].copy_from_slice(&bytes[..n]);
            self.filled += n;
            bytes = &bytes[n..];
            if self.filled == 8 {
                self.filled = 0;
                let kind: [u8; 4] = [
                    self.header[4],
                    self.header[5],
                    self.header[6],
                    self.header[7],
                ];
                if kind[0].is_ascii_uppercase() && !KNOWN_CRITICAL.contains(&&kind) {
                    return Err(Error::new(
                        ErrorKind::InvalidData,
                        format!(
                            "it holds a critical chunk \"{}\" that no PNG standard defines, and \
                             the image cannot be decoded correctly without it",
                            String::from_utf8_lossy(&kind).escape_debug()
                        ),
                    ));
                }
                let length = u32::from_be_bytes([
                    self.header[0],
                    self.header[1],
                    self.header[2],
                    self.header[3],
                ]);
                // The chunk's data and its CRC.
                self.skip = u64::from(length) + 4;
            }
        }
        Ok(())
    }
}

impl<R: Read> Read for ChunkGuard<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.follow(&buf[..n])?;
        Ok(n)
    }
}
