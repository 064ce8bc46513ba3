//! Several contacts evaluated at once, in vector lanes.
//!
//! A contact's force is one long chain of dependent operations (square root, division, normal,
//! rotated spring history, Coulomb cap): a processor overlaps little of one contact with the
//! next, and its divider and square-root unit, shared by every contact, is the busiest. Four
//! contacts side by side in the lanes of one vector register fill both. This module holds the
//! lane types: [`Lanes`] (four `f64`), [`Mask`] (four conditions) and [`Vector3s`] (four
//! vectors, one [`Lanes`] per axis), with the seam's types in lane form ([`BodyPairs`],
//! [`KinematicsLanes`], [`ContactForces`], [`NormalResponses`], [`RollingTorques`]).
//!
//! **How the lanes compute.** A [`LaneArch`] carries out the arithmetic: [`Portable`] as plain
//! loops over arrays (whatever the compiler makes of them), [`Avx`] with the AVX instructions of
//! 256-bit registers, available only through a `pulp::x86::V3` token, which exists only on a CPU
//! that has them. Each lane type carries its arch, a zero-sized value, so formulas read as they
//! do in scalar code (`2.0 * youngs * contact_radius`) and cost nothing for it.
//!
//! **Bit for bit.** Each lane operation is the scalar one applied lane by lane, written in the
//! same order as the scalar code it mirrors (`a * b * c` is `(a * b) * c` in both, and Rust never
//! fuses a multiply and an add), and IEEE 754 rounds `+ − × ÷ √` correctly in either form. A
//! branch becomes both arms and a [`Mask::select`]. So a lane method that mirrors its scalar
//! method gives exactly its results; the verification suite checks that on every registered
//! law. The types are plain arrays: compiled for AVX2 (the engine's hot loops are, at run
//! time), the compiler turns their lane loops into vector instructions.

use std::fmt::Debug;

use nalgebra::Vector3;

use crate::{BodyPair, ContactForce, ContactLaw, Kinematics, NormalResponse, RollingTorque};

/// Contacts per lane group.
pub const LANES: usize = 4;

/// How four-lane arithmetic is carried out. Every operation must round as the scalar one does,
/// lane by lane.
pub trait LaneArch: Copy + Debug + Send + Sync + 'static {
    /// Four `f64` in this arch's register form.
    type F64s: Copy + Debug;
    /// Four conditions in this arch's register form.
    type Mask: Copy + Debug;

    /// Registers from an array.
    fn load(self, values: [f64; LANES]) -> Self::F64s;
    /// An array from registers.
    fn store(self, values: Self::F64s) -> [f64; LANES];
    /// The same value in every lane.
    fn splat(self, value: f64) -> Self::F64s;
    /// `a + b`.
    fn add(self, a: Self::F64s, b: Self::F64s) -> Self::F64s;
    /// `a − b`.
    fn sub(self, a: Self::F64s, b: Self::F64s) -> Self::F64s;
    /// `a × b`.
    fn mul(self, a: Self::F64s, b: Self::F64s) -> Self::F64s;
    /// `a ÷ b`.
    fn div(self, a: Self::F64s, b: Self::F64s) -> Self::F64s;
    /// `−a` (the sign bit flipped, as scalar negation does).
    fn neg(self, a: Self::F64s) -> Self::F64s;
    /// `√a`.
    fn sqrt(self, a: Self::F64s) -> Self::F64s;
    /// Lanes where `a > b` (false where either is NaN).
    fn gt(self, a: Self::F64s, b: Self::F64s) -> Self::Mask;
    /// Lanes where `a ≤ b` (false where either is NaN).
    fn le(self, a: Self::F64s, b: Self::F64s) -> Self::Mask;
    /// `yes` where the mask holds, `no` elsewhere.
    fn select(self, mask: Self::Mask, yes: Self::F64s, no: Self::F64s) -> Self::F64s;
    /// The mask as an array.
    fn mask_store(self, mask: Self::Mask) -> [bool; LANES];
}

/// Lane arithmetic as plain loops over arrays: any CPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Portable;

impl LaneArch for Portable {
    type F64s = [f64; LANES];
    type Mask = [bool; LANES];

