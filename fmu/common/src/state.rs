//! The FMU state of either layer: what `fmi2GetFMUstate` / `fmi3GetFMUState` save and
//! restore ([`Core`]), its serialization, and the six FMU-state entry points' bodies
//! (get, set, free, serialized size, serialize, deserialize). Each layer's entry
//! point runs one of them inside its guard with its own function name.
//!
//! An FMU state is a Rust allocation (`Box<Snapshot>`) whose `magic` guards against a
//! pointer of another model, layer or kind. The serialized bytes: the layer's 8-byte
//! magic, the model's token (GUID, instantiation token), the phase and times, every
//! variable value (arrays included) and the model's own state.

use crate::bytes::{self, Reader};
use crate::entry::{slice, slice_mut};
use crate::instance::{magic_of, Core, Flavor, FmiInstance, Phase};
use crate::logger::EVENTS;
use crate::{Logger, Model, Values};
use std::ffi::c_void;

/// A saved FMU state.
#[repr(C)]
#[derive(Debug, Clone)]
pub struct Snapshot<M, P> {
    pub magic: u64,
    pub core: Core<M, P>,
}

impl<M: Model, P: Phase> Core<M, P> {
    /// The serialized bytes (see the module's documentation).
    pub fn to_bytes(&self, flavor: &Flavor, token: &str) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + 8 * self.values.real.len());
        out.extend_from_slice(flavor.serial_magic);
        bytes::put_bytes(&mut out, token.as_bytes());
        out.push(self.phase.code());
        bytes::put_f64(&mut out, self.time);
        bytes::put_f64(&mut out, self.start_time);
        out.push(u8::from(self.stop_time.is_some()));
        bytes::put_f64(&mut out, self.stop_time.unwrap_or(0.0));
        self.values.save(&mut out);
        match &self.model {
            Some(m) => {
                out.push(1);
                let mut b = Vec::new();
                m.save(&mut b);
                bytes::put_bytes(&mut out, &b);
            }
            None => out.push(0),
        }
        out
    }

    /// Parse bytes of [`Core::to_bytes`] of this layer and model (`current`: the
    /// instance's model, which a restored one may reuse).
    pub fn from_bytes(
        data: &[u8],
        flavor: &Flavor,
        token: &str,
        current: Option<&M>,
        log: &Logger,
    ) -> Result<Core<M, P>, String> {
        let mut r = Reader::new(data);
        if r.take(8)? != flavor.serial_magic {
            return Err("not a serialized FMU state of this FMU (bad magic)".into());
        }
        let g = r.bytes()?;
        if g != token.as_bytes() {
            return Err(format!(
                "serialized state is of {} {} but this FMU is {token}",
                flavor.token_word,
                String::from_utf8_lossy(g),
            ));
        }
        let phase = r.u8()?;
        let phase = P::from_code(phase).ok_or(format!("bad phase {phase} in serialized state"))?;
        let time = r.f64()?;
        let start_time = r.f64()?;
        let has_stop = r.u8()? != 0;
        let stop = r.f64()?;
        let values = Values::load(&mut r, M::REALS, M::INTEGERS)?;
        let model = match r.u8()? {
            0 => None,
            _ => {
                let b = r.bytes()?;
                Some(M::load(&values, b, current, log)?)
            }
        };
        r.finish()?;
        Ok(Core {
            phase,
            values,
            model,
            time,
            start_time,
            stop_time: has_stop.then_some(stop),
        })
    }
}

type Snap<I> = Snapshot<<I as FmiInstance>::Model, <I as FmiInstance>::Phase>;
type CoreOf<I> = Core<<I as FmiInstance>::Model, <I as FmiInstance>::Phase>;

/// The snapshot behind an FMU state pointer, if it is one of this layer and model.
///
/// # Safety
/// `s` must be NULL or a state made by this layer's functions and not yet freed.
unsafe fn snapshot<'a, I: FmiInstance>(s: *mut c_void) -> Option<&'a mut Snap<I>> {
    let p = s as *mut Snap<I>;
    if p.is_null() || (*p).magic != magic_of::<I::Model>(I::FLAVOR.snapshot_tag) {
        None
    } else {
        Some(&mut *p)
    }
}

