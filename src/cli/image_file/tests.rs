use super::*;

/// A PNG of `w × h` of this colour type and depth with `data` as its (packed) rows.
fn png_bytes(w: u32, h: u32, colour: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(colour);
    encoder.set_depth(depth);
    if colour == png::ColorType::Indexed {
        encoder.set_palette(vec![0, 0, 0, 255, 255, 255]);
    }
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(data).unwrap();
    writer.finish().unwrap();
    out
}

/// Writes `bytes` to a file in `dir` and reads it back as an image.
fn read(dir: &tempfile::TempDir, bytes: &[u8]) -> Result<GrayImage, String> {
    let path = dir.path().join("image");
    std::fs::write(&path, bytes).unwrap();
    read_gray_image(&path).map_err(|e| e.to_string())
}

/// Asserts that `bytes` are refused with every needle in the message.
fn refused(dir: &tempfile::TempDir, bytes: &[u8], needles: &[&str]) {
    let e = read(dir, bytes).unwrap_err();
    for n in needles {
        assert!(e.contains(n), "{e:?} lacks {n:?}");
    }
}

fn gray8(w: u32, h: u32) -> Vec<u8> {
    let image = GrayImage::from_fn(w as usize, h as usize, |x, y| (x * 7 + y * 31) as u8);
    gray_png(&image).unwrap()
}

#[test]
fn grayscale_png_and_pgm_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let image = GrayImage::from_fn(13, 7, |x, y| (x * 19 + y * 3) as u8);
    assert_eq!(read(&dir, &gray_png(&image).unwrap()).unwrap(), image);
    // 1-bit and 4-bit grayscale, scaled to 0–255.
    let one = png_bytes(
        3,
        2,
        png::ColorType::Grayscale,
        png::BitDepth::One,
        &[0b1010_0000, 0b0110_0000],
    );
    assert_eq!(
        read(&dir, &one).unwrap().pixels(),
        [255, 0, 255, 0, 255, 255]
    );
    let four = png_bytes(
        3,
        1,
        png::ColorType::Grayscale,
        png::BitDepth::Four,
        &[0x0F, 0x50],
    );
    assert_eq!(read(&dir, &four).unwrap().pixels(), [0, 255, 85]);
    // Binary PGM with a comment, maxval 255, and the same pixels.
    let mut pgm = b"P5\n# made by a test\n13 7\n255\n".to_vec();
    pgm.extend_from_slice(image.pixels());
    assert_eq!(read(&dir, &pgm).unwrap(), image);
    // A comment right after a number ends it (Netpbm, and OpenCV reads these): after the width,
    // and after maxval, where the comment's newline is the byte before the raster.
    let mut tight = b"P5\n13#w\n7 255#max\n".to_vec();
    tight.extend_from_slice(image.pixels());
    assert_eq!(read(&dir, &tight).unwrap(), image);
    // maxval 15 is scaled; ASCII P2 with comments between numbers.
    let mut low = b"P5 2 1 15 ".to_vec();
    low.extend_from_slice(&[15, 7]);
    assert_eq!(read(&dir, &low).unwrap().pixels(), [255, 119]);
    let ascii = b"P2\n3 2 # size\n255\n0 1 2\n# a row\n253 254 255\n";
    assert_eq!(
        read(&dir, ascii).unwrap().pixels(),
        [0, 1, 2, 253, 254, 255]
    );
}

#[test]
fn files_that_are_not_images_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let missing = read_gray_image(&dir.path().join("none.png"))
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("none.png: cannot open the image"),
        "{missing}"
    );
    let is_dir = read_gray_image(dir.path()).unwrap_err().to_string();
    assert!(is_dir.contains("is a directory"), "{is_dir}");
    refused(
        &dir,
        b"",
        &["empty (0 bytes)", "8-bit grayscale PNG or PGM"],
    );
    refused(
        &dir,
        b"hello, world",
        &["not a PNG or PGM image", "68 65 6c 6c"],
    );
    refused(&dir, b"\xff\xd8\xff\xe0rest", &["a JPEG image", "magick"]);
    refused(
        &dir,
        b"P6 1 1 255 abc",
        &["colour PPM", "convert it to 8-bit grayscale"],
    );
    refused(&dir, b"RIFF\0\0\0\0WEBPVP8 ", &["a WebP image"]);
}

#[test]
fn broken_pngs_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = gray8(40, 30);
    refused(&dir, &good[..20], &["truncated PNG", "header"]);
    refused(&dir, &good[..good.len() / 2], &["truncated PNG"]);
    let mut corrupt = good.clone();
    let last = corrupt.len() - 20; // inside the IDAT chunk: its CRC no longer matches
    corrupt[last] ^= 0xff;
    refused(
        &dir,
        &corrupt,
        &["corrupt PNG: the checksum (CRC) of its IDAT chunk does not match"],
    );
    refused(
        &dir,
        &good[..4],
        &["truncated PNG", "inside its signature (4 bytes)"],
    );
    // Everything but the end chunk (the last 12 bytes).
    refused(&dir, &good[..good.len() - 12], &["truncated PNG", "IEND"]);
    let mut not_ihdr = good.clone();
    not_ihdr[12..16].copy_from_slice(b"IDAT");
    refused(&dir, &not_ihdr, &["corrupt PNG", "IHDR"]);
    // Sizes come from the header, before anything is decoded or allocated.
    let mut zero = good.clone();
    zero[16..20].copy_from_slice(&0u32.to_be_bytes());
    refused(&dir, &zero, &["zero", "0 × 30"]);
    let mut huge = good;
    huge[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    refused(&dir, &huge, &["100000 × 100000", "2^26", "crop or scale"]);
}