    #[inline(always)]
    fn load(self, values: [f64; LANES]) -> [f64; LANES] {
        values
    }
    #[inline(always)]
    fn store(self, values: [f64; LANES]) -> [f64; LANES] {
        values
    }
    #[inline(always)]
    fn splat(self, value: f64) -> [f64; LANES] {
        [value; LANES]
    }
    #[inline(always)]
    fn add(self, a: [f64; LANES], b: [f64; LANES]) -> [f64; LANES] {
        std::array::from_fn(|k| a[k] + b[k])
    }
    #[inline(always)]
    fn sub(self, a: [f64; LANES], b: [f64; LANES]) -> [f64; LANES] {
        std::array::from_fn(|k| a[k] - b[k])
    }
    #[inline(always)]
    fn mul(self, a: [f64; LANES], b: [f64; LANES]) -> [f64; LANES] {
        std::array::from_fn(|k| a[k] * b[k])
    }
    #[inline(always)]
    fn div(self, a: [f64; LANES], b: [f64; LANES]) -> [f64; LANES] {
        std::array::from_fn(|k| a[k] / b[k])
    }
    #[inline(always)]
    fn neg(self, a: [f64; LANES]) -> [f64; LANES] {
        a.map(|x| -x)
    }
    #[inline(always)]
    fn sqrt(self, a: [f64; LANES]) -> [f64; LANES] {
        a.map(f64::sqrt)
    }
    #[inline(always)]
    fn gt(self, a: [f64; LANES], b: [f64; LANES]) -> [bool; LANES] {
        std::array::from_fn(|k| a[k] > b[k])
    }
    #[inline(always)]
    fn le(self, a: [f64; LANES], b: [f64; LANES]) -> [bool; LANES] {
        std::array::from_fn(|k| a[k] <= b[k])
    }
    #[inline(always)]
    fn select(self, mask: [bool; LANES], yes: [f64; LANES], no: [f64; LANES]) -> [f64; LANES] {
        std::array::from_fn(|k| if mask[k] { yes[k] } else { no[k] })
    }
    #[inline(always)]
    fn mask_store(self, mask: [bool; LANES]) -> [bool; LANES] {
        mask
    }
}

/// Lane arithmetic in AVX's 256-bit registers. Only a CPU with AVX2 and FMA gives the token
/// (`pulp::x86::V3::try_new`), so the instructions are always there when it runs; code that
/// holds it should run inside `V3::vectorize`, where the compiler may use them.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
pub struct Avx(pub pulp::x86::V3);

#[cfg(target_arch = "x86_64")]
impl Avx {
    /// The AVX arch, if this CPU has AVX2 and FMA.
    pub fn try_new() -> Option<Self> {
        pulp::x86::V3::try_new().map(Self)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::{__m256d, _CMP_GT_OQ, _CMP_LE_OQ};

    use pulp::bytemuck::cast;

    use super::{Avx, LANES, LaneArch};

    impl LaneArch for Avx {
        type F64s = __m256d;
        type Mask = __m256d;

        #[inline(always)]
        fn load(self, values: [f64; LANES]) -> __m256d {
            cast(values)
        }
        #[inline(always)]
        fn store(self, values: __m256d) -> [f64; LANES] {
            cast(values)
        }
        #[inline(always)]
        fn splat(self, value: f64) -> __m256d {
            self.0.avx._mm256_set1_pd(value)
        }
        #[inline(always)]
        fn add(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_add_pd(a, b)
        }
        #[inline(always)]
        fn sub(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_sub_pd(a, b)
        }
        #[inline(always)]
        fn mul(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_mul_pd(a, b)
        }
        #[inline(always)]
        fn div(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_div_pd(a, b)
        }
        #[inline(always)]
        fn neg(self, a: __m256d) -> __m256d {
            self.0.avx._mm256_xor_pd(a, self.0.avx._mm256_set1_pd(-0.0))
        }
        #[inline(always)]
        fn sqrt(self, a: __m256d) -> __m256d {
            self.0.avx._mm256_sqrt_pd(a)
        }
        #[inline(always)]
        fn gt(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_cmp_pd::<_CMP_GT_OQ>(a, b)
        }
        #[inline(always)]
        fn le(self, a: __m256d, b: __m256d) -> __m256d {
            self.0.avx._mm256_cmp_pd::<_CMP_LE_OQ>(a, b)
        }
        #[inline(always)]
        fn select(self, mask: __m256d, yes: __m256d, no: __m256d) -> __m256d {
            self.0.avx._mm256_blendv_pd(no, yes, mask)
        }
        #[inline(always)]
        fn mask_store(self, mask: __m256d) -> [bool; LANES] {
            let bits = self.0.avx._mm256_movemask_pd(mask);
            std::array::from_fn(|k| bits & (1 << k) != 0)
        }
    }
}

/// Four `f64`, one per contact, in the registers of arch `A`.
#[derive(Clone, Copy, Debug)]
pub struct Lanes<A: LaneArch> {
    values: A::F64s,
    arch: A,
}

/// Four conditions, one per contact.
#[derive(Clone, Copy, Debug)]
pub struct Mask<A: LaneArch> {
    bits: A::Mask,
    arch: A,
}

impl<A: LaneArch> Lanes<A> {
    /// Lanes from an array.
    #[inline(always)]
    pub fn new(arch: A, values: [f64; LANES]) -> Self {
        Self { values: arch.load(values), arch }
    }

    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(arch: A, value: f64) -> Self {
        Self { values: arch.splat(value), arch }
    }

