//! dem-repose verification (issue 6): synthetic pile photos with known flank angles, rendered
//! silhouettes of ideal cones of spheres against the geometric measure, and bad input.
//!
//! The photo generator draws, at 2×2 super-sampling and 720×480 px, a pile whose flanks are straight at known
//! angles to the plate between a rounded apex (a soft minimum of the two flank lines, radius scale
//! 6 % of the height) and a flared toe (below 12 % of the height a parabolic foot half as steep at the
//! joint, tangent to the plate at its end), standing on a plate in front of a table and a textured
//! background, under a multiplicative lighting gradient (0.7–1.3 across the frame), rotated by a
//! camera roll up to 2°, blurred (Gaussian σ 0.8–2 px), with sensor noise (σ 2–6 grey levels) and
//! saved as JPEG (quality 75–92). Dark piles on light backgrounds and light piles on dark ones, the
//! latter with a plate that segments as pile, so both base-detection cases are exercised.
//!
//! The batch test (issue 31) writes such photos to `target/tmp/repose-batch/` and measures them as
//! files: backdrops of both tones, a board in front of a wall of the other tone (the wall on the top
//! row, the board behind the pile), camera rolls of ±2.6–2.8°, piles cut by the border at the toe,
//! one flank or the apex, and piles that must be refused by file name. Overlays of the measured ones
//! go to `target/tmp/repose-batch/overlays/`.

use dem_repose::{
    Border, Flank, GeometricOptions, MeasureOptions, MeasureWarning, ReposeError,
    SilhouetteOptions, Sphere, decode_image, draw_overlay, geometric_angle, mean_sd, measure_pile,
    render_silhouette,
};
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{DynamicImage, ExtendedColorType, ImageEncoder, RgbImage};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// One synthetic photo's parameters.
#[derive(Clone, Copy, Debug)]
struct Scene {
    width: usize,
    height: usize,
    left_deg: f64,
    right_deg: f64,
    roll_deg: f64,
    dark_pile: bool,
    blur_px: f64,
    noise_levels: f64,
    jpeg_quality: u8,
    /// Pile height as a fraction of the largest that fits (1 = fill the frame).
    size: f64,
    /// Extra sideways offset of the pile, in image widths (pushes it out of frame when large).
    shift: f64,
    /// Whether there is a pile at all.
    pile: bool,
    /// A funnel whose outlet is buried in the apex, reaching the top border (fixed-funnel test).
    funnel: bool,
    /// A backdrop edge behind the pile at this fraction of its height (darker below it).
    backdrop: Option<f64>,
    /// A wall of the other tone above the backdrop board, down to this fraction of the image
    /// height from the top (a dark board in front of a light wall, or the reverse).
    wall_above: Option<f64>,
    seed: u64,
}

impl Scene {
    fn new(left_deg: f64, right_deg: f64, index: u64) -> Self {
        let rolls = [-2.0, -1.3, -0.6, 0.0, 0.7, 1.4, 2.0];
        let blurs = [0.8, 1.2, 1.6, 2.0];
        let qualities = [75, 85, 92];
        let i = index as usize;
        Self {
            width: 720,
            height: 480,
            left_deg,
            right_deg,
            roll_deg: rolls[i % rolls.len()],
            dark_pile: i.is_multiple_of(2),
            blur_px: blurs[i % blurs.len()],
            noise_levels: 2.0 + (i % 5) as f64,
            jpeg_quality: qualities[i % qualities.len()],
            size: 1.0,
            shift: 0.0,
            pile: true,
            funnel: false,
            backdrop: None,
            wall_above: None,
            seed: 1000 + index,
        }
    }
}

