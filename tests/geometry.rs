//! Verification of dem-geometry (issue 4): union mass properties against closed forms and
//! independent integrations, the straw ball-count series, STL round trips, closest points on
//! triangles against brute force, meshes against the analytic primitives they approximate, and
//! bad input.

use dem_geometry::clump::{mass_properties, principal_frame};
use dem_geometry::io::{read_csv, read_liggghts_multisphere};
use dem_geometry::mass::union_moments;
use dem_geometry::mesh::{TriangleMesh, closest_point_on_triangle};
use dem_geometry::primitives::{BoxMode, BoxWall, ConeFrustum, Cylinder, Disc, Plane};
use dem_geometry::rig::{ReposeRig, RigPart};
use dem_geometry::shapes::{self, StrawModel};
use dem_geometry::{Clump, GeometryError, Sphere, Wall, WallContact};
use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

fn sphere(x: f64, y: f64, z: f64, r: f64) -> Sphere {
    Sphere { centre: Vector3::new(x, y, z), radius: r }
}

fn ball_volume(r: f64) -> f64 {
    4.0 / 3.0 * PI * r * r * r
}

/// Volume of the intersection of two balls (radii r1, r2, centres d apart), the lens formula.
fn lens_volume(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        return ball_volume(r1.min(r2));
    }
    PI * (r1 + r2 - d).powi(2)
        * (d * d + 2.0 * d * r2 - 3.0 * r2 * r2 + 2.0 * d * r1 + 6.0 * r1 * r2 - 3.0 * r1 * r1)
        / (12.0 * d)
}

