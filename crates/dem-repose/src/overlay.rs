//! An overlay image showing what was measured: base line (blue), pile contour (yellow), band limits
//! (cyan), edge points (green) and fitted flank lines (red), drawn on the photo, with the angles
//! written on it.
//!
//! # Text
//! The angles go in a white box in the top-left corner, one line each ([`overlay_label`]), and
//! beside each fitted flank line. The text uses a 5×7 pixel bitmap font defined in this module
//! (digits, capitals and `. ° ± + - :`), drawn by hand for this crate: the font crates at hand
//! (`ab_glyph` through `imageproc`) need a font file, and a measurement overlay needs nothing
//! fancier. Glyphs are scaled by an integer factor, `max(1, round(min(W, H)/400))`, so they stay
//! readable on large photos.

use image::{DynamicImage, Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_line_segment_mut};

use crate::{FlankFit, MeasureWarning, PileMeasurement};

/// Glyph width and height in font pixels.
const GLYPH_W: u32 = 5;
const GLYPH_H: u32 = 7;
/// Advance per character and per line, font pixels.
const ADVANCE_X: u32 = GLYPH_W + 1;
const ADVANCE_Y: u32 = GLYPH_H + 3;

/// One glyph: seven rows of five bits, the leftmost pixel in bit 4.
type Glyph = [u8; 7];

/// The glyph of `c` (lower case as upper case); a hollow box for characters the font lacks.
fn glyph(c: char) -> Glyph {
    match c.to_ascii_uppercase() {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '°' => [0x0C, 0x12, 0x12, 0x0C, 0x00, 0x00, 0x00],
        '-' => [0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        '±' => [0x04, 0x04, 0x1F, 0x04, 0x04, 0x00, 0x1F],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        ' ' => [0x00; 7],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        _ => [0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F],
    }
}

/// The text scale for an image: integer font pixels per glyph pixel.
fn text_scale(img: &RgbImage) -> u32 {
    ((f64::from(img.width().min(img.height())) / 400.0).round() as u32).max(1)
}

/// Width and height in image pixels of `lines` at `scale`.
fn text_size(lines: &[String], scale: u32) -> (u32, u32) {
    let columns = lines.iter().map(|l| l.chars().count() as u32).max().unwrap_or(0);
    (columns * ADVANCE_X * scale, lines.len() as u32 * ADVANCE_Y * scale)
}

/// Fills a rectangle, clipped to the image.
fn fill_rect(img: &mut RgbImage, x0: i64, y0: i64, w: u32, h: u32, colour: Rgb<u8>) {
    for y in y0.max(0)..(y0 + i64::from(h)).min(i64::from(img.height())) {
        for x in x0.max(0)..(x0 + i64::from(w)).min(i64::from(img.width())) {
            img.put_pixel(x as u32, y as u32, colour);
        }
    }
}

/// Draws one line of text with its top-left corner at `(x, y)`, clipped to the image.
fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, scale: u32, colour: Rgb<u8>) {
    for (i, c) in text.chars().enumerate() {
        let left = x + i64::from(i as u32 * ADVANCE_X * scale);
        for (row, bits) in glyph(c).iter().enumerate() {
            for column in 0..GLYPH_W {
                if bits & (1 << (GLYPH_W - 1 - column)) != 0 {
                    let px = left + i64::from(column * scale);
                    let py = y + i64::from(row as u32 * scale);
                    fill_rect(img, px, py, scale, scale, colour);
                }
            }
        }
    }
}

/// Draws `lines` in a white box (one character cell of padding) at `(x, y)`.
fn draw_text_box(img: &mut RgbImage, x: i64, y: i64, lines: &[String], scale: u32) {
    let (w, h) = text_size(lines, scale);
    let pad = ADVANCE_X * scale;
    fill_rect(img, x, y, w + 2 * pad, h + pad, Rgb([255, 255, 255]));
    for (k, line) in lines.iter().enumerate() {
        let top = y + i64::from(pad + k as u32 * ADVANCE_Y * scale);
        draw_text(img, x + i64::from(pad), top, line, scale, Rgb([0, 0, 0]));
    }
}