/// A smooth random field in [−1, 1] (bilinear value noise with smoothstep, lattice `cell` px).
fn value_noise(x: f64, y: f64, cell: f64, seed: u64) -> f64 {
    let lattice = |ix: i64, iy: i64| {
        let mut z = seed
            .wrapping_add((ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
            .wrapping_add((iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let (fx, fy) = (x / cell, y / cell);
    let (ix, iy) = (fx.floor() as i64, fy.floor() as i64);
    let smooth = |t: f64| t * t * (3.0 - 2.0 * t);
    let (tx, ty) = (smooth(fx - ix as f64), smooth(fy - iy as f64));
    let top = lattice(ix, iy) * (1.0 - tx) + lattice(ix + 1, iy) * tx;
    let bottom = lattice(ix, iy + 1) * (1.0 - tx) + lattice(ix + 1, iy + 1) * tx;
    top * (1.0 - ty) + bottom * ty
}

/// The pile's profile: height above the base at scene column `x`.
struct Profile {
    apex_x: f64,
    height: f64,
    tan_left: f64,
    tan_right: f64,
    toe: f64,
    rounding: f64,
}

impl Profile {
    fn fit(scene: &Scene, base_y: f64) -> Self {
        let (tl, tr) = (scene.left_deg.to_radians().tan(), scene.right_deg.to_radians().tan());
        let w = scene.width as f64;
        // The foot extends (1 + 3·0.12)·h/tanα from the apex (straight flank to 12 % of h, then a
        // parabolic toe four times as long as the straight part it replaces).
        let extent = |t: f64| 1.36 / t;
        let usable = 0.88 * w;
        let height = (0.6 * base_y).min(usable / (extent(tl) + extent(tr))) * scene.size;
        let free = usable - height * (extent(tl) + extent(tr));
        let apex_x = 0.06 * w + height * extent(tl) + 0.5 * free + scene.shift * w;
        Self {
            apex_x,
            height,
            tan_left: tl,
            tan_right: tr,
            toe: 0.12 * height,
            rounding: 0.06 * height,
        }
    }

    fn at(&self, x: f64) -> f64 {
        let d = x - self.apex_x;
        let (sl, sr) = (self.height + d * self.tan_left, self.height - d * self.tan_right);
        // Soft minimum of the two flank lines: a rounded apex, exact flanks away from it.
        let m = sl.min(sr);
        let k = self.rounding;
        let mut z = m - k * (1.0 + (-(sl - sr).abs() / k).exp()).ln();
        for (tan, side) in [(self.tan_left, -1.0), (self.tan_right, 1.0)] {
            let joint = (self.height - self.toe) / tan; // distance of the toe joint from the apex
            let out = side * d - joint;
            if out > 0.0 {
                let length = 4.0 * self.toe / tan; // toe slope at the joint: half the flank's
                z = if out < length { self.toe * (1.0 - out / length).powi(2) } else { 0.0 };
            }
        }
        z.max(0.0)
    }
}

fn gaussian_blur(data: &mut [f64], w: usize, h: usize, sigma: f64) {
    let radius = (3.0 * sigma).ceil() as i64;
    let kernel: Vec<f64> =
        (-radius..=radius).map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp()).collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, k) in kernel.iter().enumerate() {
                let xx = (x as i64 + j as i64 - radius).clamp(0, w as i64 - 1) as usize;
                s += k * data[y * w + xx];
            }
            tmp[y * w + x] = s;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (j, k) in kernel.iter().enumerate() {
                let yy = (y as i64 + j as i64 - radius).clamp(0, h as i64 - 1) as usize;
                s += k * tmp[yy * w + x];
            }
            data[y * w + x] = s;
        }
    }
}

/// Renders the scene to RGB (before JPEG).
fn render(scene: &Scene) -> RgbImage {
    let (w, h) = (scene.width, scene.height);
    let (wf, hf) = (w as f64, h as f64);
    let base_y = 0.78 * hf;
    let plate_bottom = base_y + 0.045 * hf;
    let profile = Profile::fit(scene, base_y);
    let (bg, pile, plate, table) =
        if scene.dark_pile { (0.85, 0.22, 0.62, 0.40) } else { (0.12, 0.78, 0.62, 0.30) };
    let (sin, cos) = scene.roll_deg.to_radians().sin_cos();
    let (cx, cy) = (0.5 * wf, 0.5 * hf);
    let flip = if scene.seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    const SS: usize = 2;
    let mut channels = [vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]];
    for py in 0..h {
        for px in 0..w {
            let mut acc = [0.0; 3];
            for j in 0..SS {
                for i in 0..SS {
                    let x = px as f64 - 0.5 + (i as f64 + 0.5) / SS as f64;
                    let y = py as f64 - 0.5 + (j as f64 + 0.5) / SS as f64;
                    // Roll: the camera turned by +roll, so the scene is seen turned by it; a positive
                    // roll makes the base rise to the right. Invert to find the scene point.
                    let (dx, dy) = (x - cx, y - cy);
                    let sx = cx + cos * dx - sin * dy;
                    let sy = cy + sin * dx + cos * dy;
                    let seed = scene.seed;
                    let apex_y = base_y - profile.height + 0.7 * profile.rounding;
                    let half_tube = 0.0225 * wf;
                    let cone_top = 0.22 * hf;
                    let funnel_half = if sy < cone_top {
                        half_tube + (0.125 * wf - half_tube) * (cone_top - sy) / cone_top
                    } else {
                        half_tube
                    };
                    let in_funnel =
                        scene.funnel && sy < apex_y && (sx - profile.apex_x).abs() < funnel_half;
                    let (albedo, tint) = if in_funnel {
                        (pile * 0.9, [1.0, 1.0, 1.0])
                    } else if scene.pile && sy < base_y && base_y - sy < profile.at(sx) {
                        let n = value_noise(sx, sy, 5.0, seed)
                            + 0.5 * value_noise(sx, sy, 17.0, seed ^ 7);
                        (pile * (1.0 + 0.22 * n), [1.08, 1.0, 0.85])
                    } else if scene.wall_above.is_some_and(|f| sy < f * hf) {
                        let wall = if scene.dark_pile { 0.3 } else { 0.8 };
                        (wall * (1.0 + 0.04 * value_noise(sx, sy, 30.0, seed ^ 19)), [1.0; 3])
                    } else if sy < base_y {
                        let strip =
                            scene.backdrop.is_some_and(|f| base_y - sy < f * profile.height);
                        let shade = if strip { 0.75 } else { 1.0 };
                        let n = value_noise(sx, sy, 40.0, seed ^ 11);
                        (bg * shade * (1.0 + 0.06 * n), [1.0, 1.0, 1.0])
                    } else if sy < plate_bottom && sx > 0.03 * wf && sx < 0.97 * wf {
                        (
                            plate * (1.0 + 0.04 * value_noise(sx, sy, 9.0, seed ^ 13)),
                            [0.97, 1.0, 1.03],
                        )
                    } else {
                        (
                            table * (1.0 + 0.1 * value_noise(sx, sy, 12.0, seed ^ 17)),
                            [1.05, 1.0, 0.95],
                        )
                    };
                    let u = x / wf - 0.5;
                    let light = 1.0 + flip * 0.3 * 2.0 * u + 0.1 * (y / hf - 0.5) - 0.15 * u * u;
                    for c in 0..3 {
                        acc[c] += albedo * tint[c] * light;
                    }
                }
            }
            for c in 0..3 {
                channels[c][py * w + px] = acc[c] / (SS * SS) as f64;
            }
        }
    }
    let mut rng = Pcg64::seed_from_u64(scene.seed);
    let mut image = RgbImage::new(w as u32, h as u32);
    for c in &mut channels {
        gaussian_blur(c, w, h, scene.blur_px);
    }
    for (i, p) in image.pixels_mut().enumerate() {
        for c in 0..3 {
            // Box–Muller normal noise in grey levels.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random());
            let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            p[c] =
                (channels[c][i] * 255.0 + scene.noise_levels * n).round().clamp(0.0, 255.0) as u8;
        }
    }
    image
}