/// Exact moments of a union of balls whose centres lie on the z axis: slices are discs of radius
/// R(z) = max_i √(r_i² − (z − z_i)²); between the break points (ball ends and the planes where
/// two profiles cross) R² is one quadratic, so a 5-point Gauss rule (exact to degree 9) on each
/// piece integrates V = ∫πR², ∫z πR², ∫z² πR² and ∫πR⁴/4 (= ∫x² dV) exactly.
/// Returns (volume, centroid z, ∫(z−g)² dV, ∫x² dV).
fn axisymmetric_reference(balls: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let mut breaks: Vec<f64> = Vec::new();
    for (i, &(zi, ri)) in balls.iter().enumerate() {
        breaks.extend([zi - ri, zi + ri]);
        for &(zj, rj) in &balls[i + 1..] {
            if (zi - zj).abs() > 1e-15 {
                // r_i² − (z − z_i)² = r_j² − (z − z_j)²  ⇒ linear in z.
                breaks.push((ri * ri - rj * rj + zj * zj - zi * zi) / (2.0 * (zj - zi)));
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    let r2 =
        |z: f64| balls.iter().map(|&(zi, ri)| ri * ri - (z - zi) * (z - zi)).fold(0.0, f64::max);
    let nodes = [
        (0.0, 128.0 / 225.0),
        (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let (mut v, mut m1, mut m2, mut qx) = (0.0, 0.0, 0.0, 0.0);
    for w in breaks.windows(2) {
        let (mid, half) = (0.5 * (w[0] + w[1]), 0.5 * (w[1] - w[0]));
        for &(x, weight) in &nodes {
            let z = mid + half * x;
            let area = PI * r2(z);
            let wt = weight * half;
            v += wt * area;
            m1 += wt * area * z;
            m2 += wt * area * z * z;
            qx += wt * PI * r2(z) * r2(z) / 4.0;
        }
    }
    let g = m1 / v;
    (v, g, m2 - g * g * v, qx)
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------- union mass properties

#[test]
fn lens_union_matches_the_analytic_formula() {
    // The issue asks for 0.1 %; the integration is exact in angle and spectrally accurate in z,
    // so 1e-8 relative is asserted (leaving room for the 1e-9 default tolerance).
    for &(r1, r2, d) in &[(1.0, 1.0, 1.0), (1.0, 0.5, 1.2), (2.0, 0.3, 1.9), (1.0, 0.99, 0.05)] {
        let union = ball_volume(r1) + ball_volume(r2) - lens_volume(r1, r2, d);
        // A generic direction, so that no axis of the integration is special.
        let u = Vector3::new(1.0, 0.3, -0.2).normalize() * d;
        let m =
            union_moments(&[sphere(0.0, 0.0, 0.0, r1), sphere(u.x, u.y, u.z, r2)], 1e-9).unwrap();
        assert!(relative(m.volume, union) < 1e-8, "{r1} {r2} {d}: {} vs {union}", m.volume);
        // The error estimate bounds the actual error (the 10-point rule is the one estimated).
        assert!((m.volume - union).abs() <= m.volume_error_estimate.max(1e-13 * union));
    }
}

#[test]
fn a_looser_tolerance_is_honoured() {
    // The tolerance is relative to the sum of the sphere volumes; the adaptive rule must meet it
    // (here it beats it by orders of magnitude, which is the spectral convergence at work).
    for tolerance in [1e-3, 1e-6] {
        let (r1, r2, d) = (1.0, 0.6, 0.9);
        let union = ball_volume(r1) + ball_volume(r2) - lens_volume(r1, r2, d);
        let m = union_moments(&[sphere(0.0, 0.0, 0.0, r1), sphere(0.0, d, 0.0, r2)], tolerance)
            .unwrap();
        let budget = tolerance * (ball_volume(r1) + ball_volume(r2));
        assert!((m.volume - union).abs() <= budget, "{tolerance}: {} vs {union}", m.volume);
        assert!(m.volume_error_estimate <= budget);
    }
}

#[test]
fn three_mutually_overlapping_spheres_without_a_common_point_match_inclusion_exclusion() {
    // Equal spheres on an equilateral triangle of side 1 with r = 0.55: every pair overlaps
    // (0.55 > 0.5) but no point is within r of all three (circumradius 0.577 > r), so
    // V = 3 V_ball − 3 V_lens exactly.
    let r = 0.55;
    let corners = [(0.0, 0.0), (1.0, 0.0), (0.5, 3f64.sqrt() / 2.0)];
    let spheres: Vec<Sphere> = corners.iter().map(|&(x, y)| sphere(x, y, 0.1, r)).collect();
    let reference = 3.0 * ball_volume(r) - 3.0 * lens_volume(r, r, 1.0);
    let m = union_moments(&spheres, 1e-9).unwrap();
    assert!(relative(m.volume, reference) < 1e-8, "{} vs {reference}", m.volume);
}

#[test]
fn collinear_triple_overlap_matches_the_exact_axisymmetric_reference_in_any_orientation() {
    // Three balls overlapping pairwise and all together (the middle one reaches both ends' lens),
    // rotated onto a generic axis so that the integration's polar axis is not special.
    let balls = [(-0.6, 0.7), (0.0, 0.5), (0.5, 0.8)];
    let (v, g, qzz, qxx) = axisymmetric_reference(&balls);
    let axis = Vector3::new(0.3, -0.8, 0.52).normalize();
    let rotation = Rotation3::rotation_between(&Vector3::z(), &axis).unwrap();
    let offset = Vector3::new(0.2, 1.0, -3.0);
    let spheres: Vec<Sphere> = balls
        .iter()
        .map(|&(z, r)| Sphere { centre: offset + rotation * Vector3::new(0.0, 0.0, z), radius: r })
        .collect();
    let m = union_moments(&spheres, 1e-9).unwrap();
    assert!(relative(m.volume, v) < 1e-8, "volume {} vs {v}", m.volume);
    let expected_centroid = offset + rotation * Vector3::new(0.0, 0.0, g);
    assert!((m.centroid - expected_centroid).norm() < 1e-8, "{:?}", m.centroid);
    let local = Matrix3::from_diagonal(&Vector3::new(qxx, qxx, qzz));
    let expected = rotation.matrix() * local * rotation.matrix().transpose();
    assert!((m.second_moments - expected).norm() < 1e-8 * expected.norm());
}

/// A one-sphere clump is a plain sphere, exactly: centroid at its centre, principal frame the
/// identity, three equal moments. The engine takes such a template as a sphere that need not
/// rotate (`ParticleTemplate::is_single_sphere`); the integrated centroid, 1e-20 m off, made every
/// `Sphere` template a rotating clump until engine revision 9.
#[test]
fn a_one_sphere_clump_has_exact_mass_properties() {
    use dem_integrator::template::ParticleTemplate;
    let (r, rho) = (2.5e-3, 2500.0);
    let centre = sphere(0.01, -0.02, 0.03, r);
    let clump = Clump::new(vec![centre], rho).unwrap();
    let mp = &clump.mass_properties;
    assert_eq!(mp.centre_of_mass, centre.centre);
    assert_eq!(mp.principal_axes, UnitQuaternion::identity());
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    assert!(relative(mp.mass, m) < 1e-15);
    assert!(mp.principal_moments.x == mp.principal_moments.y);
    assert!(mp.principal_moments.y == mp.principal_moments.z);
    assert!(relative(mp.principal_moments.x, 0.4 * m * r * r) < 1e-15);
    let template = ParticleTemplate::from_clump("ball", &clump, 0).unwrap();
    assert!(template.is_single_sphere());
}

#[test]
fn inertia_of_a_sphere_and_of_dumbbells() {
    let (r, rho) = (2.5e-3, 800.0);
    let mp = mass_properties(&[sphere(0.01, 0.0, 0.0, r)], rho, None).unwrap();
    let m = rho * ball_volume(r);
    for k in 0..3 {
        // Issue tolerance 0.1 %; asserted 1e-9 (the single sphere needs no quadrature).
        assert!(relative(mp.principal_moments[k], 0.4 * m * r * r) < 1e-9);
    }
    // Separated dumbbell: parallel axes.
    let a = 3e-3;
    let mp =
        mass_properties(&[sphere(-a, 0.0, 0.0, r), sphere(a, 0.0, 0.0, r)], rho, None).unwrap();
    assert!(relative(mp.inertia[(0, 0)], 2.0 * 0.4 * m * r * r) < 1e-9);
    assert!(relative(mp.inertia[(1, 1)], 2.0 * (0.4 * m * r * r + m * a * a)) < 1e-9);
    assert!(relative(mp.inertia[(2, 2)], 2.0 * (0.4 * m * r * r + m * a * a)) < 1e-9);
    // Overlapping dumbbell along z, against the exact axisymmetric reference.
    let (v, _, qzz, qxx) = axisymmetric_reference(&[(-1.5e-3, r), (1.5e-3, r)]);
    let mp =
        mass_properties(&[sphere(0.0, 0.0, -1.5e-3, r), sphere(0.0, 0.0, 1.5e-3, r)], rho, None)
            .unwrap();
    assert!(relative(mp.volume, v) < 1e-8);
    assert!(relative(mp.inertia[(2, 2)], rho * 2.0 * qxx) < 1e-8);
    assert!(relative(mp.inertia[(0, 0)], rho * (qxx + qzz)) < 1e-8);
}

#[test]
fn given_mass_overrides_density() {
    let spheres = vec![sphere(0.0, 0.0, 0.0, 1e-3), sphere(1e-3, 0.0, 0.0, 1e-3)];
    let by_density = Clump::new(spheres.clone(), 500.0).unwrap();
    let by_mass = Clump::with_mass(spheres, 2.0 * by_density.mass_properties.mass).unwrap();
    assert!(relative(by_mass.mass_properties.mass, 2.0 * by_density.mass_properties.mass) < 1e-15);
    assert!(relative(by_mass.density(), 1000.0) < 1e-12);
    let ratio = by_mass.mass_properties.principal_moments.x
        / by_density.mass_properties.principal_moments.x;
    assert!(relative(ratio, 2.0) < 1e-12);
}

#[test]
fn random_clumps_agree_with_monte_carlo() {
    // Independent check of the general case (random overlaps, triple points): hit-or-miss Monte
    // Carlo with 400 000 points in the bounding box. Tolerance: 4 standard errors of the hit
    // fraction, σ = √(p(1−p)/n) × box volume.
    let mut rng = Pcg64::seed_from_u64(11);
    for _ in 0..3 {
        let spheres: Vec<Sphere> = (0..6)
            .map(|_| {
                sphere(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.4..0.9),
                )
            })
            .collect();
        let m = union_moments(&spheres, 1e-9).unwrap();
        let b = dem_geometry::clump::sphere_bounds(&spheres);
        let n = 400_000;
        let mut hits = 0usize;
        let mut centroid = Vector3::zeros();
        for _ in 0..n {
            let p = Vector3::new(
                rng.random_range(b.min.x..b.max.x),
                rng.random_range(b.min.y..b.max.y),
                rng.random_range(b.min.z..b.max.z),
            );
            if spheres.iter().any(|s| (p - s.centre).norm_squared() <= s.radius * s.radius) {
                hits += 1;
                centroid += p;
            }
        }
        let box_volume = (b.max - b.min).product();
        let p = hits as f64 / n as f64;
        let estimate = p * box_volume;
        let sigma = (p * (1.0 - p) / n as f64).sqrt() * box_volume;
        assert!((m.volume - estimate).abs() < 4.0 * sigma, "{} vs {estimate} ± {sigma}", m.volume);
        // Centroid: each coordinate's standard error is below extent/√hits; allow 4 of them.
        let centroid = centroid / hits as f64;
        let extent = (b.max - b.min).max();
        assert!((m.centroid - centroid).norm() < 4.0 * extent / (hits as f64).sqrt());
    }
}

#[test]
fn straw_principal_axis_is_its_axis() {
    let spheres = shapes::straw(5e-3, 10e-3, StrawModel::Resolved(2)).unwrap();
    let direction = Vector3::new(0.2, 0.9, -0.4).normalize();
    let rotation = Rotation3::rotation_between(&Vector3::x(), &direction).unwrap();
    let turned: Vec<Sphere> = spheres
        .iter()
        .map(|s| Sphere {
            centre: rotation * s.centre + Vector3::new(1.0, 2.0, 3.0),
            radius: s.radius,
        })
        .collect();
    let clump = Clump::new(turned, 300.0).unwrap();
    let axes = clump.mass_properties.principal_axes.to_rotation_matrix();
    let first = axes.matrix().column(0).into_owned();
    // Smallest moment about the long axis; 1e-6 rad allows for the model's slight asymmetry.
    assert!(first.dot(&direction).abs() > 1.0 - 1e-6, "{first:?}");
    // The body frame puts it on x with a diagonal inertia.
    let body = clump.body_frame_spheres();
    let again = mass_properties(&body, 300.0, None).unwrap();
    let off_diagonal = again.inertia - Matrix3::from_diagonal(&again.inertia.diagonal());
    assert!(off_diagonal.norm() < 1e-9 * again.inertia.norm());
    let (moments, _) = principal_frame(&again.inertia);
    assert!((moments - clump.mass_properties.principal_moments).norm() < 1e-9 * moments.norm());
}

// ---------------------------------------------------------------- the ball-count series

#[test]
fn ball_count_series_converges_towards_the_cylinder() {
    let (d, l) = (5e-3, 10e-3);
    let errors: Vec<_> = [3usize, 4, 5, 7, 16, 253]
        .iter()
        .map(|&n| {
            let model = StrawModel::for_ball_count(d, l, n);
            let s = shapes::straw(d, l, model).unwrap();
            assert_eq!(s.len(), n);
            shapes::cylinder_errors(&s, d, l).unwrap()
        })
        .collect();
    for pair in errors.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        assert!(b.volume.abs() < a.volume.abs(), "volume {a:?} → {b:?}");
        assert!(b.axial_inertia.abs() < a.axial_inertia.abs(), "axial {a:?} → {b:?}");
        assert!(
            b.transverse_inertia.abs() < a.transverse_inertia.abs(),
            "transverse {a:?} → {b:?}"
        );
        assert!(a.length.abs() < 1e-12 && b.length.abs() < 1e-12);
    }
    // Rows tend to the capsule, 1 − d/(3L) of the cylinder's volume.
    let capsule = -d / (3.0 * l);
    assert!(errors[4].volume > capsule - 0.01 && errors[4].volume < capsule + 0.01);
    // The resolved family converges onto the cylinder.
    let resolved: Vec<f64> = (1..=4)
        .map(|j| {
            let s = shapes::straw(d, l, StrawModel::Resolved(j)).unwrap();
            shapes::cylinder_errors(&s, d, l).unwrap().volume.abs()
        })
        .collect();
    for pair in resolved.windows(2) {
        assert!(pair[1] < pair[0], "{resolved:?}");
    }
    assert!(resolved[3] < 0.05, "{resolved:?}");
}

#[test]
fn study_shell_and_film() {
    let shell = shapes::study_hollow_straw().unwrap();
    assert_eq!(shell.len(), 180);
    for s in &shell {
        let rho = s.centre.y.hypot(s.centre.z);
        assert!(rho + s.radius <= 2.5e-3 + 1e-12 && rho - s.radius >= 1.5e-3 - 1e-12);
        assert!(s.centre.x.abs() + s.radius <= 3.5e-3 + 1e-12);
    }
    let film = Clump::new(shapes::study_film().unwrap(), 920.0).unwrap();
    assert_eq!(film.spheres.len(), 100);
    // Touching spheres: the union is the sum.
    assert!(relative(film.mass_properties.volume, 100.0 * ball_volume(0.5e-3)) < 1e-9);
    let extents = film.principal_extents();
    assert!((extents.x - 10e-3).abs() < 1e-12 && (extents.z - 1e-3).abs() < 1e-12);
}

#[test]
fn scaling_keeps_density_and_scales_inertia_by_the_fifth_power() {
    let clump = Clump::new(shapes::study_hollow_straw().unwrap(), 300.0).unwrap();
    let scaled = clump.scaled(1.5).unwrap();
    let direct = Clump::new(scaled.spheres.clone(), 300.0).unwrap();
    assert!(relative(scaled.mass_properties.mass, direct.mass_properties.mass) < 1e-8);
    for k in 0..3 {
        assert!(
            relative(
                scaled.mass_properties.principal_moments[k],
                direct.mass_properties.principal_moments[k]
            ) < 1e-7
        );
    }
}

// ---------------------------------------------------------------- files

#[test]
fn coordinate_files_in_the_wild() {
    // CRLF, comments, blank lines, a header with units, scientific notation.
    let text =
        "# straw\r\nx [m],y [m],z [m],r [m]\r\n\r\n1e-3, 0, 0, 5E-4\r\n-1.0e-3,0,0,0.0005\r\n";
    let s = read_csv(text, "wild.csv").unwrap();
    assert_eq!(s.len(), 2);
    assert_eq!(s[1].centre.x, -1e-3);
    // The peer's own template, as its clump deck reads it (`benches/liggghts/in.pour-clumps`).
    let peer = read_liggghts_multisphere(
        include_str!("../benches/liggghts/straw7.multisphere"),
        "straw7",
        1e-3,
    )
    .unwrap();
    assert_eq!(peer.len(), 7);
    let ours = shapes::straw(5e-3, 10e-3, StrawModel::Row(peer.len())).unwrap();
    for (a, b) in peer.iter().zip(&ours) {
        // The template prints 6 decimals of millimetres.
        assert!((a.centre - b.centre).norm() < 1e-9 && (a.radius - b.radius).abs() < 1e-12);
    }
}

#[test]
fn bad_coordinate_input_gives_clear_errors() {
    let expect_parse = |text: &str, line: usize| match read_csv(text, "bad.csv") {
        Err(GeometryError::Parse { line: l, file, .. }) => {
            assert_eq!((l, file.as_str()), (line, "bad.csv"), "{text:?}")
        }
        other => panic!("{text:?}: expected a parse error, got {other:?}"),
    };
    expect_parse("0,0,0,1\n0,0,1\n", 2); // too few values
    expect_parse("0,0,0,1\n0,0,0,1,2\n", 2); // too many
    expect_parse("0,0,0,1\n0,0,zero,1\n", 2); // not a number
    expect_parse("0,0,0,0\n", 1); // zero radius
    expect_parse("0,0,0,-1\n", 1); // negative radius
    expect_parse("nan,0,0,1\n", 1); // NaN (reads as a header candidate: rejected)
    expect_parse("0,NaN,0,1\n", 1); // NaN value
    expect_parse("0,inf,0,1\n", 1); // infinite value
    expect_parse("a,b,c,d\n0,0,0,1\n", 1); // not a header
    assert!(matches!(read_csv("", "empty.csv"), Err(GeometryError::InvalidClump(_))));
    assert!(matches!(read_csv("x,y,z,r\n", "empty.csv"), Err(GeometryError::InvalidClump(_))));
    assert!(matches!(Clump::new(Vec::new(), 1000.0), Err(GeometryError::InvalidClump(_))));
    assert!(matches!(
        Clump::new(vec![sphere(0.0, 0.0, 0.0, 0.0)], 1000.0),
        Err(GeometryError::InvalidClump(_))
    ));
    assert!(matches!(
        Clump::new(vec![sphere(f64::NAN, 0.0, 0.0, 1.0)], 1000.0),
        Err(GeometryError::InvalidClump(_))
    ));
    assert!(Clump::new(vec![sphere(0.0, 0.0, 0.0, 1.0)], f64::NAN).is_err());
    assert!(Clump::with_mass(vec![sphere(0.0, 0.0, 0.0, 1.0)], -1.0).is_err());
}

// ---------------------------------------------------------------- STL

fn same_triangles(a: &TriangleMesh, b: &TriangleMesh, tolerance: f64) {
    assert_eq!(a.len(), b.len());
    for (ta, tb) in a.triangles().zip(b.triangles()) {
        for k in 0..3 {
            assert!((ta[k] - tb[k]).norm() <= tolerance, "{ta:?} vs {tb:?}");
        }
    }
}

#[test]
fn stl_round_trip_binary_and_ascii() {
    let mesh = ReposeRig::default().to_mesh(48).unwrap();
    // STL stores f32: a rig coordinate of ≤ 0.2 m is kept to ≤ 0.2 × 2⁻²⁴ ≈ 1.2e-8 m.
    let tolerance = 2e-8;
    let mut binary = Vec::new();
    mesh.write_stl_binary(&mut binary).unwrap();
    let back = TriangleMesh::read_stl(&mut std::io::Cursor::new(&binary), "rig.stl", 1.0).unwrap();
    same_triangles(&mesh, &back, tolerance);
    let mut ascii = Vec::new();
    mesh.write_stl_ascii(&mut ascii, "rig").unwrap();
    let back = TriangleMesh::read_stl(&mut std::io::Cursor::new(&ascii), "rig.stl", 1.0).unwrap();
    same_triangles(&mesh, &back, tolerance);
    // Writing what was read gives the same bytes (binary): a true round trip.
    let mut again = Vec::new();
    back.write_stl_binary(&mut again).unwrap();
    let twice = TriangleMesh::read_stl(&mut std::io::Cursor::new(&again), "rig.stl", 1.0).unwrap();
    same_triangles(&back, &twice, 0.0);
}

#[test]
fn truncated_binary_stl_is_an_error_naming_the_triangle() {
    let mesh = BoxWall::new(Point3::origin(), Point3::new(1.0, 1.0, 1.0), BoxMode::Solid)
        .unwrap()
        .to_mesh()
        .unwrap();
    let mut binary = Vec::new();
    mesh.write_stl_binary(&mut binary).unwrap();
    binary.truncate(84 + 50 * 5 + 20);
    let err = TriangleMesh::read_stl(&mut std::io::Cursor::new(&binary), "cut.stl", 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("cut.stl") && err.contains("triangle 6 of 12") && err.contains("truncated"),
        "{err}"
    );
    let err = TriangleMesh::read_stl(&mut std::io::Cursor::new(&binary[..40]), "tiny.stl", 1.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("tiny.stl"), "{err}");
}

#[test]
fn degenerate_triangles_are_skipped_and_counted() {
    let p = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
    let triangles = vec![
        [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.0)],
        [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(2.0, 0.0, 0.0)], // collinear
        [p(0.0, 0.0, 0.0), p(0.0, 0.0, 0.0), p(0.0, 1.0, 0.0)], // repeated vertex
        [p(0.0, 0.0, 0.0), p(f64::NAN, 0.0, 0.0), p(0.0, 1.0, 0.0)], // NaN
    ];
    let mesh = TriangleMesh::from_triangles(&triangles).unwrap();
    assert_eq!((mesh.len(), mesh.skipped_degenerate()), (1, 3));
    assert_eq!(mesh.warnings().len(), 1);
    assert!(mesh.warnings()[0].contains('3'));
    assert!(matches!(
        TriangleMesh::from_triangles(&triangles[1..]),
        Err(GeometryError::InvalidMesh(_))
    ));
}

// ---------------------------------------------------------------- closest points and walls

fn point_strategy(range: f64) -> impl Strategy<Value = Point3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Point3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The closest point is on the triangle, no sample of the triangle is closer, and the best
    /// sample is within the sampling resolution of it.
    #[test]
    fn closest_point_on_triangle_matches_brute_force(
        a in point_strategy(1.0), b in point_strategy(1.0), c in point_strategy(1.0),
        p in point_strategy(2.0),
    ) {
        let area2 = (b - a).cross(&(c - a)).norm();
        prop_assume!(area2 > 1e-3);
        let (q, _) = closest_point_on_triangle(&p, &a, &b, &c);
        let d = (p - q).norm();
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                let s = a + (b - a) * u + (c - a) * v;
                best = best.min((p - s).norm());
            }
        }
        // A grid of step 1/n in barycentric coordinates has every triangle point within
        // (|ab| + |ac|)/n of a sample.
        let resolution = ((b - a).norm() + (c - a).norm()) / n as f64;
        prop_assert!(d <= best + 1e-12, "closest {d} > sample {best}");
        prop_assert!(best - d <= resolution, "closest {d}, best sample {best}");
        // And q lies in the triangle's plane, inside it (barycentric coordinates ≥ 0).
        let normal = (b - a).cross(&(c - a)) / area2;
        prop_assert!((q - a).dot(&normal).abs() < 1e-12);
    }

    /// BVH queries find exactly the features a brute-force scan of all triangles finds.
    #[test]
    fn bvh_query_matches_brute_force(p in point_strategy(0.06), reach in 0.001f64..0.02) {
        let mesh = ReposeRig::default().to_mesh(40).unwrap();
        let mut out = Vec::new();
        mesh.contacts_within(&(p + Vector3::new(0.0, 0.0, 0.1)), reach, &mut out);
        let centre = p + Vector3::new(0.0, 0.0, 0.1);
        let brute = mesh
            .triangles()
            .map(|[a, b, c]| (centre - closest_point_on_triangle(&centre, &a, &b, &c).0).norm())
            .fold(f64::INFINITY, f64::min);
        let nearest = out.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
        if brute <= reach {
            prop_assert!((nearest - brute).abs() < 1e-12, "{nearest} vs {brute}");
        } else {
            prop_assert!(out.is_empty());
        }
    }

    /// A mesh's part list made at a larger reach, from a centre up to the reach's excess away,
    /// gives exactly the contacts of a whole-mesh search, in the same order (the engine's wall
    /// lists between rebuilds rely on it: same bits). Centres near a random point of the rig
    /// mesh (creases, rims) and of a fine flat mesh (hundreds of triangles in reach).
    #[test]
    fn part_lists_give_the_whole_search_contacts(
        pick in 0.0f64..1.0, u in 0.0f64..1.0, v in 0.0f64..1.0, off in point_strategy(1.0),
        reach in 0.0005f64..0.01, excess in 0.0f64..0.004, dir in point_strategy(1.0),
    ) {
        let rig = ReposeRig::default().to_mesh(40).unwrap();
        let square = fine_square();
        for mesh in [&rig, &square] {
            let triangles: Vec<[Point3<f64>; 3]> = mesh.triangles().collect();
            let [a, b, c] = triangles[((pick * triangles.len() as f64) as usize).min(triangles.len() - 1)];
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            let on_surface = a + (b - a) * u + (c - a) * v;
            let built = on_surface + off.coords * reach;
            let step = dir.coords.try_normalize(1e-9).unwrap_or(Vector3::x()) * excess;
            let now = built + step;
            let mut parts = Vec::new();
            mesh.parts_within(&built, reach + excess * (1.0 + 1e-9), &mut parts);
            let mut listed = Vec::new();
            let mut whole = Vec::new();
            mesh.contacts_among(&parts, &now, reach, &mut listed);
            mesh.contacts_within(&now, reach, &mut whole);
            prop_assert_eq!(&listed, &whole);
            // A mesh has a contact exactly when it lists a part within the reach.
            let mut near = Vec::new();
            mesh.parts_within(&now, reach, &mut near);
            prop_assert_eq!(whole.is_empty(), near.is_empty());
        }
    }

    /// A tessellated tube, cone and disc agree with the analytic walls to within the chord
    /// sagitta R (1 − cos(π/n)).
    #[test]
    fn meshes_agree_with_the_analytic_primitives(p in point_strategy(0.05)) {
        let segments = 256;
        let cylinder = Cylinder::new(Point3::new(0.0, 0.0, -0.02), Vector3::z(), 0.03, 0.04).unwrap();
        let cone = ConeFrustum::new(Point3::new(0.0, 0.0, -0.02), Vector3::z(), 0.01, 0.04, 0.04).unwrap();
        let disc = Disc::new(Point3::origin(), Vector3::z(), 0.04).unwrap();
        let reach = 0.01;
        let checks: [(&dyn Wall, TriangleMesh, f64); 3] = [
            (&cylinder, cylinder.to_mesh(segments).unwrap(), 0.03),
            (&cone, cone.to_mesh(segments).unwrap(), 0.04),
            (&disc, disc.to_mesh(segments).unwrap(), 0.04),
        ];
        for (analytic, mesh, radius) in &checks {
            let sagitta = radius * (1.0 - (PI / segments as f64).cos());
            let mut a: Vec<WallContact> = Vec::new();
            let mut m: Vec<WallContact> = Vec::new();
            analytic.contacts_within(&p, reach, &mut a);
            mesh.contacts_within(&p, reach, &mut m);
            let da = a.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
            let dm = m.iter().map(|c| c.distance).fold(f64::INFINITY, f64::min);
            if da < reach - 2.0 * sagitta {
                prop_assert!((da - dm).abs() <= sagitta + 1e-12, "analytic {da} mesh {dm}");
                let na = a.iter().min_by(|x, y| x.distance.total_cmp(&y.distance)).map(|c| c.normal);
                let nm = m.iter().min_by(|x, y| x.distance.total_cmp(&y.distance)).map(|c| c.normal);
                if let (Some(na), Some(nm)) = (na, nm) && da > 1e-3 {
                    // Normals agree to the facet angle π/n (plus the offset of the closest point).
                    prop_assert!(na.dot(&nm) > (2.0 * PI / segments as f64).cos(), "{na:?} {nm:?}");
                }
            }
        }
    }

    /// A triangulated solid box gives exactly the analytic box's single contact (flat faces:
    /// no tessellation error), with the duplicate edge and vertex contacts pruned.
    #[test]
    fn box_mesh_matches_the_solid_box(p in point_strategy(2.0)) {
        let solid = BoxWall::new(Point3::new(-1.0, -0.5, -0.25), Point3::new(1.0, 0.5, 0.25), BoxMode::Solid).unwrap();
        let mesh = solid.to_mesh().unwrap();
        let mut a = Vec::new();
        let mut m = Vec::new();
        solid.contacts_within(&p, 0.5, &mut a);
        mesh.contacts_within(&p, 0.5, &mut m);
        if a.len() == 1 && a[0].distance > 1e-9 {
            prop_assert_eq!(m.len(), 1, "{:?}", m);
            prop_assert!((a[0].distance - m[0].distance).abs() < 1e-12);
            prop_assert!((a[0].point - m[0].point).norm() < 1e-12);
            prop_assert!(a[0].normal.dot(&m[0].normal) > 1.0 - 1e-12);
        }
    }
}

