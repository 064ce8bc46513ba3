//! Decoding PNG and JPEG images with their EXIF orientation applied, and measuring a file.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageReader};

use crate::{MeasureOptions, PileMeasurement, ReposeError, measure_pile};

/// Decodes an in-memory PNG or JPEG (format guessed from the content) and applies its EXIF
/// orientation, so the image is upright as a viewer would show it. `name` labels errors.
pub fn decode_image(bytes: &[u8], name: &str) -> Result<DynamicImage, ReposeError> {
    let decode_error = |source| ReposeError::Decode { name: name.to_owned(), source };
    let reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|source| ReposeError::Io { name: name.to_owned(), source })?;
    let mut decoder = reader.into_decoder().map_err(decode_error)?;
    // A missing or unreadable orientation tag means "as stored", which is how viewers treat it.
    let orientation = decoder.orientation().unwrap_or(image::metadata::Orientation::NoTransforms);
    let mut image = DynamicImage::from_decoder(decoder).map_err(decode_error)?;
    image.apply_orientation(orientation);
    Ok(image)
}

/// Reads and decodes an image file (see [`decode_image`]); errors name the file.
pub fn open_image(path: &Path) -> Result<DynamicImage, ReposeError> {
    let name = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|source| ReposeError::Io { name: name.clone(), source })?;
    decode_image(&bytes, &name)
}

/// Reads, decodes and measures one image file: the image (for an overlay) and its measurement.
/// Every error names the file: reading and decoding errors do already, a measurement error comes
/// wrapped in [`ReposeError::InFile`].
pub fn measure_file(
    path: &Path,
    opts: &MeasureOptions,
) -> Result<(DynamicImage, PileMeasurement), ReposeError> {
    let image = open_image(path)?;
    match measure_pile(&image, opts) {
        Ok(m) => Ok((image, m)),
        Err(source) => {
            Err(ReposeError::InFile { name: path.display().to_string(), source: Box::new(source) })
        }
    }
}