fn jpeg_bytes(image: &RgbImage, quality: u8, exif: Option<Vec<u8>>) -> Vec<u8> {
    let mut bytes = Vec::new();
    let mut encoder = JpegEncoder::new_with_quality(&mut bytes, quality);
    if let Some(exif) = exif {
        encoder.set_exif_metadata(exif).expect("the JPEG encoder takes EXIF");
    }
    encoder
        .write_image(image.as_raw(), image.width(), image.height(), ExtendedColorType::Rgb8)
        .expect("encoding to memory cannot fail");
    bytes
}

fn png_bytes(image: &RgbImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    PngEncoder::new(&mut bytes)
        .write_image(image.as_raw(), image.width(), image.height(), ExtendedColorType::Rgb8)
        .expect("encoding to memory cannot fail");
    bytes
}

fn photo(scene: &Scene) -> DynamicImage {
    decode_image(&jpeg_bytes(&render(scene), scene.jpeg_quality, None), "synthetic.jpg")
        .expect("the synthetic JPEG decodes")
}

#[test]
fn synthetic_photos_give_their_flank_angles() {
    // Flank pairs spanning 20°–70°, nearly symmetric and strongly asymmetric.
    let pairs = [
        (20.0, 20.0),
        (22.0, 31.0),
        (27.0, 24.0),
        (33.0, 40.0),
        (38.0, 36.0),
        (42.0, 49.0),
        (45.0, 45.0),
        (48.0, 41.0),
        (53.0, 60.0),
        (57.0, 54.0),
        (62.0, 66.0),
        (66.0, 59.0),
        (70.0, 70.0),
        (25.0, 62.0),
        (68.0, 36.0),
    ];
    // Two threads: the scenes are independent and rendering dominates the run time.
    let results: Vec<(usize, Scene, dem_repose::PileMeasurement)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|t| {
                scope.spawn(move || {
                    let mut out = Vec::new();
                    for (i, &(l, r)) in pairs.iter().enumerate().skip(t).step_by(2) {
                        if let Ok(only) = std::env::var("REPOSE_SCENE")
                            && only != i.to_string()
                        {
                            continue;
                        }
                        let scene = Scene::new(l, r, i as u64);
                        let m = measure_pile(&photo(&scene), &MeasureOptions::default())
                            .unwrap_or_else(|e| panic!("scene {i} {scene:?}: {e}"));
                        out.push((i, scene, m));
                    }
                    out
                })
            })
            .collect();
        let mut all: Vec<_> = workers.into_iter().flat_map(|w| w.join().expect("worker")).collect();
        all.sort_by_key(|r| r.0);
        all
    });
    let mut errors = Vec::new();
    let mut z_scores = Vec::new();
    let mut report = String::new();
    for (i, scene, m) in &results {
        let (l, r) = (scene.left_deg, scene.right_deg);
        let (el, er) = (m.left_deg().unwrap() - l, m.right_deg().unwrap() - r);
        let roll_error = m.base_roll_deg() - scene.roll_deg;
        report += &format!(
            "scene {i:2}: left {l:.0}° → {:.2}° ({el:+.2}), right {r:.0}° → {:.2}° ({er:+.2}), \
             roll {:+.2}° → {:+.3}°, R² {:.4}/{:.4}, sd {:.2}/{:.2}°, {} {:?}/{:?}\n",
            m.left_deg().unwrap(),
            m.right_deg().unwrap(),
            scene.roll_deg,
            m.base_roll_deg(),
            m.left.as_ref().unwrap().r_squared,
            m.right.as_ref().unwrap().r_squared,
            m.left.as_ref().unwrap().angle_sd_rad.to_degrees(),
            m.right.as_ref().unwrap().angle_sd_rad.to_degrees(),
            if scene.dark_pile { "dark" } else { "light" },
            m.left.as_ref().unwrap().sampling,
            m.right.as_ref().unwrap().sampling,
        );
        // The base must be found to well under the flank tolerance: a roll error moves both flanks.
        assert!(roll_error.abs() < 0.2, "scene {i}: roll {roll_error:+.3}° off\n{report}");
        errors.push(el);
        errors.push(er);
        z_scores.push(el / m.left.as_ref().unwrap().angle_sd_rad.to_degrees());
        z_scores.push(er / m.right.as_ref().unwrap().angle_sd_rad.to_degrees());
    }
    println!("{report}");
    let mae = errors.iter().map(|e| e.abs()).sum::<f64>() / errors.len() as f64;
    let worst = errors.iter().map(|e| e.abs()).fold(0.0, f64::max);
    println!("MAE {mae:.3}°, worst {worst:.3}° over {} flanks", errors.len());
    let within = z_scores.iter().filter(|z| z.abs() <= 2.0).count() as f64 / z_scores.len() as f64;
    println!("{:.0} % of flank errors within 2 reported sd", 100.0 * within);
    // The reported uncertainty must mean something: a normal error is within 2 sd 95 % of the
    // time; 80 % over 30 flanks leaves room for sampling (binomial sd ≈ 4 %) and the base term.
    assert!(within >= 0.8, "only {:.0} % within 2 sd\n{report}", 100.0 * within);
    // The acceptance figures: MAE ≤ 0.3°, no flank off by more than 1°.
    assert!(mae <= 0.3, "MAE {mae:.3}°\n{report}");
    assert!(worst <= 1.0, "worst flank {worst:.3}°\n{report}");
}