/// A flat square of 2 × 64² triangles, much smaller than the reach.
fn fine_square() -> TriangleMesh {
    let n = 64usize;
    let mut vertices = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            vertices.push(Point3::new(
                -0.05 + 0.1 * i as f64 / n as f64,
                -0.05 + 0.1 * j as f64 / n as f64,
                0.0,
            ));
        }
    }
    let id = |i: usize, j: usize| (i * (n + 1) + j) as u32;
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in 0..n {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriangleMesh::from_indexed(vertices, triangles).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// With triangles far smaller than the reach (hundreds within it), a flat mesh still gives
    /// one contact per touch: the plane's, at the analytic distance.
    #[test]
    fn fine_flat_mesh_gives_one_contact(
        x in -0.035f64..0.035, y in -0.035f64..0.035, z in -0.01f64..0.01,
    ) {
        let mesh = fine_square();
        let mut out = Vec::new();
        mesh.contacts_within(&Point3::new(x, y, z), 0.012, &mut out);
        prop_assert_eq!(out.len(), 1, "{:?}", out);
        prop_assert!((out[0].distance - z.abs()).abs() < 1e-12);
    }

    /// Outside a convex tessellated tube, away from its rims, one contact.
    #[test]
    fn convex_side_of_a_tube_mesh_gives_one_contact(
        angle in 0.0f64..std::f64::consts::TAU, gap in 0.0005f64..0.005, z in 0.01f64..0.03,
    ) {
        let tube = Cylinder::new(Point3::origin(), Vector3::z(), 0.02, 0.04).unwrap();
        let mesh = tube.to_mesh(128).unwrap();
        let r = 0.02 + gap;
        let mut out = Vec::new();
        mesh.contacts_within(&Point3::new(r * angle.cos(), r * angle.sin(), z), 0.006, &mut out);
        prop_assert_eq!(out.len(), 1, "{:?}", out);
    }
}