    /// Each lane from its index.
    #[inline(always)]
    pub fn from_fn(arch: A, f: impl FnMut(usize) -> f64) -> Self {
        Self::new(arch, std::array::from_fn(f))
    }

    /// The lanes as an array.
    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        self.arch.store(self.values)
    }

    /// The arch these lanes compute with.
    #[inline(always)]
    pub fn arch(self) -> A {
        self.arch
    }

    /// The same value in every lane, in this arch.
    #[inline(always)]
    pub fn splat_like(self, value: f64) -> Self {
        Self::splat(self.arch, value)
    }

    /// `√x` in every lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        Self { values: self.arch.sqrt(self.values), arch: self.arch }
    }

    /// [`f64::max`] lane by lane (by the scalar instruction, whose treatment of NaN and of
    /// signed zeros the vector one does not share).
    #[inline(always)]
    pub fn max(self, other: Self) -> Self {
        let (a, b) = (self.to_array(), other.to_array());
        Self::from_fn(self.arch, |k| a[k].max(b[k]))
    }

    /// [`f64::abs`] lane by lane (the scalar operation, so signed zeros come out as it gives them).
    #[inline(always)]
    pub fn abs(self) -> Self {
        let a = self.to_array();
        Self::from_fn(self.arch, |k| a[k].abs())
    }

    /// Lanes where `self > other`.
    #[inline(always)]
    pub fn gt(self, other: Self) -> Mask<A> {
        Mask { bits: self.arch.gt(self.values, other.values), arch: self.arch }
    }

    /// Lanes where `self <= other`.
    #[inline(always)]
    pub fn le(self, other: Self) -> Mask<A> {
        Mask { bits: self.arch.le(self.values, other.values), arch: self.arch }
    }

    /// Lanes whose value is finite.
    #[inline(always)]
    pub fn is_finite(self) -> Mask<A> {
        // |x| ≤ MAX is false for infinities and NaN, as `is_finite` is.
        let magnitude = self.max(-self);
        magnitude.le(self.splat_like(f64::MAX))
    }
}

impl<A: LaneArch> Mask<A> {
    /// Lane by lane, `yes` where the condition holds and `no` elsewhere.
    #[inline(always)]
    pub fn select(self, yes: Lanes<A>, no: Lanes<A>) -> Lanes<A> {
        Lanes { values: self.arch.select(self.bits, yes.values, no.values), arch: self.arch }
    }

    /// [`Mask::select`] on each axis of two vectors.
    #[inline(always)]
    pub fn select3(self, yes: Vector3s<A>, no: Vector3s<A>) -> Vector3s<A> {
        Vector3s {
            x: self.select(yes.x, no.x),
            y: self.select(yes.y, no.y),
            z: self.select(yes.z, no.z),
        }
    }

    /// The conditions as an array.
    #[inline(always)]
    pub fn to_array(self) -> [bool; LANES] {
        self.arch.mask_store(self.bits)
    }

    /// Whether the condition holds in any lane.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.to_array().iter().any(|&b| b)
    }
}