#[test]
fn pngs_that_are_not_8_bit_grayscale_are_refused_with_advice() {
    let dir = tempfile::tempdir().unwrap();
    use png::{BitDepth, ColorType};
    let cases: [(ColorType, BitDepth, usize, &str); 5] = [
        (
            ColorType::Grayscale,
            BitDepth::Sixteen,
            2,
            "16-bit grayscale",
        ),
        (ColorType::Rgb, BitDepth::Eight, 3, "RGB colour"),
        (ColorType::Indexed, BitDepth::Eight, 1, "palette"),
        (
            ColorType::GrayscaleAlpha,
            BitDepth::Eight,
            2,
            "alpha channel",
        ),
        (ColorType::Rgba, BitDepth::Eight, 4, "RGBA"),
    ];
    for (colour, depth, bytes, what) in cases {
        let file = png_bytes(4, 3, colour, depth, &vec![1; 12 * bytes]);
        refused(&dir, &file, &[what, "convert it to 8-bit grayscale, e.g."]);
    }
}

#[test]
fn broken_pgms_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    refused(&dir, b"P5 0 10 255\n", &["zero", "0 × 10"]);
    refused(
        &dir,
        b"P5 100000 100000 255\n",
        &["100000 × 100000", "2^26"],
    );
    refused(
        &dir,
        b"P5 4 4 65535\n",
        &["16-bit PGM", "maxval 65535", "convert"],
    );
    refused(&dir, b"P5 4 4 0\n", &["corrupt PGM", "maxval is 0"]);
    refused(
        &dir,
        b"P5 4 4 255\nabc",
        &["truncated PGM", "4 × 4 = 16 pixels", "holds 3"],
    );
    refused(&dir, b"P5 4 4", &["truncated PGM", "maxval"]);
    refused(
        &dir,
        b"P5 2 1 100\n\x10\xc8",
        &["pixel (1, 0) is 200", "maxval 100"],
    );
    refused(&dir, b"P2 2 1 100\n10 101\n", &["pixel (1, 0) is 101"]);
    refused(&dir, b"P2 2 2 255\n1 2 3\n", &["truncated PGM", "holds 3"]);
    refused(&dir, b"P5 w 2 255\n", &["corrupt PGM", "'w'"]);
    refused(
        &dir,
        b"P5 99999999999999999 2 255\n",
        &["more than 12 digits"],
    );
}

/// CRC-32 of PNG (ISO 3309), bit by bit: the test's own, independent of the decoder's.
fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |crc, &b| {
        (0..8).fold(crc ^ u32::from(b), |c, _| {
            if c & 1 == 1 {
                (c >> 1) ^ 0xedb8_8320
            } else {
                c >> 1
            }
        })
    })
}

/// `png` with a chunk of this type and data inserted after its IHDR, checksum correct.
fn with_chunk(png: &[u8], kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut chunk = (data.len() as u32).to_be_bytes().to_vec();
    chunk.extend_from_slice(kind);
    chunk.extend_from_slice(data);
    let crc = crc32(&chunk[4..]);
    chunk.extend_from_slice(&crc.to_be_bytes());
    // The signature (8 bytes) and IHDR (4 + 4 + 13 + 4).
    let mut out = png[..33].to_vec();
    out.extend_from_slice(&chunk);
    out.extend_from_slice(&png[33..]);
    out
}

/// An unknown critical chunk is refused, as the PNG specification requires; unknown ancillary
/// ones (lower-case first letter) are skipped, as before.
#[test]
fn an_unknown_critical_chunk_is_refused_and_ancillary_ones_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let good = gray8(40, 30);
    let expected = read(&dir, &good).unwrap();
    // The test's CRC agrees with the file's own (IHDR's, bytes 12..29, CRC at 29..33).
    assert_eq!(crc32(&good[12..29]).to_be_bytes(), good[29..33]);
    let text = with_chunk(&good, b"tEXt", b"Comment\0rendered");
    assert_eq!(read(&dir, &text).unwrap(), expected);
    let private = with_chunk(&good, b"zzZz", &[7; 300]);
    assert_eq!(read(&dir, &private).unwrap(), expected);
    let critical = with_chunk(&good, b"ABCD", &[1, 2, 3]);
    refused(&dir, &critical, &["corrupt PNG", "critical chunk \"ABCD\""]);
    // After a long ancillary chunk too, read through many small buffers.
    let both = with_chunk(&with_chunk(&good, b"QxYz", &[]), b"tEXt", &[b'a'; 20_000]);
    refused(&dir, &both, &["critical chunk \"QxYz\""]);
}

/// The decoder's own words keep no Rust debug dump: a chunk type is its four letters, and a
/// damaged compressed stream is named as such.
#[test]
fn decoder_messages_name_chunks_by_their_letters() {
    assert_eq!(
        without_debug_chunk_types(
            "Chunk ChunkType { type: IHDR, critical: true, private: false, reserved: false, \
             safecopy: false } must appear at most once."
        ),
        "Chunk IHDR must appear at most once."
    );
    assert_eq!(without_debug_chunk_types("plain text"), "plain text");
    let dir = tempfile::tempdir().unwrap();
    let good = gray8(40, 30);
    // A second IHDR after the first.
    let mut twice = good[..33].to_vec();
    twice.extend_from_slice(&good[8..33]);
    twice.extend_from_slice(&good[33..]);
    refused(
        &dir,
        &twice,
        &["corrupt PNG: Chunk IHDR must appear at most once"],
    );
}