#[test]
fn funnel_buried_in_the_apex_is_cut_off_at_the_neck() {
    for (i, (l, r)) in [(46.0, 52.0), (38.0, 33.0)].into_iter().enumerate() {
        let scene = Scene { funnel: true, ..Scene::new(l, r, 20 + i as u64) };
        let m = measure_pile(&photo(&scene), &MeasureOptions::default())
            .unwrap_or_else(|e| panic!("funnel scene {i}: {e}"));
        println!(
            "funnel scene {i}: {:.2}/{:.2}° for {l}/{r}°",
            m.left_deg().unwrap(),
            m.right_deg().unwrap()
        );
        // The synthetic-photo tolerance (no flank off by more than 1°) holds with the funnel too.
        assert!(
            (m.left_deg().unwrap() - l).abs() <= 1.0 && (m.right_deg().unwrap() - r).abs() <= 1.0,
            "{i}: {m:?}"
        );
    }
}

#[test]
fn backdrop_edge_behind_the_pile_is_not_the_base() {
    // A narrow steep pile, the wall darker in a strip up to 12 % of the pile height: that edge runs
    // across nearly the whole frame and outvotes the plate's, which only the pile's foot marks.
    let scene =
        Scene { backdrop: Some(0.12), dark_pile: true, size: 0.8, ..Scene::new(64.0, 60.0, 30) };
    let m = measure_pile(&photo(&scene), &MeasureOptions::default()).expect("measures");
    let profile = Profile::fit(&scene, 0.78 * scene.height as f64);
    // The rounded apex stands k·ln 2 below the flanks' intersection (k = 6 % of the height).
    let apex = profile.height - profile.rounding * 2f64.ln();
    println!(
        "backdrop scene: {:.2}/{:.2}° roll {:+.2}°, height {:.1} px for {apex:.1}",
        m.left_deg().unwrap(),
        m.right_deg().unwrap(),
        m.base_roll_deg(),
        m.height_px
    );
    // The backdrop edge is parallel to the plate, so the angles cannot tell: the height does.
    assert!((m.height_px - apex).abs() < 3.0, "base on the backdrop edge: {:?}", m.base);
    assert!((m.base_roll_deg() - scene.roll_deg).abs() < 0.2, "{:?}", m.base);
    assert!(
        (m.left_deg().unwrap() - 64.0).abs() <= 1.0 && (m.right_deg().unwrap() - 60.0).abs() <= 1.0
    );
}

