//! Rigid-body rotation of clumps: the symplectic splitting of Dullweber, Leimkuhler & McLachlan.
//!
//! # The scheme
//! A clump is a rigid body with principal moments `I = (I₁, I₂, I₃)` in its body frame, an
//! orientation `q` (unit quaternion taking body coordinates to world coordinates) and an angular
//! momentum `L` kept in the **world** frame. Its angular velocity is `ω = q (I⁻¹ ⊙ (q⁻¹ L))`.
//!
//! Torques enter as half-kicks `L ← L + τ Δt/2` before and after the free rotation (the rotational
//! half of velocity Verlet). The free rotation over `Δt` is the splitting of the free-rotor
//! Hamiltonian `H = Σ πₖ²/(2Iₖ)` (`π = q⁻¹ L` the body-frame momentum) into its three axis terms,
//! composed symmetrically as
//!
//! ```text
//!   R₁(Δt/2) R₂(Δt/2) R₃(Δt) R₂(Δt/2) R₁(Δt/2)
//! ```
//!
//! where `Rₖ(h)` is the exact flow of `πₖ²/(2Iₖ)`: a rotation of the body about its own axis `k` by
//! `θ = πₖ h / Iₖ`, which turns `π` by `−θ` about the same axis (Dullweber, Leimkuhler & McLachlan,
//! "Symplectic splitting methods for rigid body molecular dynamics", J. Chem. Phys. 107, 5840,
//! 1997). Each sub-flow leaves the world angular momentum `L = q π` unchanged, so a torque-free body
//! conserves `L` to round-off; the composition is symplectic and time-reversible, so its energy
//! error stays bounded at `O(Δt²)` with no secular drift. The quaternion is renormalised once per
//! step, after the five sub-rotations (a round-off guard, not a correction of the scheme: each
//! sub-rotation is a unit quaternion to round-off, so the norm drifts by a few ulps a step at most).
//!
//! # Sines and cosines
//! A sub-rotation needs the sine and cosine of its half angle `φ = θ/2` (for the quaternion) and of
//! its full angle `θ` (for the momentum). In a DEM step `|θ| = |ω| Δt` is small (10⁻³ for a straw
//! spinning at 100 rad/s with Δt = 10⁻⁵ s), so for `|φ| < 1/8` the half angle's pair comes from
//! their Taylor series to the `φ⁹` and `φ¹⁰` terms (the first omitted term is below 3·10⁻¹⁸ relative,
//! under half an ulp), and the full angle's pair from the double-angle identities
//! `sin θ = 2 sin φ cos φ`, `cos θ = 1 − 2 sin² φ`: no call of libm's `sin_cos` (the rotation with
//! its ten calls took about a third of a small clump pile's step; VALIDATION E15). Larger angles
//! use `sin_cos`.
//!
//! Spheres (isotropic inertia) need none of this: `ω = L / I` and their orientation is not tracked.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Half angles below this use the Taylor series of [`small_sin_cos`].
const SERIES_LIMIT: f64 = 0.125;

/// `(sin x, cos x)` for `|x| < SERIES_LIMIT` from their Taylor series, evaluated by Horner's rule
/// in `x²`: `sin x = x (1 − x²/3! + x⁴/5! − x⁶/7! + x⁸/9!)` and
/// `cos x = 1 − x²/2! + x⁴/4! − x⁶/6! + x⁸/8! − x¹⁰/10!`. The first omitted terms, `x¹¹/11!` and
/// `x¹²/12!`, are below 3·10⁻¹⁸ of the result at `|x| = 1/8`. The coefficients are constants
/// (folded at compile time), so the series costs multiplications and additions only: written
/// with divisions by the factorials' factors, it made the clump deck's body pass slower than
/// libm's `sin_cos` (VALIDATION E15).
#[inline(always)]
fn small_sin_cos(x: f64) -> (f64, f64) {
    const S3: f64 = -1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const S7: f64 = -1.0 / 5040.0;
    const S9: f64 = 1.0 / 362_880.0;
    const C2: f64 = -1.0 / 2.0;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = -1.0 / 720.0;
    const C8: f64 = 1.0 / 40_320.0;
    const C10: f64 = -1.0 / 3_628_800.0;
    let x2 = x * x;
    let sin = x + x * x2 * (S3 + x2 * (S5 + x2 * (S7 + x2 * S9)));
    let cos = 1.0 + x2 * (C2 + x2 * (C4 + x2 * (C6 + x2 * (C8 + x2 * C10))));
    (sin, cos)
}

