//! What an instance of either FMI layer is: its phase ([`Phase`]), what differs
//! between the layers ([`Flavor`]), what an FMU state saves and restores ([`Core`]),
//! the instance as the importer holds it ([`FmiInstance`]) and the
//! per-model tags that recognize an instance and an FMU state ([`magic_of`]). The
//! entry-point guard ([`crate::entry`]) and the FMU-state entry points
//! ([`crate::state`]) both build on it.

use crate::{Logger, Model, Standard, Values};

/// A layer's instance phase (FMI 2.0 and 3.0 have different state machines).
pub trait Phase: Copy + std::fmt::Debug + 'static {
    /// The phase's code in a serialized FMU state.
    fn code(self) -> u8;
    fn from_code(code: u8) -> Option<Self>;
}

/// What differs between the layers where their instances and FMU states are alike.
#[derive(Debug)]
pub struct Flavor {
    /// Tags xor-ed into [`magic_of`] for an instance and for an FMU state.
    pub instance_tag: u64,
    pub snapshot_tag: u64,
    /// The first 8 bytes of a serialized FMU state.
    pub serial_magic: &'static [u8; 8],
    /// What the model's identity string is called: "GUID", "instantiation token".
    pub token_word: &'static str,
    /// How the standard spells the state: "FMUstate" (2.0), "FMUState" (3.0).
    pub state_word: &'static str,
    /// The name of the serialized-size function, for the buffer-size message.
    pub size_function: &'static str,
}

/// An instance as handed to the importer, of one layer: `#[repr(C)]`, `magic` first.
pub trait FmiInstance: Sized {
    type Model: Model;
    type Phase: Phase;
    /// The layer's `fmi2Status` / `fmi3Status`.
    type Status: Copy;
    const OK: Self::Status;
    const ERROR: Self::Status;
    const FLAVOR: Flavor;
    fn magic(&self) -> u64;
    fn core(&self) -> &Core<Self::Model, Self::Phase>;
    fn core_mut(&mut self) -> &mut Core<Self::Model, Self::Phase>;
    fn log(&self) -> &Logger;
    /// The model's identity (GUID, instantiation token) that a serialized state carries.
    fn token() -> String;
    /// Log `msg` as an error, enter the error phase, return the error status.
    fn fail(&mut self, msg: &str) -> Self::Status;
}

/// Everything an FMU state must restore.
#[derive(Debug, Clone)]
pub struct Core<M, P> {
    pub phase: P,
    pub values: Values,
    pub model: Option<M>,
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
}

impl<M: Model, P: Phase> Core<M, P> {
    /// A fresh instance's: the start values, no model yet, t = 0.
    pub fn new(phase: P, standard: Standard) -> Core<M, P> {
        Core {
            phase,
            values: Values::start(M::REALS, M::INTEGERS, standard),
            model: None,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
        }
    }
}

/// `impl FmiInstance for $instance<M>` and `impl Phase for $phase` for a layer whose
/// `$instance<M>` has the fields `magic`, `log`, `core` and an inherent `fail`, whose
/// `$phase` (a `#[repr(u8)]`-like enum) has `from_u8`, whose `$status` has `Ok` and
/// `Error`, and whose `$token::<M>()` is the model's identity string.
#[macro_export]
macro_rules! fmi_instance {
    ($instance:ident, $phase:ty, $status:ty, $flavor:expr, $token:ident) => {
        impl $crate::instance::Phase for $phase {
            fn code(self) -> u8 {
                self as u8
            }
            fn from_code(code: u8) -> Option<Self> {
                <$phase>::from_u8(code)
            }
        }

        impl<M: $crate::Model> $crate::instance::FmiInstance for $instance<M> {
            type Model = M;
            type Phase = $phase;
            type Status = $status;
            const OK: $status = <$status>::Ok;
            const ERROR: $status = <$status>::Error;
            const FLAVOR: $crate::instance::Flavor = $flavor;
            fn magic(&self) -> u64 {
                self.magic
            }
            fn core(&self) -> &$crate::instance::Core<M, $phase> {
                &self.core
            }
            fn core_mut(&mut self) -> &mut $crate::instance::Core<M, $phase> {
                &mut self.core
            }
            fn log(&self) -> &$crate::Logger {
                &self.log
            }
            fn token() -> String {
                $token::<M>()
            }
            fn fail(&mut self, msg: &str) -> $status {
                $instance::fail(self, msg)
            }
        }
    };
}

/// A per-model tag: FNV-1a of the identifier, xor a tag for the kind of object (each
/// layer has its own tags: an fmi2Component is not an fmi3Instance).
pub fn magic_of<M: Model>(kind: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in M::INFO.identifier.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h ^ kind
}
