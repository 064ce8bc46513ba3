//! Contact evaluations per second for each registered law (issue #3).
//!
//! Every registered combination (`LawSpec::all_combinations`) is dispatched to its concrete,
//! monomorphised law and evaluated on a fixed batch of sphere–sphere contacts in contact (with
//! their histories carried from call to call, as in a simulation). Throughput is reported in
//! contact evaluations per second: one contact at a time (`force`, built for the portable
//! instruction set) and, where the CPU has AVX2, both one at a time and four at a time in vector
//! lanes (`force_lanes`) compiled for it, as the engine's pair pass runs them.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem_contact::{
    BodyPair, ContactLaw, Kinematics, KinematicsLanes, LANES, LawSpec, LawVisitor, Material,
    PairCoefficients,
};
use nalgebra::Vector3;

/// Contacts per batch: large enough to amortise the loop, small enough to stay in cache.
const BATCH: usize = 1024;

fn batch() -> Vec<Kinematics> {
    // A deterministic spread of normals, overlaps and velocities (straw-like 0.5 mm spheres).
    (0..BATCH)
        .map(|k| {
            let t = k as f64 / BATCH as f64;
            let angle = t * std::f64::consts::TAU * 7.0;
            let normal = Vector3::new(angle.cos(), angle.sin(), 0.3 * (t - 0.5)).normalize();
            Kinematics {
                normal,
                overlap: 1e-6 * (1.0 + 5.0 * t),
                bodies: BodyPair { radius_i: 5e-4, radius_j: 5e-4, mass_i: 1.6e-7, mass_j: 1.6e-7 },
                relative_velocity: Vector3::new(0.1 * (1.0 - t), 0.05 * t, -0.02),
                angular_velocity_i: Vector3::new(3.0 * t, -2.0, 1.0),
                angular_velocity_j: Vector3::new(-1.0, 2.0 * t, 0.5),
                dt: 1e-6,
                centre_offset_i: Vector3::zeros(),
                centre_offset_j: Vector3::zeros(),
            }
        })
        .collect()
}

struct Bench<'a> {
    criterion: &'a mut Criterion,
    label: String,
}

impl LawVisitor for Bench<'_> {
    type Output = ();
    fn visit<L: ContactLaw + 'static>(self, law: L) {
        let straw = Material::from_shear_modulus(300.0, 1.0e6, 0.35);
        let coefficients = PairCoefficients {
            restitution: 0.2,
            friction: 0.5,
            rolling_friction: 0.2,
            cohesion_energy_density: 100.0,
        };
        let Ok(pair) = law.pair(&straw, &straw, &coefficients) else {
            return;
        };
        let contacts = batch();
        let mut histories = [L::History::default(); BATCH];
        let mut group = self.criterion.benchmark_group("contact_laws");
        group.throughput(Throughput::Elements(BATCH as u64));
        group.bench_function(&self.label, |b| {
            b.iter(|| {
                let mut sum = Vector3::zeros();
                for (kinematics, history) in contacts.iter().zip(histories.iter_mut()) {
                    let result = law.force(black_box(&pair), black_box(kinematics), history);
                    sum += result.force + result.torque_i;
                }
                black_box(sum)
            });
        });
        #[cfg(target_arch = "x86_64")]
        if let Some(avx) = dem_contact::Avx::try_new() {
            let lanes: Vec<KinematicsLanes<_>> = contacts
                .chunks_exact(LANES)
                .map(|g| KinematicsLanes::gather(avx, &std::array::from_fn(|k| g[k])))
                .collect();
            for laned in [false, true] {
                let label =
                    format!("{}/avx2-{}", self.label, if laned { "lanes" } else { "scalar" });
                group.bench_function(&label, |b| {
                    b.iter(|| {
                        let batch = AvxBatch {
                            law: &law,
                            pair: &pair,
                            contacts: &contacts,
                            lanes: &lanes,
                            histories: &mut histories,
                            laned,
                        };
                        black_box(pulp::Simd::vectorize(avx.0, batch))
                    });
                });
            }
        }
        group.finish();
    }
}

/// One pass over the batch inside AVX2-enabled code, one at a time or four at a time.
#[cfg(target_arch = "x86_64")]
struct AvxBatch<'a, L: ContactLaw> {
    law: &'a L,
    pair: &'a L::Pair,
    contacts: &'a [Kinematics],
    lanes: &'a [KinematicsLanes<dem_contact::Avx>],
    histories: &'a mut [L::History; BATCH],
    laned: bool,
}

#[cfg(target_arch = "x86_64")]
impl<L: ContactLaw> pulp::WithSimd for AvxBatch<'_, L> {
    type Output = Vector3<f64>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vector3<f64> {
        let mut sum = Vector3::zeros();
        if self.laned {
            for (group, histories) in self.lanes.iter().zip(self.histories.chunks_exact_mut(LANES))
            {
                let histories: &mut [L::History; LANES] =
                    histories.try_into().expect("chunks of LANES");
                let forces = self.law.force_lanes([self.pair; LANES], black_box(group), histories);
                for f in forces.to_array() {
                    sum += f.force + f.torque_i;
                }
            }
        } else {
            for (kinematics, history) in self.contacts.iter().zip(self.histories.iter_mut()) {
                let f = self.law.force(black_box(self.pair), black_box(kinematics), history);
                sum += f.force + f.torque_i;
            }
        }
        sum
    }
}

fn contact_laws(c: &mut Criterion) {
    for spec in LawSpec::all_combinations() {
        let label = format!("{}+{}+{}", spec.law, spec.cohesion.name(), spec.rolling.name());
        // Every registered combination dispatches (checked in tests/contact_laws.rs).
        let _ = spec.dispatch(Bench { criterion: c, label });
    }
}

criterion_group!(benches, contact_laws);
criterion_main!(benches);