#[test]
fn primitive_contacts_by_hand() {
    let mut out = Vec::new();
    let plane = Plane::new(Point3::origin(), Vector3::new(0.0, 0.0, 2.0)).unwrap();
    plane.contacts_within(&Point3::new(1.0, 2.0, -0.1), 0.2, &mut out);
    assert_eq!(out.len(), 1);
    assert!((out[0].distance + 0.1).abs() < 1e-15, "behind the plane: negative");
    out.clear();
    // Disc rim: a sphere beside the edge touches the rim, with a normal pointing outwards.
    let disc = Disc::new(Point3::origin(), Vector3::z(), 0.06).unwrap();
    disc.contacts_within(&Point3::new(0.063, 0.0, 0.004), 0.006, &mut out);
    assert_eq!((out.len(), out[0].feature), (1, 1));
    assert!((out[0].distance - 0.005).abs() < 1e-12);
    out.clear();
    // Inside a tube, the normal points inwards; a container box has inward faces.
    let tube = Cylinder::new(Point3::origin(), Vector3::z(), 0.015, 0.02).unwrap();
    tube.contacts_within(&Point3::new(0.012, 0.0, 0.01), 0.004, &mut out);
    assert!((out[0].distance - 0.003).abs() < 1e-12 && out[0].normal.x < -0.999);
    out.clear();
    let container = BoxWall::new(
        Point3::new(-0.05, -0.05, 0.0),
        Point3::new(0.05, 0.05, 0.4),
        BoxMode::Container,
    )
    .unwrap();
    container.contacts_within(&Point3::new(0.048, -0.049, 0.2), 0.003, &mut out);
    assert_eq!(out.len(), 2);
    assert!(out.iter().all(|c| c.distance > 0.0));
}

