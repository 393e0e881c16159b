//! Image files of the command line: 8-bit grayscale PNG written; 8-bit (and 1-, 2-, 4-bit)
//! grayscale PNG and 8-bit PGM (binary P5 or ASCII P2) read. Anything else is refused with what
//! it is and how to convert it; sizes are checked from the header before any pixel buffer is
//! allocated, so no file can make a command use more than a bounded amount of memory.

use std::fs::File;
use std::io::{BufRead, BufReader, Cursor, Read};
use std::path::Path;

use pose_vision::GrayImage;
use pose_vision::image::MAX_PIXELS;

use super::CliError;

/// The image as an 8-bit grayscale PNG, in memory (written with the command's other outputs).
///
/// # Errors
/// [`CliError::Invalid`] when the encoder refuses the image (not expected for the sizes the
/// commands accept).
pub fn gray_png(image: &GrayImage) -> Result<Vec<u8>, CliError> {
    let fail = |e: png::EncodingError| CliError::Invalid(format!("cannot encode the PNG: {e}"));
    let (w, h) = (image.width(), image.height());
    let dims = u32::try_from(w)
        .ok()
        .zip(u32::try_from(h).ok())
        .ok_or_else(|| {
            CliError::Invalid(format!("a {w} × {h} image is too large for a PNG file"))
        })?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, dims.0, dims.1);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(fail)?;
    writer.write_image_data(image.pixels()).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(out)
}

/// How to turn another image into one these commands read.
const CONVERT: &str = "convert it to 8-bit grayscale, e.g. `magick IN -colorspace Gray -depth 8 \
                       OUT.png` (ImageMagick) or `python3 -c \"from PIL import Image; \
                       Image.open('IN').convert('L').save('OUT.png')\"`";

/// What the commands read.
const READS: &str = "an 8-bit grayscale PNG or PGM (P5 or P2)";

/// The PNG file signature.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Bytes read before deciding what the file is: the PNG signature and its IHDR chunk.
const HEAD: u64 = 33;

/// Reads an 8-bit grayscale image: PNG (grayscale of 1, 2, 4 or 8 bits, low depths scaled to
/// 0–255) or PGM (binary P5 or ASCII P2, maxval up to 255, scaled to 0–255).
///
/// # Errors
/// [`CliError::Invalid`] starting with the path and saying what is wrong and what to do: a
/// file that cannot be opened or read, is empty, or is not a PNG or PGM (JPEG, BMP, GIF, TIFF,
/// WebP and colour PPM are named); a truncated or corrupt file; zero width or height; more than
/// [`MAX_PIXELS`] pixels; a 16-bit, colour, palette or alpha image.
pub fn read_gray_image(path: &Path) -> Result<GrayImage, CliError> {
    let bad = |what: String| CliError::Invalid(format!("{}: {what}", path.display()));
    let file = File::open(path).map_err(|e| bad(format!("cannot open the image: {e}")))?;
    if file.metadata().is_ok_and(|m| m.is_dir()) {
        return Err(bad(format!("is a directory; give {READS} file")));
    }
    let mut reader = BufReader::new(file);
    let mut head = Vec::new();
    (&mut reader)
        .take(HEAD)
        .read_to_end(&mut head)
        .map_err(|e| bad(format!("cannot read the image: {e}")))?;
    let whole = Cursor::new(head.clone()).chain(reader);
    let result = if head.starts_with(&PNG_SIGNATURE) {
        read_png(&head, chunks::ChunkGuard::new(whole))
    } else if head.starts_with(b"P5") || head.starts_with(b"P2") {
        read_pgm(head[1] == b'5', BufReader::new(whole))
    } else {
        Err(not_an_image(&head))
    };
    result.map_err(bad)
}

/// Why a file with these first bytes is not read.
fn not_an_image(head: &[u8]) -> String {
    if head.is_empty() {
        return format!("the file is empty (0 bytes); give {READS}");
    }
    let known: [(&[u8], &str); 9] = [
        (b"\xff\xd8\xff", "a JPEG image"),
        (b"GIF8", "a GIF image"),
        (b"BM", "a BMP image"),
        (b"II*\0", "a TIFF image"),
        (b"MM\0*", "a TIFF image"),
        (b"P6", "a colour PPM (P6) image"),
        (b"P3", "a colour PPM (P3) image"),
        (b"P4", "a PBM bitmap (P4)"),
        (b"P1", "a PBM bitmap (P1)"),
    ];
    let webp = head.starts_with(b"RIFF") && head.get(8..12) == Some(b"WEBP");
    if head.len() < PNG_SIGNATURE.len() && PNG_SIGNATURE[..].starts_with(head) {
        return format!(
            "truncated PNG: the file ends inside its signature ({} bytes)",
            head.len()
        );
    }
    match known.iter().find(|(magic, _)| head.starts_with(magic)) {
        Some((_, what)) => format!("{what}, which is not read here; {CONVERT}"),
        None if webp => format!("a WebP image, which is not read here; {CONVERT}"),
        None => {
            let bytes: Vec<String> = head.iter().take(8).map(|b| format!("{b:02x}")).collect();
            format!(
                "not a PNG or PGM image (it starts with the bytes {}); give {READS}",
                bytes.join(" ")
            )
        }
    }
}

