//! Exact encoding of per-contact histories for checkpoints.
//!
//! The contact seam bounds a law's history by `Copy + Default + Debug + PartialEq` only, without
//! serde, and the engine receives the law through `LawVisitor::visit<L: ContactLaw + 'static>`,
//! where no further bound can be asked for. So checkpoints encode histories through this
//! module: [`HistoryCodec`] writes a history as `f64`s (bit-exact) and reads it back, and
//! [`encode`]/[`decode`] find the codec of a history type at run time by its `TypeId` among the
//! registered types — the engine's reference law and every history the dem-contact composites
//! produce (normal × tangential × rolling). A law with another history type runs normally but
//! cannot be checkpointed; the error says so. (If the seam ever bounds histories by serde, this
//! module can go.)

use std::any::{Any, TypeId};

use dem_contact::laws::hscm::HscmHistory;
use dem_contact::laws::rolling::RollingSpring;
use dem_contact::laws::tangential::TangentialSpring;
use nalgebra::Vector3;

use crate::reference_law::LinearHistory;

/// A history that can be written as `f64`s and read back bit for bit.
pub trait HistoryCodec: Sized + 'static {
    /// Appends the history's numbers.
    fn write(&self, out: &mut Vec<f64>);
    /// Reads one history, or `None` when the input runs out.
    fn read(input: &mut std::slice::Iter<'_, f64>) -> Option<Self>;
}

impl HistoryCodec for () {
    fn write(&self, _out: &mut Vec<f64>) {}
    fn read(_input: &mut std::slice::Iter<'_, f64>) -> Option<Self> {
        Some(())
    }
}

impl HistoryCodec for f64 {
    fn write(&self, out: &mut Vec<f64>) {
        out.push(*self);
    }
    fn read(input: &mut std::slice::Iter<'_, f64>) -> Option<Self> {
        input.next().copied()
    }
}

impl HistoryCodec for Vector3<f64> {
    fn write(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(self.as_slice());
    }
    fn read(input: &mut std::slice::Iter<'_, f64>) -> Option<Self> {
        Some(Vector3::new(f64::read(input)?, f64::read(input)?, f64::read(input)?))
    }
}

macro_rules! struct_codec {
    ($t:ty { $($field:ident : $ft:ty),* }) => {
        impl HistoryCodec for $t {
            fn write(&self, out: &mut Vec<f64>) {
                // Destructure exhaustively: a field added upstream is a compile error here.
                let Self { $($field),* } = self;
                $($field.write(out);)*
            }
            fn read(input: &mut std::slice::Iter<'_, f64>) -> Option<Self> {
                Some(Self { $($field: <$ft>::read(input)?),* })
            }
        }
    };
}

struct_codec!(HscmHistory { residual_overlap: f64 });
struct_codec!(TangentialSpring { displacement: Vector3<f64> });
struct_codec!(RollingSpring { torque: Vector3<f64> });
struct_codec!(LinearHistory { spring: Vector3<f64> });

impl<A: HistoryCodec, B: HistoryCodec, C: HistoryCodec> HistoryCodec for (A, B, C) {
    fn write(&self, out: &mut Vec<f64>) {
        self.0.write(out);
        self.1.write(out);
        self.2.write(out);
    }
    fn read(input: &mut std::slice::Iter<'_, f64>) -> Option<Self> {
        Some((A::read(input)?, B::read(input)?, C::read(input)?))
    }
}

/// Calls `$body` with `$t` bound to each registered history type.
macro_rules! each_registered {
    ($t:ident => $body:block) => {{
        {
            type $t = LinearHistory;
            $body
        }
        {
            type $t = (HscmHistory, TangentialSpring, ());
            $body
        }
        {
            type $t = (HscmHistory, TangentialSpring, RollingSpring);
            $body
        }
        {
            type $t = ((), TangentialSpring, ());
            $body
        }
        {
            type $t = ((), TangentialSpring, RollingSpring);
            $body
        }
    }};
}

/// Encodes histories of a registered type; `None` for an unregistered type.
pub fn encode<H: 'static>(histories: &[H]) -> Option<Vec<f64>> {
    each_registered!(T => {
        if TypeId::of::<H>() == TypeId::of::<T>() {
            let mut out = Vec::new();
            for h in histories {
                let h: &dyn Any = h;
                h.downcast_ref::<T>()?.write(&mut out);
            }
            return Some(out);
        }
    });
    None
}

/// Decodes `count` histories of a registered type; `None` for an unregistered type or input of
/// the wrong length.
pub fn decode<H: 'static>(data: &[f64], count: usize) -> Option<Vec<H>> {
    let mut out: Vec<H> = Vec::with_capacity(count);
    {
        let target: &mut dyn Any = &mut out;
        each_registered!(T => {
            if let Some(v) = target.downcast_mut::<Vec<T>>() {
                let mut input = data.iter();
                for _ in 0..count {
                    v.push(T::read(&mut input)?);
                }
                return input.next().is_none().then_some(out);
            }
        });
    }
    None
}

/// Whether histories of type `H` can be checkpointed.
pub fn is_registered<H: 'static>() -> bool {
    encode::<H>(&[]).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composite_histories_round_trip_bit_for_bit() {
        type H = (HscmHistory, TangentialSpring, RollingSpring);
        let h: Vec<H> = vec![
            (
                HscmHistory { residual_overlap: 1.0 / 3.0 },
                TangentialSpring { displacement: Vector3::new(1e-300, -0.0, f64::MIN_POSITIVE) },
                RollingSpring { torque: Vector3::new(std::f64::consts::PI, 2.0, -7.5e-9) },
            );
            3
        ];
        let data = encode(&h).unwrap();
        assert_eq!(data.len(), 3 * 7);
        let back: Vec<H> = decode(&data, 3).unwrap();
        assert_eq!(format!("{back:?}"), format!("{h:?}"));
        assert!(back[0].1.displacement.y.is_sign_negative());
        assert!(decode::<H>(&data[1..], 3).is_none());
        assert!(!is_registered::<(u8, u8)>());
    }

    /// Whether the law a spec dispatches to has a registered history codec.
    struct HasCodec;

    impl dem_contact::LawVisitor for HasCodec {
        type Output = bool;
        fn visit<L: dem_contact::ContactLaw + 'static>(self, _law: L) -> bool {
            is_registered::<L::History>()
        }
    }

    /// Every registered law combination can be checkpointed: a law added to the registry whose
    /// history type has no codec here fails this test, not a user's restart.
    #[test]
    fn every_registered_law_combination_has_a_history_codec() {
        for spec in dem_contact::LawSpec::all_combinations() {
            let label = format!("{spec:?}");
            assert!(spec.dispatch(HasCodec).unwrap(), "no history codec for {label}");
        }
    }
}