/// Store `core` in `*state`: reuse the state already there (FMI: "the FMU state
/// pointed to is overwritten"), else allocate a new one.
///
/// # Safety
/// `state` non-NULL; `*state` NULL or a live state of this layer and model.
unsafe fn store<I: FmiInstance>(state: *mut *mut c_void, core: CoreOf<I>) {
    let snap = Snapshot {
        magic: magic_of::<I::Model>(I::FLAVOR.snapshot_tag),
        core,
    };
    match snapshot::<I>(*state) {
        Some(old) => *old = snap,
        None => *state = Box::into_raw(Box::new(snap)) as *mut c_void,
    }
}

/// `GetFMUState`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn get<I: FmiInstance>(
    inst: &mut I,
    function: &str,
    state: *mut *mut c_void,
) -> I::Status {
    if state.is_null() {
        let word = I::FLAVOR.state_word;
        return inst.fail(&format!("{function}: {word} pointer is NULL"));
    }
    store::<I>(state, inst.core().clone());
    I::OK
}

/// `SetFMUState`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn set<I: FmiInstance>(inst: &mut I, function: &str, state: *mut c_void) -> I::Status {
    let Some(s) = snapshot::<I>(state) else {
        return inst.fail(&format!(
            "{function}: not an FMU state of this FMU (NULL or foreign)"
        ));
    };
    *inst.core_mut() = s.core.clone();
    let c = inst.core();
    let msg = format!("FMU state restored (t = {}, phase {:?})", c.time, c.phase);
    inst.log().debug(EVENTS, &msg);
    I::OK
}

/// `FreeFMUState`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn free<I: FmiInstance>(
    inst: &mut I,
    function: &str,
    state: *mut *mut c_void,
) -> I::Status {
    if state.is_null() || (*state).is_null() {
        return I::OK;
    }
    match snapshot::<I>(*state) {
        Some(s) => {
            s.magic = 0;
            drop(Box::from_raw(s as *mut Snap<I>));
            *state = std::ptr::null_mut();
            I::OK
        }
        None => inst.fail(&format!("{function}: not an FMU state of this FMU")),
    }
}

/// `SerializedFMUStateSize`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn serialized_size<I: FmiInstance>(
    inst: &mut I,
    function: &str,
    state: *mut c_void,
    size: *mut usize,
) -> I::Status {
    match (snapshot::<I>(state), size.is_null()) {
        (Some(s), false) => {
            *size = s.core.to_bytes(&I::FLAVOR, &I::token()).len();
            I::OK
        }
        (None, _) => inst.fail(&format!("{function}: not an FMU state of this FMU")),
        (_, true) => inst.fail(&format!("{function}: size pointer is NULL")),
    }
}

/// `SerializeFMUState`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn serialize<I: FmiInstance>(
    inst: &mut I,
    function: &str,
    state: *mut c_void,
    buf: *mut u8,
    size: usize,
) -> I::Status {
    let Some(s) = snapshot::<I>(state) else {
        return inst.fail(&format!("{function}: not an FMU state of this FMU"));
    };
    let bytes = s.core.to_bytes(&I::FLAVOR, &I::token());
    if bytes.len() > size {
        return inst.fail(&format!(
            "{function}: buffer of {size} bytes, {} needed ({})",
            bytes.len(),
            I::FLAVOR.size_function
        ));
    }
    match slice_mut(buf, bytes.len()) {
        Ok(out) => {
            out.copy_from_slice(&bytes);
            I::OK
        }
        Err(_) => inst.fail(&format!("{function}: buffer is NULL")),
    }
}

/// `DeserializeFMUState`.
///
/// # Safety
/// FMI pointers.
pub unsafe fn deserialize<I: FmiInstance>(
    inst: &mut I,
    function: &str,
    buf: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> I::Status {
    if state.is_null() {
        let word = I::FLAVOR.state_word;
        return inst.fail(&format!("{function}: {word} pointer is NULL"));
    }
    let Ok(data) = slice(buf, size) else {
        return inst.fail(&format!("{function}: buffer is NULL"));
    };
    let core = CoreOf::<I>::from_bytes(
        data,
        &I::FLAVOR,
        &I::token(),
        inst.core().model.as_ref(),
        inst.log(),
    );
    match core {
        Ok(c) => {
            store::<I>(state, c);
            I::OK
        }
        Err(e) => inst.fail(&format!("{function}: {e}")),
    }
}