/// The lines written in the overlay's box: each flank's angle (or that it was cut), the mean with
/// its standard uncertainty, the base roll, and a line per warning.
pub fn overlay_label(m: &PileMeasurement) -> Vec<String> {
    let flank = |name: &str, f: &Option<FlankFit>| match f {
        Some(f) => format!("{name} {:.2}°", f.angle_rad.to_degrees()),
        None => format!("{name} CUT"),
    };
    let mut lines = vec![
        flank("LEFT", &m.left),
        flank("RIGHT", &m.right),
        format!("MEAN {:.2}° ± {:.2}°", m.mean_deg(), m.mean_angle_sd_rad.to_degrees()),
        format!("ROLL {:+.2}°", m.base_roll_deg()),
    ];
    for w in &m.warnings {
        lines.push(match w {
            MeasureWarning::ToeCut { flank, .. } => format!("{flank} TOE CUT"),
            MeasureWarning::FlankCut { flank, .. } => format!("{flank} FLANK CUT"),
            MeasureWarning::ApexCut => "APEX CUT".to_owned(),
        });
    }
    lines
}

fn thick_line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], colour: Rgb<u8>, thickness: i32) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = dx.hypot(dy).max(1e-9);
    let (nx, ny) = (-dy / len, dx / len);
    for k in -(thickness / 2)..=(thickness - 1) / 2 {
        let o = f64::from(k);
        draw_line_segment_mut(
            img,
            ((a[0] + o * nx) as f32, (a[1] + o * ny) as f32),
            ((b[0] + o * nx) as f32, (b[1] + o * ny) as f32),
            colour,
        );
    }
}