macro_rules! lane_operator {
    ($trait:ident, $method:ident) => {
        impl<A: LaneArch> std::ops::$trait for Lanes<A> {
            type Output = Lanes<A>;
            #[inline(always)]
            fn $method(self, other: Lanes<A>) -> Lanes<A> {
                Lanes { values: self.arch.$method(self.values, other.values), arch: self.arch }
            }
        }
        impl<A: LaneArch> std::ops::$trait<f64> for Lanes<A> {
            type Output = Lanes<A>;
            #[inline(always)]
            fn $method(self, other: f64) -> Lanes<A> {
                std::ops::$trait::$method(self, self.splat_like(other))
            }
        }
        impl<A: LaneArch> std::ops::$trait<Lanes<A>> for f64 {
            type Output = Lanes<A>;
            #[inline(always)]
            fn $method(self, other: Lanes<A>) -> Lanes<A> {
                std::ops::$trait::$method(other.splat_like(self), other)
            }
        }
    };
}

lane_operator!(Add, add);
lane_operator!(Sub, sub);
lane_operator!(Mul, mul);
lane_operator!(Div, div);

impl<A: LaneArch> std::ops::Neg for Lanes<A> {
    type Output = Lanes<A>;
    #[inline(always)]
    fn neg(self) -> Lanes<A> {
        Lanes { values: self.arch.neg(self.values), arch: self.arch }
    }
}

/// Four 3-vectors, one per contact, stored by axis.
#[derive(Clone, Copy, Debug)]
pub struct Vector3s<A: LaneArch> {
    /// The x components.
    pub x: Lanes<A>,
    /// The y components.
    pub y: Lanes<A>,
    /// The z components.
    pub z: Lanes<A>,
}

impl<A: LaneArch> Vector3s<A> {
    /// Zero in every lane.
    #[inline(always)]
    pub fn zeros(arch: A) -> Self {
        Self::splat(arch, Vector3::zeros())
    }

    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(arch: A, v: Vector3<f64>) -> Self {
        Self { x: Lanes::splat(arch, v.x), y: Lanes::splat(arch, v.y), z: Lanes::splat(arch, v.z) }
    }

    /// Each lane's vector from its index.
    #[inline(always)]
    pub fn from_fn(arch: A, mut f: impl FnMut(usize) -> Vector3<f64>) -> Self {
        let vectors: [Vector3<f64>; LANES] = std::array::from_fn(&mut f);
        Self {
            x: Lanes::from_fn(arch, |k| vectors[k].x),
            y: Lanes::from_fn(arch, |k| vectors[k].y),
            z: Lanes::from_fn(arch, |k| vectors[k].z),
        }
    }

    /// The four vectors.
    #[inline(always)]
    pub fn to_array(&self) -> [Vector3<f64>; LANES] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|k| Vector3::new(x[k], y[k], z[k]))
    }

    /// The arch these lanes compute with.
    #[inline(always)]
    pub fn arch(&self) -> A {
        self.x.arch
    }

    /// `a · b` as nalgebra sums it for 3-vectors: `(ax bx + ay by) + az bz`.
    #[inline(always)]
    pub fn dot(&self, other: &Self) -> Lanes<A> {
        self.x * other.x + self.y * other.y + self.z * other.z
    }

    /// `|a|²`, as nalgebra's `norm_squared` (the same sum as [`Vector3s::dot`]).
    #[inline(always)]
    pub fn norm_squared(&self) -> Lanes<A> {
        self.dot(self)
    }

    /// `a × b`, component by component as nalgebra writes it.
    #[inline(always)]
    pub fn cross(&self, other: &Self) -> Self {
        Self {
            x: self.y * other.z - self.z * other.y,
            y: self.z * other.x - self.x * other.z,
            z: self.x * other.y - self.y * other.x,
        }
    }

    /// Each lane's vector times that lane's scalar.
    #[inline(always)]
    pub fn scale(&self, factor: Lanes<A>) -> Self {
        Self { x: self.x * factor, y: self.y * factor, z: self.z * factor }
    }

    /// Each lane's vector divided by that lane's scalar.
    #[inline(always)]
    pub fn divide(&self, divisor: Lanes<A>) -> Self {
        Self { x: self.x / divisor, y: self.y / divisor, z: self.z / divisor }
    }
}