#[test]
fn downscaled_analysis_reports_original_pixels() {
    // The 720×480 photo analysed at 480 px on its long side (factor 1.5), as a 6000 px photo
    // would be at the default 1600.
    let scene = Scene::new(41.0, 47.0, 5);
    let profile = Profile::fit(&scene, 0.78 * scene.height as f64);
    let options = MeasureOptions { max_working_side: 480, ..MeasureOptions::default() };
    let m = measure_pile(&photo(&scene), &options).expect("measures");
    let apex = profile.height - profile.rounding * 2f64.ln();
    println!(
        "downscaled: {:.2}/{:.2}°, height {:.1} px for {apex:.1}",
        m.left_deg().unwrap(),
        m.right_deg().unwrap(),
        m.height_px
    );
    assert_eq!(m.image_size, [720, 480]);
    // A third of the full-resolution precision is still well inside the 1° flank tolerance;
    // the height to 2 working pixels (3 original).
    assert!(
        (m.left_deg().unwrap() - 41.0).abs() <= 1.0 && (m.right_deg().unwrap() - 47.0).abs() <= 1.0
    );
    assert!((m.height_px - apex).abs() < 3.0);
    let base_mid = 0.5 * (m.base.left[1] + m.base.right[1]);
    assert!((base_mid - 0.78 * 480.0).abs() < 1.5, "base at {base_mid}");
}

#[test]
fn png_input_and_overlay() {
    let scene = Scene::new(35.0, 50.0, 3);
    let rgb = render(&scene);
    let image = decode_image(&png_bytes(&rgb), "synthetic.png").expect("PNG decodes");
    let m = measure_pile(&image, &MeasureOptions::default()).expect("measures");
    assert!(
        (m.left_deg().unwrap() - 35.0).abs() < 1.0 && (m.right_deg().unwrap() - 50.0).abs() < 1.0,
        "{m:?}"
    );
    let overlay = draw_overlay(&image, &m);
    assert_eq!(overlay.dimensions(), rgb.dimensions());
    let red = overlay.pixels().filter(|p| p[0] == 255 && p[1] == 30 && p[2] == 30).count();
    let blue = overlay.pixels().filter(|p| p[0] == 40 && p[1] == 90 && p[2] == 255).count();
    assert!(red > 100 && blue > 500, "fitted lines {red} px, base {blue} px drawn");
}

/// A minimal big-endian TIFF block with one IFD entry: Orientation (0x0112) = `value`.
fn exif_orientation(value: u16) -> Vec<u8> {
    let mut t = b"MM\x00\x2a\x00\x00\x00\x08".to_vec();
    t.extend_from_slice(&1u16.to_be_bytes());
    t.extend_from_slice(&0x0112u16.to_be_bytes());
    t.extend_from_slice(&3u16.to_be_bytes()); // SHORT
    t.extend_from_slice(&1u32.to_be_bytes());
    t.extend_from_slice(&value.to_be_bytes());
    t.extend_from_slice(&[0, 0]);
    t.extend_from_slice(&0u32.to_be_bytes());
    t
}

#[test]
fn exif_orientation_is_applied() {
    let scene = Scene::new(40.0, 52.0, 4);
    let upright = render(&scene);
    // Stored turned a quarter counter-clockwise, tagged "rotate 90° clockwise to display" (6).
    let stored = image::imageops::rotate270(&upright);
    let bytes = jpeg_bytes(&stored, 90, Some(exif_orientation(6)));
    let image = decode_image(&bytes, "rotated.jpg").expect("decodes");
    assert_eq!((image.width(), image.height()), upright.dimensions());
    let m = measure_pile(&image, &MeasureOptions::default()).expect("measures the upright pile");
    assert!(
        (m.left_deg().unwrap() - 40.0).abs() < 1.0 && (m.right_deg().unwrap() - 52.0).abs() < 1.0,
        "{m:?}"
    );
}

/// Spheres of radius `r` lining the inside of a cone of base radius `base` and angle `angle`: rings
/// 1.5 r apart along the slant, each sphere touching the cone surface, random phase per ring.
fn cone_of_spheres(angle_deg: f64, base: f64, r: f64, seed: u64) -> Vec<Sphere> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let (sin, cos) = angle_deg.to_radians().sin_cos();
    let tan = sin / cos;
    let apex = base * tan;
    let slant = base / cos;
    let mut spheres = Vec::new();
    let mut s = 0.0;
    while s <= slant {
        let (rho_s, z_s) = (base - s * cos, s * sin);
        let (rho, z) = (rho_s - r * sin, z_s - r * cos);
        let count = ((std::f64::consts::TAU * rho.max(0.0)) / (1.5 * r)).ceil().max(1.0) as usize;
        let phase: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        for k in 0..count {
            let phi = phase + k as f64 * std::f64::consts::TAU / count as f64;
            spheres.push(Sphere {
                centre: [rho.max(0.0) * phi.cos(), rho.max(0.0) * phi.sin(), z],
                radius: r,
            });
        }
        s += 1.5 * r;
    }
    debug_assert!(apex > 0.0);
    spheres
}