/// `q ← q · r` for the rotation `r = (cos, sin eₖ)` about body axis `k = axis`: the Hamilton
/// product with `r`'s two zero components left out. Each component is the same sum of the same
/// rounded products, in the same order, as nalgebra's full product (whose other terms are
/// multiplications by zero, which IEEE arithmetic may not drop), so the result has the same bits
/// (the test `turning_about_an_axis_matches_the_full_product`); it halves the multiplications.
#[inline(always)]
fn turn_about_body_axis(q: &mut Quaternion<f64>, axis: usize, sin: f64, cos: f64) {
    let [x, y, z, w] = [q.coords[0], q.coords[1], q.coords[2], q.coords[3]];
    let (w2, x2, y2, z2) = match axis {
        0 => (w * cos - x * sin, w * sin + x * cos, y * cos + z * sin, -(y * sin) + z * cos),
        1 => (w * cos - y * sin, x * cos - z * sin, w * sin + y * cos, x * sin + z * cos),
        _ => (w * cos - z * sin, x * cos + y * sin, -(x * sin) + y * cos, w * sin + z * cos),
    };
    q.coords[0] = x2;
    q.coords[1] = y2;
    q.coords[2] = z2;
    q.coords[3] = w2;
}

/// The exact flow of one axis term of the free rotor for time `h`. The orientation is left
/// unnormalised; [`free_rotation`] normalises it once after its five sub-rotations.
#[inline(always)]
fn axis_flow(
    orientation: &mut Quaternion<f64>,
    body_momentum: &mut Vector3<f64>,
    axis: usize,
    inverse_moment: f64,
    h: f64,
) {
    let angle = body_momentum[axis] * inverse_moment * h;
    if angle == 0.0 {
        return;
    }
    let half = 0.5 * angle;
    let ((sin, cos), (sin_full, cos_full)) = if half.abs() < SERIES_LIMIT {
        let (sin, cos) = small_sin_cos(half);
        ((sin, cos), (2.0 * sin * cos, 1.0 - 2.0 * sin * sin))
    } else {
        (half.sin_cos(), angle.sin_cos())
    };
    // Body-frame rotation: q ← q · r (the body turns about its own axis).
    turn_about_body_axis(orientation, axis, sin, cos);
    // The body-frame momentum turns the opposite way: π ← r⁻¹ π.
    let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
    let (pa, pb) = (body_momentum[a], body_momentum[b]);
    body_momentum[a] = cos_full * pa + sin_full * pb;
    body_momentum[b] = -sin_full * pa + cos_full * pb;
}

/// Advances the orientation of a torque-free rigid body by `dt` with the symmetric splitting
/// described in the module docs. `angular_momentum` is in the world frame and is not changed.
#[inline]
pub fn free_rotation(
    orientation: &mut UnitQuaternion<f64>,
    angular_momentum: &Vector3<f64>,
    inverse_moments: &Vector3<f64>,
    dt: f64,
) {
    let mut body_momentum = orientation.inverse_transform_vector(angular_momentum);
    let mut q = orientation.into_inner();
    let half = 0.5 * dt;
    axis_flow(&mut q, &mut body_momentum, 0, inverse_moments[0], half);
    axis_flow(&mut q, &mut body_momentum, 1, inverse_moments[1], half);
    axis_flow(&mut q, &mut body_momentum, 2, inverse_moments[2], dt);
    axis_flow(&mut q, &mut body_momentum, 1, inverse_moments[1], half);
    axis_flow(&mut q, &mut body_momentum, 0, inverse_moments[0], half);
    *orientation = UnitQuaternion::new_normalize(q);
}