#[test]
fn rig_for_the_engine() {
    let rig = ReposeRig::default();
    let walls = rig.walls().unwrap();
    assert_eq!(walls[0].part, RigPart::Plate);
    assert_eq!((rig.plate_z(), rig.plate_radius()), (0.0, 0.06));
    let parts: Vec<RigPart> = walls.iter().map(|w| w.part).collect();
    assert!(parts.contains(&RigPart::FunnelCone) && parts.contains(&RigPart::OutletTube));
    // A sphere sliding down the funnel's wall at mid-height touches the cone only.
    let mut out = Vec::new();
    let (z, r_wall) = (0.175, 0.03);
    for w in &walls {
        w.wall.contacts_within(&Point3::new(r_wall - 0.002, 0.0, z), 0.0025, &mut out);
    }
    assert_eq!(out.len(), 1);
    let lifted = ReposeRig::lifted_cylinder_variant();
    let walls = lifted.walls().unwrap();
    assert!(walls.iter().any(|w| w.part == RigPart::LiftedCylinder));
    assert!(walls.iter().all(|w| w.part != RigPart::FunnelCone));
    let bad = ReposeRig { plate_diameter: -1.0, ..ReposeRig::default() };
    assert!(matches!(
        bad.walls(),
        Err(GeometryError::Parameter { parameter: "plate_diameter", .. })
    ));
}