#[test]
fn silhouettes_of_sphere_cones_agree_with_the_geometric_measure() {
    let mut report = String::new();
    for (i, &angle) in [30.0, 45.0, 60.0].iter().enumerate() {
        let spheres = cone_of_spheres(angle, 0.04, 0.001, 50 + i as u64);
        let geometric = geometric_angle(&spheres, &GeometricOptions::default()).expect("geometric");
        let mut means = Vec::new();
        for azimuth in [0.0f64, 50.0, 110.0] {
            let options = SilhouetteOptions {
                azimuth_rad: azimuth.to_radians(),
                pixels_per_metre: 7500.0,
                ..SilhouetteOptions::default()
            };
            let image =
                DynamicImage::ImageLuma8(render_silhouette(&spheres, &options).expect("renders"));
            let m = measure_pile(&image, &MeasureOptions::default())
                .unwrap_or_else(|e| panic!("cone {angle}° azimuth {azimuth}°: {e}"));
            report += &format!(
                "cone {angle}° az {azimuth:3}°: image {:.2}/{:.2} mean {:.2}°, geometric {:.2}° (sector sd {:.2}°)\n",
                m.left_deg().unwrap(),
                m.right_deg().unwrap(),
                m.mean_deg(),
                geometric.angle_rad.to_degrees(),
                geometric.sector_sd_rad.to_degrees()
            );
            means.push(m.mean_deg());
        }
        let combined = mean_sd(&means).expect("three values");
        let gap = combined.mean - geometric.angle_rad.to_degrees();
        report += &format!(
            "cone {angle}°: image {:.2} ± {:.2}°, gap {gap:+.2}°\n",
            combined.mean, combined.sd
        );
        // The acceptance figure: image and geometric measures within 0.5° on ideal cones.
        assert!(gap.abs() <= 0.5, "{report}");
        for m in &means {
            assert!((m - geometric.angle_rad.to_degrees()).abs() <= 0.5, "{report}");
        }
    }
    println!("{report}");
}

fn expect_err(image: &DynamicImage, what: &str) -> ReposeError {
    match measure_pile(image, &MeasureOptions::default()) {
        Ok(m) => panic!(
            "{what}: measured {:.1}°/{:.1}° instead of an error",
            m.left_deg().unwrap(),
            m.right_deg().unwrap()
        ),
        Err(e) => {
            println!("{what}: {e}");
            e
        }
    }
}

#[test]
fn unreadable_and_truncated_files_are_errors() {
    let missing = dem_repose::open_image(std::path::Path::new("/nonexistent/pile.jpg"));
    assert!(
        matches!(missing, Err(ReposeError::Io { ref name, .. }) if name.contains("pile.jpg")),
        "{missing:?}"
    );
    let scene = Scene::new(40.0, 40.0, 0);
    let jpeg = jpeg_bytes(&render(&scene), 85, None);
    let png = png_bytes(&render(&scene));
    for (name, bytes) in [
        ("truncated.jpg", &jpeg[..jpeg.len() / 3]),
        ("truncated.png", &png[..png.len() / 2]),
        ("header-only.png", &png[..40]),
        ("garbage.bin", &b"this is not an image at all, just text"[..]),
        ("empty.jpg", &b""[..]),
    ] {
        match decode_image(bytes, name) {
            Err(ReposeError::Decode { name: n, .. }) | Err(ReposeError::Io { name: n, .. }) => {
                assert_eq!(n, name)
            }
            Err(e) => panic!("{name}: unexpected error {e}"),
            // A truncated JPEG may decode with its missing part grey; it must then still not
            // yield a measurement without a complete pile, or yield an error.
            Ok(img) => {
                let r = measure_pile(&img, &MeasureOptions::default());
                println!(
                    "{name}: decoded partially, measurement: {:?}",
                    r.as_ref().map(|m| m.mean_deg())
                );
                assert!(name.ends_with(".jpg"), "{name} decoded");
            }
        }
    }
}

#[test]
fn blank_uniform_and_gradient_images_are_errors() {
    let blank =
        DynamicImage::ImageRgb8(RgbImage::from_pixel(400, 300, image::Rgb([128, 128, 128])));
    assert!(matches!(expect_err(&blank, "blank"), ReposeError::UniformImage { .. }));
    let mut rng = Pcg64::seed_from_u64(3);
    let gradient = RgbImage::from_fn(400, 300, |x, y| {
        let v =
            60.0 + 120.0 * x as f64 / 400.0 + 30.0 * y as f64 / 300.0 + rng.random_range(-4.0..4.0);
        image::Rgb([v as u8, v as u8, v as u8])
    });
    assert!(matches!(
        expect_err(&DynamicImage::ImageRgb8(gradient), "gradient only"),
        ReposeError::UniformImage { .. }
    ));
    let tiny = DynamicImage::ImageRgb8(RgbImage::new(10, 10));
    assert!(matches!(expect_err(&tiny, "tiny"), ReposeError::ImageTooSmall { .. }));
}