/// The world-frame angular velocity `ω = q (I⁻¹ ⊙ (q⁻¹ L))` of a body.
#[inline]
pub fn angular_velocity(
    orientation: &UnitQuaternion<f64>,
    angular_momentum: &Vector3<f64>,
    inverse_moments: &Vector3<f64>,
) -> Vector3<f64> {
    let body = orientation.inverse_transform_vector(angular_momentum);
    orientation.transform_vector(&body.component_mul(inverse_moments))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energy(q: &UnitQuaternion<f64>, l: &Vector3<f64>, inv: &Vector3<f64>) -> f64 {
        let w = angular_velocity(q, l, inv);
        0.5 * w.dot(l)
    }

    #[test]
    fn the_small_angle_series_agrees_with_libm_to_two_ulps() {
        // libm's sin and cos are correctly rounded to within an ulp; the series' truncation is
        // below 3e-18 relative and Horner's rule adds a few roundings: allow 2 ulps of the value
        // (of 1 for the cosine, which is near 1), over a dense sweep of the range and its edges.
        let steps = 100_000;
        for k in -steps..=steps {
            let x = SERIES_LIMIT * f64::from(k) / f64::from(steps) * (1.0 - f64::EPSILON);
            let (sin, cos) = small_sin_cos(x);
            let (sin_ref, cos_ref) = x.sin_cos();
            let sin_tol = 2.0 * f64::EPSILON * sin_ref.abs();
            assert!((sin - sin_ref).abs() <= sin_tol, "sin({x}): {sin} against {sin_ref}");
            assert!(
                (cos - cos_ref).abs() <= 2.0 * f64::EPSILON,
                "cos({x}): {cos} against {cos_ref}"
            );
        }
    }

    #[test]
    fn large_angles_take_libm_and_agree_with_the_series_at_the_limit() {
        // A body spinning so fast that a sub-rotation's half angle exceeds the series' range: the
        // flow then calls sin_cos. Either side of the limit the two branches agree closely.
        let inv = Vector3::new(1.0, 1.0, 1.0);
        for angle in [2.0 * SERIES_LIMIT * (1.0 - 1e-12), 2.0 * SERIES_LIMIT * (1.0 + 1e-12), 1.5] {
            let mut q = UnitQuaternion::identity();
            // About body z alone: the splitting is then exact, a turn by `angle` in all.
            let l = Vector3::new(0.0, 0.0, angle);
            free_rotation(&mut q, &l, &inv, 1.0);
            let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
            assert!(q.angle_to(&expected) < 1e-14, "angle {angle}: {}", q.angle_to(&expected));
        }
    }

    #[test]
    fn turning_about_an_axis_matches_the_full_product() {
        // Bit for bit against nalgebra's Hamilton product, on random quaternions and angles.
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..20_000 {
            let q = Quaternion::new(next(), next(), next(), next());
            let half = 0.2 * next();
            let (sin, cos) = half.sin_cos();
            for axis in 0..3 {
                let mut imaginary = Vector3::zeros();
                imaginary[axis] = sin;
                let full = q * Quaternion::from_parts(cos, imaginary);
                let mut short = q;
                turn_about_body_axis(&mut short, axis, sin, cos);
                for k in 0..4 {
                    assert_eq!(short.coords[k].to_bits(), full.coords[k].to_bits(), "{q:?} {axis}");
                }
            }
        }
    }

    #[test]
    fn torque_free_body_keeps_momentum_and_energy() {
        // Asymmetric top started near its unstable intermediate axis: the hardest case.
        let inv = Vector3::new(1.0 / 1.0, 1.0 / 2.0, 1.0 / 3.0);
        let mut q = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.1);
        let l = q.transform_vector(&Vector3::new(0.05, 2.0, 0.05));
        let e0 = energy(&q, &l, &inv);
        let dt = 1e-3;
        let mut max_rel = 0.0_f64;
        for _ in 0..100_000 {
            free_rotation(&mut q, &l, &inv, dt);
            max_rel = max_rel.max(((energy(&q, &l, &inv) - e0) / e0).abs());
        }
        // Energy error of a second-order symplectic method: O((|ω| dt)²) ≈ 1e-6 here, bounded.
        assert!(max_rel < 1e-5, "energy drift {max_rel}");
    }

    #[test]
    fn symmetric_top_precesses_at_the_analytic_rate() {
        // Symmetric top I1 = I2 = 1, I3 = 2 spinning about body z with a tilt: in the body frame the
        // momentum precesses about z at Ω = (I3 − I1)/I1 · ω3 (Euler's equations).
        let inv = Vector3::new(1.0, 1.0, 0.5);
        let mut q = UnitQuaternion::identity();
        let l = Vector3::new(0.1, 0.0, 2.0);
        let omega3 = l.z * inv.z;
        let precession = (1.0 / inv.z - 1.0 / inv.x) * inv.x * omega3;
        let dt = 1e-4;
        let steps = 10_000;
        for _ in 0..steps {
            free_rotation(&mut q, &l, &inv, dt);
        }
        let body = q.inverse_transform_vector(&l);
        let angle = body.y.atan2(body.x);
        let expected = precession * dt * steps as f64;
        let wrapped = (angle - expected + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        // Phase error of a second-order method over 1 s: O(Ω ω² dt²) ≈ 1e-8 rad.
        assert!(wrapped.abs() < 1e-6, "phase error {wrapped}");
    }
}