impl<A: LaneArch> std::ops::Add for Vector3s<A> {
    type Output = Vector3s<A>;
    #[inline(always)]
    fn add(self, o: Vector3s<A>) -> Vector3s<A> {
        Vector3s { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl<A: LaneArch> std::ops::Sub for Vector3s<A> {
    type Output = Vector3s<A>;
    #[inline(always)]
    fn sub(self, o: Vector3s<A>) -> Vector3s<A> {
        Vector3s { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}

impl<A: LaneArch> std::ops::Neg for Vector3s<A> {
    type Output = Vector3s<A>;
    #[inline(always)]
    fn neg(self) -> Vector3s<A> {
        Vector3s { x: -self.x, y: -self.y, z: -self.z }
    }
}

/// [`BodyPair`] in lanes.
#[derive(Clone, Copy, Debug)]
pub struct BodyPairs<A: LaneArch> {
    /// Radii of the spheres *i* (m).
    pub radius_i: Lanes<A>,
    /// Radii of the spheres *j* (m; infinite for a wall).
    pub radius_j: Lanes<A>,
    /// Masses of the bodies *i* (kg).
    pub mass_i: Lanes<A>,
    /// Masses of the bodies *j* (kg; infinite for a wall).
    pub mass_j: Lanes<A>,
}

impl<A: LaneArch> BodyPairs<A> {
    /// The four pairs.
    #[inline(always)]
    pub fn to_array(&self) -> [BodyPair; LANES] {
        let (ri, rj) = (self.radius_i.to_array(), self.radius_j.to_array());
        let (mi, mj) = (self.mass_i.to_array(), self.mass_j.to_array());
        std::array::from_fn(|k| BodyPair {
            radius_i: ri[k],
            radius_j: rj[k],
            mass_i: mi[k],
            mass_j: mj[k],
        })
    }

    /// [`BodyPair::effective_radius`] lane by lane.
    #[inline(always)]
    pub fn effective_radius(&self) -> Lanes<A> {
        1.0 / (1.0 / self.radius_i + 1.0 / self.radius_j)
    }

    /// [`BodyPair::effective_mass`] lane by lane.
    #[inline(always)]
    pub fn effective_mass(&self) -> Lanes<A> {
        1.0 / (1.0 / self.mass_i + 1.0 / self.mass_j)
    }

    /// [`lever_arms`](crate::lever_arms) lane by lane.
    #[inline(always)]
    pub fn lever_arms(&self, overlap: Lanes<A>) -> (Lanes<A>, Lanes<A>) {
        let effective_radius = self.effective_radius();
        let lever_i = self.radius_i - overlap * effective_radius / self.radius_i;
        let lever_j = self.radius_j.is_finite().select(
            self.radius_j - overlap * effective_radius / self.radius_j,
            self.radius_j.splat_like(f64::INFINITY),
        );
        (lever_i, lever_j)
    }
}

/// [`Kinematics`] in lanes (one time step for all).
#[derive(Clone, Copy, Debug)]
pub struct KinematicsLanes<A: LaneArch> {
    /// Unit normals from *i* towards *j*.
    pub normal: Vector3s<A>,
    /// Overlaps (m).
    pub overlap: Lanes<A>,
    /// The two bodies of each contact.
    pub bodies: BodyPairs<A>,
    /// Relative velocities of the contact points, *i* minus *j* (m/s).
    pub relative_velocity: Vector3s<A>,
    /// Angular velocities of the bodies *i* (rad/s).
    pub angular_velocity_i: Vector3s<A>,
    /// Angular velocities of the bodies *j* (rad/s).
    pub angular_velocity_j: Vector3s<A>,
    /// Time step (s).
    pub dt: f64,
    /// [`Kinematics::centre_offset_i`] of each contact (m).
    pub centre_offset_i: Vector3s<A>,
    /// [`Kinematics::centre_offset_j`] of each contact (m).
    pub centre_offset_j: Vector3s<A>,
}

impl<A: LaneArch> KinematicsLanes<A> {
    /// Four contacts' kinematics in lanes (the time step is the first's).
    #[inline(always)]
    pub fn gather(arch: A, contacts: &[Kinematics; LANES]) -> Self {
        let lanes = |f: &dyn Fn(&Kinematics) -> f64| Lanes::from_fn(arch, |k| f(&contacts[k]));
        Self {
            normal: Vector3s::from_fn(arch, |k| contacts[k].normal),
            overlap: lanes(&|c| c.overlap),
            bodies: BodyPairs {
                radius_i: lanes(&|c| c.bodies.radius_i),
                radius_j: lanes(&|c| c.bodies.radius_j),
                mass_i: lanes(&|c| c.bodies.mass_i),
                mass_j: lanes(&|c| c.bodies.mass_j),
            },
            relative_velocity: Vector3s::from_fn(arch, |k| contacts[k].relative_velocity),
            angular_velocity_i: Vector3s::from_fn(arch, |k| contacts[k].angular_velocity_i),
            angular_velocity_j: Vector3s::from_fn(arch, |k| contacts[k].angular_velocity_j),
            dt: contacts[0].dt,
            centre_offset_i: Vector3s::from_fn(arch, |k| contacts[k].centre_offset_i),
            centre_offset_j: Vector3s::from_fn(arch, |k| contacts[k].centre_offset_j),
        }
    }

    /// The four contacts as [`Kinematics`].
    #[inline(always)]
    pub fn to_array(&self) -> [Kinematics; LANES] {
        let normal = self.normal.to_array();
        let overlap = self.overlap.to_array();
        let bodies = self.bodies.to_array();
        let relative_velocity = self.relative_velocity.to_array();
        let angular_velocity_i = self.angular_velocity_i.to_array();
        let angular_velocity_j = self.angular_velocity_j.to_array();
        let centre_offset_i = self.centre_offset_i.to_array();
        let centre_offset_j = self.centre_offset_j.to_array();
        std::array::from_fn(|k| Kinematics {
            normal: normal[k],
            overlap: overlap[k],
            bodies: bodies[k],
            relative_velocity: relative_velocity[k],
            angular_velocity_i: angular_velocity_i[k],
            angular_velocity_j: angular_velocity_j[k],
            dt: self.dt,
            centre_offset_i: centre_offset_i[k],
            centre_offset_j: centre_offset_j[k],
        })
    }

    /// The arch these lanes compute with.
    #[inline(always)]
    pub fn arch(&self) -> A {
        self.overlap.arch
    }

    /// [`Kinematics::approach_speed`] lane by lane.
    #[inline(always)]
    pub fn approach_speed(&self) -> Lanes<A> {
        self.relative_velocity.dot(&self.normal)
    }

    /// [`Kinematics::tangential_velocity`] lane by lane.
    #[inline(always)]
    pub fn tangential_velocity(&self) -> Vector3s<A> {
        self.relative_velocity - self.normal.scale(self.approach_speed())
    }
}

/// [`ContactForce`] in lanes.
#[derive(Clone, Copy, Debug)]
pub struct ContactForces<A: LaneArch> {
    /// Forces on the bodies *i* (N).
    pub force: Vector3s<A>,
    /// Torques on the bodies *i* (N m).
    pub torque_i: Vector3s<A>,
    /// Torques on the bodies *j* (N m).
    pub torque_j: Vector3s<A>,
}

impl<A: LaneArch> ContactForces<A> {
    /// Four forces in lanes.
    #[inline(always)]
    pub fn gather(arch: A, forces: &[ContactForce; LANES]) -> Self {
        Self {
            force: Vector3s::from_fn(arch, |k| forces[k].force),
            torque_i: Vector3s::from_fn(arch, |k| forces[k].torque_i),
            torque_j: Vector3s::from_fn(arch, |k| forces[k].torque_j),
        }
    }

    /// The four forces.
    #[inline(always)]
    pub fn to_array(&self) -> [ContactForce; LANES] {
        let force = self.force.to_array();
        let torque_i = self.torque_i.to_array();
        let torque_j = self.torque_j.to_array();
        std::array::from_fn(|k| ContactForce {
            force: force[k],
            torque_i: torque_i[k],
            torque_j: torque_j[k],
        })
    }
}

/// [`NormalResponse`] in lanes.
#[derive(Clone, Copy, Debug)]
pub struct NormalResponses<A: LaneArch> {
    /// See [`NormalResponse::force`].
    pub force: Lanes<A>,
    /// See [`NormalResponse::stiffness`].
    pub stiffness: Lanes<A>,
    /// See [`NormalResponse::tangential_stiffness`].
    pub tangential_stiffness: Lanes<A>,
    /// See [`NormalResponse::tangential_damping`].
    pub tangential_damping: Lanes<A>,
}

impl<A: LaneArch> NormalResponses<A> {
    /// Four responses in lanes.
    #[inline(always)]
    pub fn gather(arch: A, responses: &[NormalResponse; LANES]) -> Self {
        Self {
            force: Lanes::from_fn(arch, |k| responses[k].force),
            stiffness: Lanes::from_fn(arch, |k| responses[k].stiffness),
            tangential_stiffness: Lanes::from_fn(arch, |k| responses[k].tangential_stiffness),
            tangential_damping: Lanes::from_fn(arch, |k| responses[k].tangential_damping),
        }
    }

    /// The four responses.
    #[inline(always)]
    pub fn to_array(&self) -> [NormalResponse; LANES] {
        let force = self.force.to_array();
        let stiffness = self.stiffness.to_array();
        let tangential_stiffness = self.tangential_stiffness.to_array();
        let tangential_damping = self.tangential_damping.to_array();
        std::array::from_fn(|k| NormalResponse {
            force: force[k],
            stiffness: stiffness[k],
            tangential_stiffness: tangential_stiffness[k],
            tangential_damping: tangential_damping[k],
        })
    }

    /// [`NormalResponse::compressive_force`] lane by lane.
    #[inline(always)]
    pub fn compressive_force(&self) -> Lanes<A> {
        self.force.max(self.force.splat_like(0.0))
    }
}

/// [`RollingTorque`] in lanes.
#[derive(Clone, Copy, Debug)]
pub struct RollingTorques<A: LaneArch> {
    /// Torques on the bodies *i* (N m).
    pub torque_i: Vector3s<A>,
    /// Torques on the bodies *j* (N m).
    pub torque_j: Vector3s<A>,
}

impl<A: LaneArch> RollingTorques<A> {
    /// Four torque pairs in lanes.
    #[inline(always)]
    pub fn gather(arch: A, torques: &[RollingTorque; LANES]) -> Self {
        Self {
            torque_i: Vector3s::from_fn(arch, |k| torques[k].torque_i),
            torque_j: Vector3s::from_fn(arch, |k| torques[k].torque_j),
        }
    }

    /// No torque in any lane.
    #[inline(always)]
    pub fn zeros(arch: A) -> Self {
        Self { torque_i: Vector3s::zeros(arch), torque_j: Vector3s::zeros(arch) }
    }
}

/// [`rotate_into_plane`](crate::submodels::rotate_into_plane) lane by lane.
#[inline(always)]
pub fn rotate_into_plane<A: LaneArch>(vector: Vector3s<A>, normal: &Vector3s<A>) -> Vector3s<A> {
    let length_squared = vector.norm_squared();
    let projected = vector - normal.scale(vector.dot(normal));
    let projected_squared = projected.norm_squared();
    projected_squared
        .gt(0.25 * length_squared)
        .select3(projected.scale((length_squared / projected_squared).sqrt()), projected)
}

/// [`ContactLaw::force`] on each lane in turn: the default of [`ContactLaw::force_lanes`], and
/// the composite law's way with a group that has a lane apart.
#[inline(always)]
pub fn force_lane_by_lane<L: ContactLaw + ?Sized, A: LaneArch>(
    law: &L,
    pairs: [&L::Pair; LANES],
    kinematics: &KinematicsLanes<A>,
    histories: &mut [L::History; LANES],
) -> ContactForces<A> {
    let contacts = kinematics.to_array();
    let forces = std::array::from_fn(|k| law.force(pairs[k], &contacts[k], &mut histories[k]));
    ContactForces::gather(kinematics.arch(), &forces)
}

/// Splits an array of triples into three arrays (the composite's history into its parts').
#[inline(always)]
pub fn unzip3<A: Copy, B: Copy, C: Copy>(
    triples: &[(A, B, C); LANES],
) -> ([A; LANES], [B; LANES], [C; LANES]) {
    (
        std::array::from_fn(|k| triples[k].0),
        std::array::from_fn(|k| triples[k].1),
        std::array::from_fn(|k| triples[k].2),
    )
}