/// `w × h` checked: neither side zero, at most [`MAX_PIXELS`] pixels.
fn check_size(w: u64, h: u64) -> Result<usize, String> {
    if w == 0 || h == 0 {
        return Err(format!(
            "its header gives a width or height of zero ({w} × {h}): the file is corrupt"
        ));
    }
    match w.checked_mul(h) {
        Some(n) if n <= MAX_PIXELS as u64 => Ok(n as usize),
        _ => Err(format!(
            "its header gives {w} × {h} pixels, more than the {MAX_PIXELS} (2^26) read here; \
             crop or scale the image down"
        )),
    }
}

/// A PNG whose first [`HEAD`] bytes are `head` and whole content `file`.
fn read_png(head: &[u8], file: impl Read) -> Result<GrayImage, String> {
    // IHDR: 4 bytes length, "IHDR", width, height (big-endian u32), bit depth, colour type.
    if head.len() < 26 {
        return Err("truncated PNG: the file ends inside its header".into());
    }
    if &head[12..16] != b"IHDR" {
        return Err("corrupt PNG: its first chunk is not the IHDR header".into());
    }
    let be = |at: usize| u32::from_be_bytes([head[at], head[at + 1], head[at + 2], head[at + 3]]);
    let (w, h, depth, colour) = (be(16), be(20), head[24], head[25]);
    check_size(u64::from(w), u64::from(h))?;
    let kind = match colour {
        0 => None,
        2 => Some("an RGB colour PNG"),
        3 => Some("a palette (indexed-colour) PNG"),
        4 => Some("a grayscale PNG with an alpha channel"),
        6 => Some("an RGBA colour PNG"),
        _ => return Err(format!("corrupt PNG: colour type {colour} does not exist")),
    };
    if let Some(kind) = kind {
        return Err(format!(
            "{kind}, and only grayscale is read here; {CONVERT}"
        ));
    }
    if depth == 16 {
        return Err(format!(
            "a 16-bit grayscale PNG, and only 8 bits are read here; {CONVERT}"
        ));
    }
    // The decoder's own buffers (a row or two, chunks) are bounded by this; the image buffer
    // is ours, sized from the header checked above.
    let limits = png::Limits {
        bytes: 2 * MAX_PIXELS,
    };
    let mut decoder = png::Decoder::new_with_limits(file, limits);
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(png_error)?;
    let mut packed = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut packed).map_err(png_error)?;
    let (w, h) = (w as usize, h as usize);
    let pixels = match depth {
        8 => {
            packed.truncate(w * h);
            packed
        }
        1 | 2 | 4 => unpack(&packed, frame.line_size, w, h, depth),
        _ => {
            return Err(format!(
                "corrupt PNG: bit depth {depth} is not a grayscale depth"
            ));
        }
    };
    GrayImage::from_pixels(w, h, pixels).map_err(|e| format!("corrupt PNG: {e}"))
}

/// The decoder's text with each chunk type it prints in its debug form (`ChunkType { type:
/// IHDR, critical: true, … }`) shortened to its four letters.
fn without_debug_chunk_types(text: &str) -> String {
    const OPEN: &str = "ChunkType { type: ";
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(OPEN) {
        out.push_str(&rest[..start]);
        let after = &rest[start + OPEN.len()..];
        let Some(end) = after.find('}') else {
            out.push_str(&rest[start..]);
            return out;
        };
        out.push_str(after[..end].split(',').next().unwrap_or("").trim());
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    out
}

/// Pixels of `depth` < 8 bits, packed from the most significant bit with rows of `line`
/// bytes, as 8-bit levels (the largest value becomes 255).
fn unpack(packed: &[u8], line: usize, w: usize, h: usize, depth: u8) -> Vec<u8> {
    let per_byte = 8 / usize::from(depth);
    let max = (1u16 << depth) - 1;
    let mut pixels = Vec::with_capacity(w * h);
    for row in packed.chunks(line).take(h) {
        pixels.extend((0..w).map(|x| {
            let shift = 8 - usize::from(depth) * (x % per_byte + 1);
            let v = u16::from(row[x / per_byte] >> shift) & max;
            (v * 255 / max) as u8
        }));
    }
    pixels
}

/// A decoder's error in the reader's words.
fn png_error(e: png::DecodingError) -> String {
    match e {
        png::DecodingError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            "truncated PNG: the file ends early (part of its image data, or its end chunk \
             IEND, is missing)"
                .into()
        }
        png::DecodingError::IoError(e) if e.kind() == std::io::ErrorKind::InvalidData => {
            format!("corrupt PNG: {e}")
        }
        png::DecodingError::IoError(e) => format!("cannot read the PNG: {e}"),
        png::DecodingError::LimitsExceeded => format!(
            "the PNG needs more than {} MiB to decode; it cannot be read here",
            (2 * MAX_PIXELS) >> 20
        ),
        e => {
            let text = e.to_string();
            if text.contains("CRC") {
                // The decoder names the chunk by its debug form; the chunk's four letters say it.
                let chunk = text
                    .split("type: ")
                    .nth(1)
                    .and_then(|rest| rest.get(..4))
                    .map_or(String::new(), |c| format!(" of its {c} chunk"));
                format!(
                    "corrupt PNG: the checksum (CRC){chunk} does not match its data; the file \
                     is damaged"
                )
            } else if text.contains("deflate") {
                "corrupt PNG: its compressed image data (IDAT) are damaged or cut short".into()
            } else {
                format!("corrupt PNG: {}", without_debug_chunk_types(&text))
            }
        }
    }
}