/// Draws the measurement on a copy of the photo it came from.
pub fn draw_overlay(photo: &DynamicImage, m: &PileMeasurement) -> RgbImage {
    let mut img = photo.to_rgb8();
    let thickness = ((img.width().max(img.height()) as f64 / 500.0).round() as i32).max(1);
    for p in &m.contour {
        let (x, y) = (p[0].round() as i64, p[1].round() as i64);
        if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb([255, 220, 0]));
        }
    }
    thick_line(&mut img, m.base.left, m.base.right, Rgb([40, 90, 255]), thickness);
    for band in &m.band_lines {
        thick_line(&mut img, band[0], band[1], Rgb([0, 220, 220]), thickness.max(2) / 2);
    }
    let scale = text_scale(&img);
    for flank in [&m.left, &m.right].into_iter().flatten() {
        for p in &flank.edge_points {
            draw_filled_circle_mut(
                &mut img,
                (p[0].round() as i32, p[1].round() as i32),
                thickness,
                Rgb([0, 200, 0]),
            );
        }
        // The fitted line, extended by half the band's length each way so it can be judged.
        let [a, b] = flank.line;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        thick_line(
            &mut img,
            [a[0] - 0.5 * dx, a[1] - 0.5 * dy],
            [b[0] + 0.5 * dx, b[1] + 0.5 * dy],
            Rgb([255, 30, 30]),
            thickness,
        );
        // The flank's angle beside the middle of its line, on the outside of the pile.
        let text = vec![format!("{:.2}°", flank.angle_rad.to_degrees())];
        let (w, h) = text_size(&text, scale);
        let (mx, my) = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
        let gap = f64::from(3 * ADVANCE_X * scale);
        let x = match flank.flank {
            crate::Flank::Left => mx - gap - f64::from(w),
            crate::Flank::Right => mx + gap,
        };
        draw_text_box(
            &mut img,
            x.round() as i64,
            (my - 0.5 * f64::from(h)).round() as i64,
            &text,
            scale,
        );
    }
    let margin = i64::from(ADVANCE_X * scale);
    draw_text_box(&mut img, margin, margin, &overlay_label(m), scale);
    img
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Reads back one line drawn by [`draw_text`] at `(x, y)`: each cell must match a glyph
    /// exactly (pixels darker than mid-grey are ink).
    pub(crate) fn read_line(img: &RgbImage, x: u32, y: u32, scale: u32, chars: usize) -> String {
        const ALPHABET: &str = "0123456789.°-+±: ABCDEFGHIJKLMNOPQRSTUVWXYZ";
        let mut out = String::new();
        for i in 0..chars as u32 {
            let left = x + i * ADVANCE_X * scale;
            let mut cell = [0u8; 7];
            for (row, bits) in cell.iter_mut().enumerate() {
                for column in 0..GLYPH_W {
                    let px = left + column * scale + scale / 2;
                    let py = y + row as u32 * scale + scale / 2;
                    let ink = px < img.width()
                        && py < img.height()
                        && img.get_pixel(px, py).0.iter().map(|&c| u32::from(c)).sum::<u32>() < 384;
                    if ink {
                        *bits |= 1 << (GLYPH_W - 1 - column);
                    }
                }
            }
            out.push(ALPHABET.chars().find(|&c| glyph(c) == cell).unwrap_or('?'));
        }
        out
    }

    /// A measurement with one flank cut, built by hand (no image analysis involved).
    fn measurement() -> PileMeasurement {
        use crate::{Band, BaseLine, Flank, Polarity, Sampling};
        let right = FlankFit {
            flank: Flank::Right,
            angle_rad: 41.237f64.to_radians(),
            angle_sd_rad: 0.084f64.to_radians(),
            r_squared: 0.999,
            least_squares_angle_rad: 41.2f64.to_radians(),
            points: 50,
            sampling: Sampling::AcrossBase,
            edge_points: vec![[500.0, 400.0], [560.0, 350.0]],
            line: [[500.0, 400.0], [560.0, 350.0]],
        };
        PileMeasurement {
            left: None,
            mean_angle_rad: right.angle_rad,
            mean_angle_sd_rad: right.angle_sd_rad,
            right: Some(right),
            base: BaseLine {
                left: [0.0, 450.0],
                right: [799.0, 440.0],
                roll_rad: 0.72f64.to_radians(),
                roll_sd_rad: 0.0,
            },
            height_px: 200.0,
            band: Band::default(),
            polarity: Polarity::Dark,
            band_lines: [[[0.0, 410.0], [799.0, 410.0]], [[0.0, 290.0], [799.0, 290.0]]],
            contour: vec![],
            image_size: [800, 600],
            warnings: vec![MeasureWarning::FlankCut {
                flank: Flank::Left,
                border: crate::Border::Left,
            }],
        }
    }

    #[test]
    fn angles_are_written_on_the_overlay() {
        let m = measurement();
        let photo = DynamicImage::ImageRgb8(RgbImage::from_pixel(800, 600, Rgb([90, 120, 90])));
        let img = draw_overlay(&photo, &m);
        let lines = overlay_label(&m);
        assert_eq!(
            lines,
            ["LEFT CUT", "RIGHT 41.24°", "MEAN 41.24° ± 0.08°", "ROLL +0.72°", "left FLANK CUT"]
        );
        let scale = text_scale(&img);
        assert_eq!(scale, 2);
        let origin = ADVANCE_X * scale + ADVANCE_X * scale; // box margin + padding
        for (k, line) in lines.iter().enumerate() {
            let y = origin + k as u32 * ADVANCE_Y * scale;
            let read = read_line(&img, origin, y, scale, line.chars().count());
            assert_eq!(read, line.to_uppercase(), "line {k}");
        }
    }

    #[test]
    fn glyphs_are_distinct_and_text_reads_back() {
        const ALPHABET: &str = "0123456789.°-+±: ABCDEFGHIJKLMNOPQRSTUVWXYZ";
        let glyphs: Vec<Glyph> = ALPHABET.chars().map(glyph).collect();
        for (i, a) in glyphs.iter().enumerate() {
            for b in &glyphs[i + 1..] {
                assert_ne!(a, b, "two characters share a glyph");
            }
        }
        for scale in [1, 3] {
            let mut img = RgbImage::from_pixel(400, 40, Rgb([255, 255, 255]));
            let text = "MEAN 42.66° ± 0.12° ROLL -1.30";
            draw_text(&mut img, 3, 5, text, scale, Rgb([0, 0, 0]));
            let width = (400 / (ADVANCE_X * scale)) as usize;
            let n = text.chars().count().min(width - 1);
            let expected: String = text.chars().take(n).collect();
            assert_eq!(read_line(&img, 3, 5, scale, n), expected, "scale {scale}");
        }
    }
}
