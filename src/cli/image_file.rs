//! Image files of the command line: 8-bit grayscale PNG.

use pose_vision::GrayImage;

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