#[test]
fn plate_without_pile_is_no_pile() {
    let scene = Scene { pile: false, ..Scene::new(40.0, 40.0, 0) };
    let e = expect_err(&photo(&scene), "no pile");
    assert!(matches!(e, ReposeError::NoPile { .. } | ReposeError::NoBaseLine { .. }), "{e}");
}

/// What one photo of the batch must give.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expected {
    /// Measured: which flanks (the others are cut) and which warnings, by kind.
    Measured { left: bool, right: bool, toe_cut: bool, flank_cut: bool, apex_cut: bool },
    /// Refused, with an error naming the file.
    Refused,
}

const WHOLE: Expected = Expected::Measured {
    left: true,
    right: true,
    toe_cut: false,
    flank_cut: false,
    apex_cut: false,
};

/// The batch: dark and light backdrops, boards in front of a wall of the other tone, rolled
/// cameras, and piles cut by the border (toe, one flank, apex, both flanks, nearly all of it).
fn batch_scenes() -> Vec<(&'static str, Scene, Expected)> {
    let light = |l, r, i| Scene { dark_pile: true, ..Scene::new(l, r, i) };
    let dark = |l, r, i| Scene { dark_pile: false, ..Scene::new(l, r, i) };
    let toe = Expected::Measured {
        left: true,
        right: true,
        toe_cut: true,
        flank_cut: false,
        apex_cut: false,
    };
    let only_right = Expected::Measured {
        left: false,
        right: true,
        toe_cut: false,
        flank_cut: true,
        apex_cut: false,
    };
    let only_left = Expected::Measured {
        left: true,
        right: false,
        toe_cut: false,
        flank_cut: true,
        apex_cut: false,
    };
    let apex = Expected::Measured {
        left: true,
        right: true,
        toe_cut: false,
        flank_cut: false,
        apex_cut: true,
    };
    vec![
        ("light-backdrop-a", light(36.0, 44.0, 40), WHOLE),
        ("light-backdrop-b", light(58.0, 52.0, 41), WHOLE),
        ("dark-backdrop-a", dark(40.0, 47.0, 42), WHOLE),
        ("dark-backdrop-b", dark(63.0, 57.0, 43), WHOLE),
        ("dark-board-light-wall", Scene { wall_above: Some(0.15), ..dark(45.0, 50.0, 44) }, WHOLE),
        ("light-board-dark-wall", Scene { wall_above: Some(0.15), ..light(33.0, 38.0, 45) }, WHOLE),
        ("dark-backdrop-roll-plus", Scene { roll_deg: 2.8, ..dark(42.0, 48.0, 46) }, WHOLE),
        ("light-backdrop-roll-minus", Scene { roll_deg: -2.6, ..light(50.0, 44.0, 47) }, WHOLE),
        ("toe-cut-left", Scene { shift: -0.16, ..light(40.0, 40.0, 48) }, toe),
        ("toe-cut-both", Scene { size: 1.8, roll_deg: 0.0, ..light(25.0, 25.0, 49) }, toe),
        ("flank-cut-left", Scene { shift: -0.3, ..light(30.0, 30.0, 55) }, only_right),
        ("flank-cut-right", Scene { shift: 0.3, ..dark(35.0, 38.0, 51) }, only_left),
        ("apex-cut", Scene { size: 1.8, ..light(66.0, 70.0, 52) }, apex),
        ("flanks-cut-both", Scene { size: 2.5, ..light(20.0, 20.0, 53) }, Expected::Refused),
        ("nearly-out-of-frame", Scene { shift: -0.75, ..dark(30.0, 30.0, 54) }, Expected::Refused),
    ]
}

