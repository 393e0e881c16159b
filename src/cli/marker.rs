//! `sins marker`: one ArUco marker of DICT_4X4_100 as a PNG, pixel-identical to OpenCV's
//! `generateImageMarker`, optionally inside a white quiet zone.

use std::path::PathBuf;

use pose_vision::aruco::marker_image::{MAX_BORDER_BITS, MAX_SIDE_PX};
use pose_vision::aruco::{DICT_4X4_100, marker_image};
use pose_vision::{GrayImage, VisionError};
use sins_core::CoreError;

use super::CliError;
use super::common::{IntArg, Outputs, check_paths, count, say_beside, vision_flags};
use super::image_file::gray_png;

/// Largest quiet zone, in cells.
const MAX_QUIET_ZONE: u64 = 16;

/// Arguments of `sins marker`.
#[derive(clap::Args, Debug)]
#[command(after_help = "\
Examples:
  sins marker --id 7 --pixels 200 --out marker7.png
  sins marker --id 0 --pixels 300 --quiet-zone 1 --out marker0.png

The marker is DICT_4X4_100's (OpenCV's bits), a square of 4 + 2 x B cells (4 data cells and a
black border of B cells each side), drawn exactly as OpenCV's
cv2.aruco.generateImageMarker(dictionary, id, P, borderBits=B): one pixel per cell, resized
to P x P with nearest-neighbour sampling, so cells are P / (4 + 2B) pixels wide, some one pixel
wider than others when P is not a multiple of 4 + 2B.

--quiet-zone CELLS adds a white margin around that P x P image, CELLS cells wide on every side
with a cell taken as P / (4 + 2B) pixels, rounded to the nearest pixel: the file is then
P + 2 x round(CELLS x P / (4 + 2B)) pixels square, the marker in its centre unchanged. Detectors
need white around the black border; leave at least one cell when the marker is printed on
anything dark.")]
pub struct MarkerArgs {
    /// DICT_4X4_100 id, 0 to 99 (the paper's target uses 0 to 39).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub id: IntArg,
    /// Side of the marker image in pixels, at least 4 + 2 x --border-bits, at most 10000.
    #[arg(long, value_name = "P", allow_hyphen_values = true)]
    pub pixels: IntArg,
    /// Write the PNG (8-bit grayscale) to this file.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// White margin around the marker, in cells (0 to 16; see below for its size in pixels).
    #[arg(
        long,
        value_name = "CELLS",
        default_value_t = 0,
        allow_hyphen_values = true
    )]
    pub quiet_zone: IntArg,
    /// Width of the black border in cells, 1 to 16 (OpenCV's default and the detector's
    /// expectation: 1).
    #[arg(
        long,
        value_name = "B",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    pub border_bits: IntArg,
}

/// Runs `sins marker`.
///
/// # Errors
/// An id beyond the dictionary, a side too small for the cells or too large, a bad border or
/// quiet zone (each naming the option), or an output that cannot be written.
pub fn run(args: &MarkerArgs) -> Result<(), CliError> {
    let last_id = DICT_4X4_100.len() as u64 - 1;
    let id = count("--id", args.id, 0..=last_id)?;
    let border = count(
        "--border-bits",
        args.border_bits,
        1..=MAX_BORDER_BITS as u64,
    )?;
    let quiet = count("--quiet-zone", args.quiet_zone, 0..=MAX_QUIET_ZONE)?;
    let cells = 4 + 2 * border;
    let side = count("--pixels", args.pixels, cells as u64..=MAX_SIDE_PX as u64)?;
    let margin = quiet_zone_px(quiet, side, cells);
    let total = side + 2 * margin;
    if total > MAX_SIDE_PX {
        return Err(CoreError::invalid(
            "--quiet-zone",
            quiet,
            format!(
                "with --pixels {side} the image would be {total} px square, above the \
                 {MAX_SIDE_PX} px limit: give a smaller --quiet-zone or --pixels"
            ),
        )
        .into());
    }
    check_paths(&[], &[("--out", Some(&args.out))])?;
    let id = u32::try_from(id).map_err(|_| CliError::Invalid(format!("--id {id} is too large")))?;
    let image = marker_image(&DICT_4X4_100, id, side, border).map_err(named_option)?;
    let image: GrayImage = image.with_margin(margin, 255);
    let mut files = Outputs::default();
    files.add(&args.out, gray_png(&image)?);
    files.write()?;
    say_beside(
        [args.out.as_path()],
        &format!(
            "wrote {} marker {id} ({side} x {side} px, {cells} cells of {:.2} px, quiet zone \
             {margin} px) as a {total} x {total} px PNG to {}\n",
            DICT_4X4_100.name(),
            side as f64 / cells as f64,
            args.out.display()
        ),
    )
}

/// The quiet zone in pixels: `cells` marker cells of `side / grid` pixels, rounded to the
/// nearest pixel (halves up).
fn quiet_zone_px(cells: usize, side: usize, grid: usize) -> usize {
    (2 * cells * side + grid) / (2 * grid)
}

/// The library's argument names as this command's options.
fn named_option(e: VisionError) -> CliError {
    vision_flags(
        e,
        &[
            ("id", "--id"),
            ("side_px", "--pixels"),
            ("border_bits", "--border-bits"),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::quiet_zone_px;

    #[test]
    fn quiet_zone_rounds_to_the_nearest_pixel() {
        assert_eq!(quiet_zone_px(1, 60, 6), 10);
        assert_eq!(quiet_zone_px(1, 50, 6), 8); // 8.33
        assert_eq!(quiet_zone_px(1, 51, 6), 9); // 8.5 rounds up
        assert_eq!(quiet_zone_px(0, 500, 6), 0);
        assert_eq!(quiet_zone_px(2, 7, 6), 2); // 2.33
    }
}