/// A PGM after its magic number (`P5` when `binary`, else `P2`).
fn read_pgm(binary: bool, mut file: impl BufRead) -> Result<GrayImage, String> {
    let mut magic = [0; 2];
    file.read_exact(&mut magic)
        .map_err(|e| format!("cannot read the PGM: {e}"))?;
    let mut field = |name: &str| {
        pgm_number(&mut file)?
            .ok_or_else(|| format!("truncated PGM: the header ends before its {name}"))
    };
    let (w, h, maxval) = (field("width")?, field("height")?, field("maxval")?);
    let n = check_size(w, h)?;
    if maxval == 0 {
        return Err("corrupt PGM: maxval is 0".into());
    }
    if maxval > 255 {
        return Err(format!(
            "a 16-bit PGM (maxval {maxval}), and only 8 bits are read here; {CONVERT}"
        ));
    }
    let raw = if binary {
        let mut raw = Vec::with_capacity(n);
        file.take(n as u64)
            .read_to_end(&mut raw)
            .map_err(|e| format!("cannot read the PGM: {e}"))?;
        raw
    } else {
        let mut raw = Vec::with_capacity(n);
        while raw.len() < n {
            let Some(v) = pgm_number(&mut file)? else {
                break;
            };
            if v > maxval {
                return Err(too_bright(raw.len(), w, v, maxval));
            }
            raw.push(v as u8); // v ≤ maxval ≤ 255
        }
        raw
    };
    if raw.len() < n {
        return Err(format!(
            "truncated PGM: its header gives {w} × {h} = {n} pixels, the file holds {}",
            raw.len()
        ));
    }
    if let Some(k) = raw.iter().position(|&v| u64::from(v) > maxval) {
        return Err(too_bright(k, w, u64::from(raw[k]), maxval));
    }
    let pixels = if maxval == 255 {
        raw
    } else {
        let m = maxval as u32;
        raw.iter()
            .map(|&v| ((u32::from(v) * 255 + m / 2) / m) as u8)
            .collect()
    };
    GrayImage::from_pixels(w as usize, h as usize, pixels).map_err(|e| format!("corrupt PGM: {e}"))
}

/// The error for pixel `k` (row-major, rows of `w`) above maxval.
fn too_bright(k: usize, w: u64, v: u64, maxval: u64) -> String {
    let w = w as usize;
    format!(
        "corrupt PGM: pixel ({}, {}) is {v}, above the header's maxval {maxval}",
        k % w,
        k / w
    )
}

/// The next decimal number of a PGM header or ASCII raster, skipping whitespace and `#`
/// comments, and the one whitespace byte after it (or a comment right after it, through its
/// newline); `None` at the end of the file.
fn pgm_number(file: &mut impl BufRead) -> Result<Option<u64>, String> {
    let fail = |e: std::io::Error| format!("cannot read the PGM: {e}");
    let mut byte = [0u8; 1];
    let mut next = |file: &mut dyn BufRead| -> Result<Option<u8>, String> {
        match file.read(&mut byte).map_err(fail)? {
            0 => Ok(None),
            _ => Ok(Some(byte[0])),
        }
    };
    // Skip whitespace and comments.
    let first = loop {
        match next(file)? {
            None => return Ok(None),
            Some(b'#') => {
                let mut comment = Vec::new();
                file.read_until(b'\n', &mut comment).map_err(fail)?;
            }
            Some(b) if b.is_ascii_whitespace() => {}
            Some(b) => break b,
        }
    };
    let mut value = 0u64;
    let mut digit = Some(first);
    loop {
        match digit {
            Some(d) if d.is_ascii_digit() => {
                // 12 digits are far beyond any size read here, and far from overflowing.
                if value >= 100_000_000_000 {
                    return Err("corrupt PGM: a number in it has more than 12 digits".into());
                }
                value = value * 10 + u64::from(d - b'0');
            }
            None => return Ok(Some(value)),
            Some(d) if d.is_ascii_whitespace() => return Ok(Some(value)),
            // Netpbm: a comment runs from `#` to the end of its line, anywhere in the header,
            // and ends a number as the line's newline would.
            Some(b'#') => {
                let mut comment = Vec::new();
                file.read_until(b'\n', &mut comment).map_err(fail)?;
                return Ok(Some(value));
            }
            Some(d) => {
                return Err(format!(
                    "corrupt PGM: {:?} where a number or a space should be",
                    char::from(d)
                ));
            }
        }
        digit = next(file)?;
    }
}

mod chunks;
#[cfg(test)]
mod tests;
