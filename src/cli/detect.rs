//! `sins detect`: the ArUco markers (DICT_4X4_100) in an 8-bit grayscale PNG or binary PGM, by
//! pose-vision's detector (OpenCV's pipeline and defaults, sub-pixel corners).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Instant;

use pose_vision::GrayImage;
use pose_vision::aruco::DICT_4X4_100;
use pose_vision::detect::{DetectedMarker, Detector, DetectorParams};
use serde::Serialize;
use sins_core::io::NamedPath;

use super::CliError;
use super::common::{check_paths, say, say_beside};

/// Most pixels of an input image (2²⁶, e.g. 8192 × 8192): bounds memory and time.
pub const MAX_PIXELS: u64 = 1 << 26;

/// Most bytes read from an input file: a raw image of [`MAX_PIXELS`] and room for a PNG's
/// overhead; a longer file is refused before it fills memory.
const MAX_FILE_BYTES: u64 = 2 * MAX_PIXELS;

/// Arguments of `sins detect`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins detect frame.png
  sins detect frame.pgm --json markers.json

The image must be 8-bit grayscale: a PNG (colour type gray, bit depth 8) or a binary PGM (P5,
maxval up to 255; other maxvals are scaled to 0-255), at most 2^26 pixels.

Output JSON (corners TL, TR, BR, BL of each marker, clockwise in the image, in pixel-centre
coordinates: the centre of pixel (0, 0) is (0, 0); markers in id order):
  {\"image\": {\"width\": W, \"height\": H},
   \"markers\": [{\"id\": 7, \"corners\": [[x, y], [x, y], [x, y], [x, y]]}, ...],
   \"seconds\": detection time without I/O}")]
pub struct DetectArgs {
    /// The image: 8-bit grayscale PNG or binary PGM (P5).
    #[arg(value_name = "IMAGE")]
    pub image: PathBuf,
    /// Write the markers as JSON to this file (written atomically; `-` for stdout).
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Report the corners of the contours, without sub-pixel refinement (OpenCV's default
    /// CORNER_REFINE_NONE).
    #[arg(long)]
    pub no_refine: bool,
}

/// The output file.
#[derive(Serialize)]
struct Output<'a> {
    image: ImageSize,
    markers: &'a [DetectedMarker],
    seconds: f64,
}

#[derive(Serialize)]
struct ImageSize {
    width: usize,
    height: usize,
}

/// Runs `sins detect`.
///
/// # Errors
/// An image that cannot be read or is not 8-bit grayscale (naming what is wrong), or an output
/// that cannot be written.
pub fn run(args: &DetectArgs) -> Result<(), CliError> {
    check_paths(
        &[NamedPath::new("IMAGE", &args.image)],
        &[("--json", args.json.as_deref())],
    )?;
    let image = read_gray_image(&args.image)?;
    let params = DetectorParams {
        refine_corners: !args.no_refine,
        ..DetectorParams::default()
    };
    let mut detector = Detector::new(&DICT_4X4_100, params)?;
    let clock = Instant::now();
    let markers = detector.detect(&image);
    let seconds = clock.elapsed().as_secs_f64();
    let ids: Vec<String> = markers.iter().map(|m| m.id.to_string()).collect();
    let summary = format!(
        "found {} marker(s) in the {} x {} image in {seconds:.6} s{}{}\n",
        markers.len(),
        image.width(),
        image.height(),
        if ids.is_empty() { "" } else { ": ids " },
        ids.join(", ")
    );
    let Some(out) = &args.json else {
        let mut text = summary;
        for m in &markers {
            let c: Vec<String> = m
                .corners
                .iter()
                .map(|p| format!("({:.3}, {:.3})", p.x, p.y))
                .collect();
            text.push_str(&format!("  {:>2}: {}\n", m.id, c.join(" ")));
        }
        return say(&text);
    };
    let output = Output {
        image: ImageSize {
            width: image.width(),
            height: image.height(),
        },
        markers: &markers,
        seconds,
    };
    let bytes = serde_json::to_vec_pretty(&output).map_err(|source| CliError::Json {
        path: out.clone(),
        source,
    })?;
    sins_core::io::write_output(out, &bytes)?;
    say_beside(out, &format!("{}wrote {}\n", summary, out.display()))
}