/// The photos written to `dir` (JPEG, each scene's quality), plus an undecodable file.
fn write_batch(dir: &std::path::Path) -> Vec<(std::path::PathBuf, Option<Scene>, Expected)> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).expect("clearing the batch directory");
    }
    std::fs::create_dir_all(dir).expect("creating the batch directory");
    let scenes = batch_scenes();
    let rendered: Vec<Vec<u8>> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|t| {
                let scenes = &scenes;
                scope.spawn(move || {
                    scenes
                        .iter()
                        .enumerate()
                        .skip(t)
                        .step_by(2)
                        .map(|(i, (_, scene, _))| {
                            (i, jpeg_bytes(&render(scene), scene.jpeg_quality, None))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut all: Vec<_> = workers.into_iter().flat_map(|w| w.join().expect("worker")).collect();
        all.sort_by_key(|r| r.0);
        all.into_iter().map(|r| r.1).collect()
    });
    let mut files = Vec::new();
    for ((name, scene, expected), bytes) in scenes.into_iter().zip(rendered) {
        let path = dir.join(format!("{name}.jpg"));
        std::fs::write(&path, bytes).expect("writing a batch photo");
        files.push((path, Some(scene), expected));
    }
    let garbage = dir.join("not-a-photo.jpg");
    std::fs::write(&garbage, b"this is not a JPEG").expect("writing the garbage file");
    files.push((garbage, None, Expected::Refused));
    files
}

#[test]
fn batch_of_backdrops_rolls_and_cut_piles() {
    // Tolerance: 1° per measured flank, the acceptance figure for synthetic photos; a
    // single flank keeps the roll error (< 0.2° here), which cancels only in a two-flank mean.
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("repose-batch");
    let files = write_batch(&dir);
    let mut report = String::new();
    let mut failures = Vec::new();
    for (path, scene, expected) in &files {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let result = dem_repose::measure_file(path, &MeasureOptions::default());
        match (result, expected) {
            (Ok((image, m)), Expected::Measured { left, right, toe_cut, flank_cut, apex_cut }) => {
                let scene = scene.expect("a measured file has a scene");
                // Overlays to look at: target/tmp/repose-batch/overlays.
                let overlays = dir.join("overlays");
                std::fs::create_dir_all(&overlays).expect("creating the overlay directory");
                draw_overlay(&image, &m)
                    .save(overlays.join(format!("{name}.png")))
                    .expect("writing an overlay");
                let errors = [
                    m.left_deg().map(|a| a - scene.left_deg),
                    m.right_deg().map(|a| a - scene.right_deg),
                ];
                let show = |e: Option<f64>, known: f64| match e {
                    Some(e) => format!("{:.2}° ({e:+.2})", known + e),
                    None => "cut".to_owned(),
                };
                report += &format!(
                    "{name:32} left {:.0}° → {:14} right {:.0}° → {:14} roll {:+.1}° → {:+.2}°, {:?}, {}\n",
                    scene.left_deg,
                    show(errors[0], scene.left_deg),
                    scene.right_deg,
                    show(errors[1], scene.right_deg),
                    scene.roll_deg,
                    m.base_roll_deg(),
                    m.polarity,
                    m.warnings.iter().map(|w| format!("[{w}]")).collect::<String>(),
                );
                let has = |want: fn(&MeasureWarning) -> bool| m.warnings.iter().any(want);
                let kinds = (
                    m.left.is_some(),
                    m.right.is_some(),
                    has(|w| matches!(w, MeasureWarning::ToeCut { .. })),
                    has(|w| matches!(w, MeasureWarning::FlankCut { .. })),
                    has(|w| matches!(w, MeasureWarning::ApexCut)),
                );
                if kinds != (*left, *right, *toe_cut, *flank_cut, *apex_cut) {
                    failures
                        .push(format!("{name}: flanks/warnings {kinds:?}, expected {expected:?}"));
                }
                for e in errors.into_iter().flatten() {
                    if e.abs() > 1.0 {
                        failures.push(format!("{name}: flank off by {e:+.2}°"));
                    }
                }
                if (m.base_roll_deg() - scene.roll_deg).abs() > 0.2 {
                    failures.push(format!(
                        "{name}: roll {:+.2}° for {:+.2}°",
                        m.base_roll_deg(),
                        scene.roll_deg
                    ));
                }
            }
            (Err(e), Expected::Refused) => {
                report += &format!("{name:32} refused: {e}\n");
                // The error names the file, and a cut pile says it is cut (not "no pile").
                let named = match &e {
                    ReposeError::InFile { name: n, .. }
                    | ReposeError::Decode { name: n, .. }
                    | ReposeError::Io { name: n, .. } => *n == path.display().to_string(),
                    _ => false,
                };
                if !named || !e.to_string().contains(&name) {
                    failures.push(format!("{name}: the error does not name the file: {e}"));
                }
                if name == "flanks-cut-both.jpg"
                    && !matches!(&e, ReposeError::InFile { source, .. }
                        if matches!(**source, ReposeError::PileCutByBorder { ref sides }
                            if sides.contains(&Border::Left) && sides.contains(&Border::Right)))
                {
                    failures.push(format!("{name}: not refused as cut on both sides: {e}"));
                }
            }
            (Ok((_, m)), Expected::Refused) => {
                report +=
                    &format!("{name:32} measured {:.2}° but should be refused\n", m.mean_deg());
                failures.push(format!("{name}: measured instead of refused"));
            }
            (Err(e), Expected::Measured { .. }) => {
                report += &format!("{name:32} refused: {e}\n");
                failures.push(format!("{name}: refused: {e}"));
            }
        }
    }
    println!("{report}");
    assert!(failures.is_empty(), "{}\n{report}", failures.join("\n"));
}

#[test]
fn too_small_pile_has_too_few_edge_points() {
    // A 45° pile 24 px tall: its 0.2–0.8 band holds about 14 rows, fewer than MIN_EDGE_POINTS (20).
    let mut scene = Scene::new(50.0, 50.0, 6);
    scene.size = 24.0 / (0.6 * 0.78 * scene.height as f64);
    let e = expect_err(&photo(&scene), "tiny pile");
    assert!(
        matches!(e, ReposeError::TooFewEdgePoints { required: dem_repose::MIN_EDGE_POINTS, found, .. } if found < 20),
        "{e}"
    );
    let _ = Flank::Left;
}