/// Reads an 8-bit grayscale PNG or binary PGM (P5) of at most [`MAX_PIXELS`] pixels, checking
/// the header's size before allocating the pixels.
///
/// # Errors
/// [`CliError::Invalid`] naming the file and what is wrong: unreadable, too long, neither PNG
/// nor PGM, truncated or corrupt, colour, not 8 bits, zero-sized or too large.
pub fn read_gray_image(path: &Path) -> Result<GrayImage, CliError> {
    let shown = path.display();
    let bad = |what: String| CliError::Invalid(format!("{shown}: {what}"));
    let convert = "convert it to an 8-bit grayscale PNG or binary PGM (e.g. `convert IN -colorspace Gray -depth 8 OUT.png`)";
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot open it: {e}")))?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| bad(format!("cannot read it: {e}")))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(bad(format!(
            "the file is longer than {MAX_FILE_BYTES} bytes, more than an image of at most \
             {MAX_PIXELS} pixels needs"
        )));
    }
    let size_ok = |w: u64, h: u64| {
        if w == 0 || h == 0 {
            Err(bad(format!(
                "the image is {w} x {h} pixels: it has no pixels"
            )))
        } else if w * h > MAX_PIXELS {
            Err(bad(format!(
                "the image is {w} x {h} pixels, above the limit of {MAX_PIXELS} pixels: scale it down"
            )))
        } else {
            Ok(())
        }
    };
    let (w, h, pixels) = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        let mut reader = png::Decoder::new(bytes.as_slice())
            .read_info()
            .map_err(|e| bad(format!("not a readable PNG (truncated or corrupt?): {e}")))?;
        let info = reader.info();
        let (w, h) = (info.width, info.height);
        size_ok(u64::from(w), u64::from(h))?;
        match (info.color_type, info.bit_depth) {
            (png::ColorType::Grayscale, png::BitDepth::Eight) => {}
            (png::ColorType::Grayscale, png::BitDepth::Sixteen) => {
                return Err(bad(format!("a 16-bit grayscale PNG; {convert}")));
            }
            (png::ColorType::Grayscale, depth) => {
                return Err(bad(format!(
                    "a {}-bit grayscale PNG; {convert}",
                    depth as u8
                )));
            }
            (colour, _) => {
                return Err(bad(format!("a colour PNG ({colour:?}); {convert}")));
            }
        }
        let mut buf = vec![0; reader.output_buffer_size()];
        let frame = reader.next_frame(&mut buf).map_err(|e| {
            bad(format!(
                "the PNG's pixel data are truncated or corrupt: {e}"
            ))
        })?;
        buf.truncate(frame.buffer_size());
        (w as usize, h as usize, buf)
    } else if bytes.starts_with(b"P5") {
        let (w, h, maxval, start) = pgm_header(&bytes).map_err(bad)?;
        size_ok(w, h)?;
        if maxval > 255 {
            return Err(bad(format!("a 16-bit PGM (maxval {maxval}); {convert}")));
        }
        let n = (w * h) as usize;
        let data = bytes.get(start..start + n).ok_or_else(|| {
            bad(format!(
                "truncated PGM: {w} x {h} pixels need {n} bytes of data, the file has {}",
                bytes.len() - start
            ))
        })?;
        // Scaled to 0–255, rounded, when white is not 255.
        let scale = |v: u8| ((u64::from(v.min(maxval as u8)) * 255 + maxval / 2) / maxval) as u8;
        let pixels = if maxval == 255 {
            data.to_vec()
        } else {
            data.iter().map(|&v| scale(v)).collect()
        };
        (w as usize, h as usize, pixels)
    } else if bytes.starts_with(b"P2") || bytes.starts_with(b"P3") || bytes.starts_with(b"P6") {
        return Err(bad(format!(
            "an ASCII PGM or a colour PPM, not a binary PGM (P5); {convert}"
        )));
    } else {
        return Err(bad(format!(
            "neither a PNG nor a binary PGM (P5) image; {convert}"
        )));
    };
    GrayImage::from_pixels(w, h, pixels).map_err(|e| bad(e.to_string()))
}

/// A binary PGM's width, height, maxval and the offset of its pixel data (after the single
/// whitespace byte that ends the header); `#` comments are skipped.
fn pgm_header(bytes: &[u8]) -> Result<(u64, u64, u64, usize), String> {
    let mut at = 2;
    let mut fields = [0u64; 3];
    for (k, field) in fields.iter_mut().enumerate() {
        loop {
            match bytes.get(at) {
                Some(b'#') => {
                    while bytes.get(at).is_some_and(|&b| b != b'\n') {
                        at += 1;
                    }
                }
                Some(b) if b.is_ascii_whitespace() => at += 1,
                _ => break,
            }
        }
        let digits = bytes[at.min(bytes.len())..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count();
        let name = ["width", "height", "maxval"][k];
        if digits == 0 {
            return Err(format!("truncated or malformed PGM header: no {name}"));
        }
        let text = std::str::from_utf8(&bytes[at..at + digits]).unwrap_or("");
        *field = text
            .parse()
            .ok()
            .filter(|&v| v <= 1 << 32)
            .ok_or_else(|| format!("PGM {name} {text} is too large"))?;
        at += digits;
    }
    if fields[2] == 0 {
        return Err("PGM maxval 0 is not valid (1 to 255 for 8-bit)".into());
    }
    if !bytes.get(at).is_some_and(|b| b.is_ascii_whitespace()) {
        return Err("truncated or malformed PGM header: no whitespace before the pixels".into());
    }
    Ok((fields[0], fields[1], fields[2], at + 1))
}

#[cfg(test)]
mod tests {
    use super::pgm_header;

    #[test]
    fn pgm_headers_with_comments_and_errors() {
        assert_eq!(pgm_header(b"P5 3 2 255\nabcdef"), Ok((3, 2, 255, 11)));
        assert_eq!(
            pgm_header(b"P5\n# made by hand\n3\n2\n# x\n7 ab"),
            Ok((3, 2, 7, 28))
        );
        assert!(pgm_header(b"P5 3 2").unwrap_err().contains("maxval"));
        assert!(
            pgm_header(b"P5 3 2 255")
                .unwrap_err()
                .contains("whitespace")
        );
        assert!(
            pgm_header(b"P5 99999999999999 2 255 ")
                .unwrap_err()
                .contains("too large")
        );
        assert!(pgm_header(b"P5 3 2 0 ").unwrap_err().contains("maxval 0"));
    }
}
