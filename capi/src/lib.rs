//! The C API of uav-erg: the Explicit Reference Governor and the ideal plant for C
//! firmware, as a static library (`libuav_erg_capi.a`) and the header `uav_erg.h`
//! that cbindgen generates from this file (`capi/include/uav_erg.h`).
//!
//! - A governor is created from a design computed on the ground: a blob
//!   (`uav-erg design SCENARIO --emit bin`) or a [`DesignData`] struct
//!   (`--emit c` writes its initializer), and an initial state (eq. 56 is checked).
//! - [`uav_erg_governor_step`] takes the state and the reference and gives the thrust,
//!   torque, applied reference and margins; it allocates nothing.
//! - Every function returns a [`UavErgStatus`]; on an error,
//!   [`uav_erg_last_error_message`] gives a message naming the value and the rule.
//!   No panic crosses the boundary: each entry point runs under `catch_unwind` and a
//!   panic (a bug) is reported as [`UavErgStatus::Panic`].
//!
//! `examples/c/paper.c` flies the paper scenario through this API; `tests/c_example.rs`
//! builds it with the system's `cc` and checks that it flies the Rust flight bit for bit.
//!
//! Conventions are the core's: SI units, z down, FRD body frame, Hamilton quaternion
//! `q = (w, x, y, z)` scalar first, body to world.

use std::cell::RefCell;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use uav_erg::design::data::DesignData;
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference};
use uav_erg::model::{IdealPlant, Plant, State};
use uav_erg::sim::saturate;

/// Wall slots of a `UavErgDesignData` (`uav_erg::design::data::MAX_WALLS`).
pub const UAV_ERG_MAX_WALLS: usize = 8;
/// Sphere slots of a `UavErgDesignData` (`uav_erg::design::data::MAX_SPHERES`).
pub const UAV_ERG_MAX_SPHERES: usize = 8;
/// The design blob format this library reads (`uav_erg::design::data::FORMAT_VERSION`).
pub const UAV_ERG_FORMAT_VERSION: u32 = 4;
/// The length of a design blob in bytes (`uav_erg::design::data::BLOB_LEN`).
pub const UAV_ERG_BLOB_LEN: usize = 1648;
// (cbindgen writes only this crate's constants: the core's, checked equal here)
const _: () = {
    use uav_erg::design::data as d;
    assert!(UAV_ERG_MAX_WALLS == d::MAX_WALLS && UAV_ERG_MAX_SPHERES == d::MAX_SPHERES);
    assert!(UAV_ERG_FORMAT_VERSION == d::FORMAT_VERSION && UAV_ERG_BLOB_LEN == d::BLOB_LEN);
};

/// The result of every call.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UavErgStatus {
    /// Success.
    Ok = 0,
    /// A required pointer was NULL.
    NullPointer = 1,
    /// The design blob is corrupted, truncated, foreign or of another format version.
    BadBlob = 2,
    /// The design's values break a rule (an inconsistent or out-of-range design).
    BadDesign = 3,
    /// The initial state violates eq. 56 (a dynamic safety margin is negative).
    InitialCondition = 4,
    /// A state, reference or step length is not finite or out of range.
    BadInput = 5,
    /// An internal error (a bug): the object must not be used further.
    Panic = 6,
}

/// The state x = (p, v, q, omega): position (m) and velocity (m/s) in the world frame
/// (z down), attitude quaternion (w, x, y, z) body to world, body rates (rad/s).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavErgState {
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub q: [f64; 4],
    pub omega: [f64; 3],
}

/// The guidance reference: position r (m) and yaw phi (rad).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavErgReference {
    pub r: [f64; 3],
    pub phi: f64,
}

/// What one step gives.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavErgStepOutput {
    /// Thrust T (N) and body torque tau (N m) to apply now.
    pub thrust: f64,
    pub torque: [f64; 3],
    /// The applied reference (w (m), theta (rad)) this sample's control used.
    pub w: [f64; 3],
    pub theta: f64,
    /// Delta_w and Delta_theta (eq. 30), >= 0.
    pub delta_w: f64,
    pub delta_theta: f64,
    /// The attitude error alpha~ (rad).
    pub alpha_err: f64,
    /// The active (smallest) margin: 1 attitude, 2 torque, 3 thrust, 11 + i wall i,
    /// 21 + j sphere j.
    pub active: i32,
    /// Lyapunov values: V_Out, V_In, phi_In(V_In) (rad), V_T, V_W.
    pub v_out: f64,
    pub v_in: f64,
    pub phi_in: f64,
    pub v_t: f64,
    pub v_w: f64,
}

/// A governor with its design (opaque).
pub struct UavErgGovernor {
    design: Design,
    gov: Governor,
}

/// The ideal plant: eq. 2 integrated by RK4 (opaque).
pub struct UavErgPlant {
    plant: IdealPlant,
    t_max: f64,
    tau_max: f64,
}

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

type Failure = (UavErgStatus, String);

/// Run `f` with panics caught; record the message of a failure.
fn guard(f: impl FnOnce() -> Result<(), Failure>) -> UavErgStatus {
    let (status, msg) = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return UavErgStatus::Ok,
        Ok(Err(fail)) => fail,
        Err(_) => (
            UavErgStatus::Panic,
            "internal error (a panic, caught at the C boundary): please report it".into(),
        ),
    };
    LAST_ERROR.with(|e| *e.borrow_mut() = msg);
    status
}

fn null(what: &str) -> Failure {
    (UavErgStatus::NullPointer, format!("`{what}` is NULL"))
}

/// # Safety
/// `p` is NULL or points to a valid `T`.
unsafe fn get<'a, T>(p: *const T, what: &str) -> Result<&'a T, Failure> {
    unsafe { p.as_ref() }.ok_or_else(|| null(what))
}

/// # Safety
/// `p` is NULL or points to a valid `T` not aliased during the call.
unsafe fn get_mut<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    unsafe { p.as_mut() }.ok_or_else(|| null(what))
}

fn state_of(x: &UavErgState, what: &str) -> Result<State, Failure> {
    let finite =
        x.p.iter()
            .chain(&x.v)
            .chain(&x.q)
            .chain(&x.omega)
            .all(|c| c.is_finite());
    let n2: f64 = x.q.iter().map(|c| c * c).sum();
    if !finite || (n2 - 1.0).abs() > 1e-6 {
        return Err((
            UavErgStatus::BadInput,
            format!("invalid `{what}` = {x:?}: must be finite with |q| = 1 (within 1e-6 in |q|^2)"),
        ));
    }
    Ok(State {
        p: Vector3::from(x.p),
        v: Vector3::from(x.v),
        q: UnitQuaternion::new_unchecked(Quaternion::new(x.q[0], x.q[1], x.q[2], x.q[3])),
        omega: Vector3::from(x.omega),
    })
}

fn c_state(x: &State) -> UavErgState {
    let q = x.q.quaternion();
    UavErgState {
        p: x.p.into(),
        v: x.v.into(),
        q: [q.w, q.i, q.j, q.k],
        omega: x.omega.into(),
    }
}

fn new_governor(
    design: Result<Design, Failure>,
    x0: *const UavErgState,
    out: *mut *mut UavErgGovernor,
) -> Result<(), Failure> {
    if out.is_null() {
        return Err(null("out"));
    }
    // SAFETY: the caller passes NULL or a valid state.
    let x0 = state_of(unsafe { get(x0, "x0") }?, "x0")?;
    let design = design?;
    let gov = Governor::new(&design, &x0, None)
        .map_err(|e| (UavErgStatus::InitialCondition, e.to_string()))?;
    let g = Box::new(UavErgGovernor { design, gov });
    // SAFETY: `out` is non-NULL and writable (the caller's contract).
    unsafe { *out = Box::into_raw(g) };
    Ok(())
}

/// Create a governor from a design blob of `len` bytes and the initial state `x0`
/// (w(0) = p(0), theta(0) = yaw(q(0)); eq. 56 checked). On success `*out` is the new
/// governor, to be freed with [`uav_erg_governor_free`]; on an error `*out` is
/// untouched.
///
/// # Safety
/// `blob` points to `len` readable bytes; `x0` to a state; `out` to writable storage.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_new_from_blob(
    blob: *const u8,
    len: usize,
    x0: *const UavErgState,
    out: *mut *mut UavErgGovernor,
) -> UavErgStatus {
    guard(|| {
        if blob.is_null() {
            return Err(null("blob"));
        }
        // SAFETY: `blob` is non-NULL and points to `len` bytes (the caller's contract).
        let bytes = unsafe { std::slice::from_raw_parts(blob, len) };
        let design = DesignData::from_bytes(bytes)
            .map_err(|e| (UavErgStatus::BadBlob, e.to_string()))
            .and_then(|d| {
                Design::from_data(&d).map_err(|e| (UavErgStatus::BadDesign, e.to_string()))
            });
        new_governor(design, x0, out)
    })
}

/// Create a governor from a design struct (e.g. `UAV_ERG_DESIGN` of the header that
/// `uav-erg design SCENARIO --emit c` writes) and the initial state `x0`; as
/// [`uav_erg_governor_new_from_blob`] otherwise.
///
/// # Safety
/// `data` points to a design struct; `x0` to a state; `out` to writable storage.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_new_from_data(
    data: *const DesignData,
    x0: *const UavErgState,
    out: *mut *mut UavErgGovernor,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: NULL or a valid design struct (the caller's contract).
        let data = unsafe { get(data, "data") }?;
        let design = Design::from_data(data).map_err(|e| (UavErgStatus::BadDesign, e.to_string()));
        new_governor(design, x0, out)
    })
}

/// One sample: the cascade's thrust and torque for the current applied reference, the
/// margins, and the update of the applied reference toward `reference` (eq. 29).
/// Allocation-free. On an error `*out` and the governor are unchanged.
///
/// # Safety
/// `gov` is a governor from this API; `x`, `reference` valid; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_step(
    gov: *mut UavErgGovernor,
    x: *const UavErgState,
    reference: *const UavErgReference,
    out: *mut UavErgStepOutput,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: the caller's contract, above.
        let (g, x, r, out) = unsafe {
            (
                get_mut(gov, "gov")?,
                get(x, "x")?,
                get(reference, "reference")?,
                get_mut(out, "out")?,
            )
        };
        let x = state_of(x, "x")?;
        if !(r.r.iter().all(|c| c.is_finite()) && r.phi.is_finite()) {
            return Err((
                UavErgStatus::BadInput,
                format!("invalid `reference` = {r:?}: must be finite"),
            ));
        }
        let o = g.gov.step(&g.design, &x, &Reference::new(r.r, r.phi));
        let l = o.lyapunov;
        *out = UavErgStepOutput {
            thrust: o.thrust,
            torque: o.torque.into(),
            w: o.w.into(),
            theta: o.theta,
            delta_w: o.delta_w,
            delta_theta: o.delta_theta,
            alpha_err: o.alpha_err,
            active: o.active.code(),
            v_out: l.v_out,
            v_in: l.v_in,
            phi_in: l.phi_in,
            v_t: l.v_t,
            v_w: l.v_w,
        };
        Ok(())
    })
}

/// Restart the governor at the state `x0` (w = p(0), theta = yaw(q(0)); eq. 56
/// checked). On an error the governor is unchanged.
///
/// # Safety
/// `gov` is a governor from this API; `x0` a valid state.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_reset(
    gov: *mut UavErgGovernor,
    x0: *const UavErgState,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: the caller's contract, above.
        let (g, x0) = unsafe { (get_mut(gov, "gov")?, get(x0, "x0")?) };
        let x0 = state_of(x0, "x0")?;
        g.gov = Governor::new(&g.design, &x0, None)
            .map_err(|e| (UavErgStatus::InitialCondition, e.to_string()))?;
        Ok(())
    })
}

/// The design's controller sample period (s): the step length of the ERG's
/// integration, at which [`uav_erg_governor_step`] is to be called. 0 for NULL.
///
/// # Safety
/// `gov` is NULL or a governor from this API.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_sample_period(gov: *const UavErgGovernor) -> f64 {
    // SAFETY: the caller's contract, above.
    unsafe { gov.as_ref() }.map_or(0.0, |g| g.design.params.erg.erg_step)
}

/// Free a governor (NULL is ignored).
///
/// # Safety
/// `gov` is NULL or a governor from this API, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_governor_free(gov: *mut UavErgGovernor) {
    if !gov.is_null() {
        // SAFETY: made by Box::into_raw in new_governor (the caller's contract).
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(gov) })));
    }
}

/// Create the ideal plant (eq. 2 by RK4, sub-steps of at most `max_step` s) for the
/// vehicle of `gov`'s design, at the state `x0`.
///
/// # Safety
/// `gov` is a governor from this API; `x0` a valid state; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_plant_new(
    gov: *const UavErgGovernor,
    x0: *const UavErgState,
    max_step: f64,
    out: *mut *mut UavErgPlant,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: the caller's contract, above.
        let (g, x0) = unsafe { (get(gov, "gov")?, get(x0, "x0")?) };
        if out.is_null() {
            return Err(null("out"));
        }
        let x0 = state_of(x0, "x0")?;
        if !(max_step.is_finite() && max_step > 0.0) {
            return Err((
                UavErgStatus::BadInput,
                format!("invalid `max_step` = {max_step}: must be finite and > 0"),
            ));
        }
        let lim = g.design.params.limits;
        let p = Box::new(UavErgPlant {
            plant: IdealPlant::new(&g.design.params.vehicle, x0, max_step),
            t_max: lim.t_max,
            tau_max: lim.tau_max,
        });
        // SAFETY: `out` is non-NULL and writable.
        unsafe { *out = Box::into_raw(p) };
        Ok(())
    })
}

/// Hold the command (thrust (N), body torque (N m)) for `dt` s and advance the plant.
/// The command is saturated as the actuators would (T in [0, T_max], |tau| <= tau_max,
/// as `uav_erg::sim::saturate`; a no-op while the governor keeps them inside).
///
/// # Safety
/// `plant` is a plant from this API; `torque` points to 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_plant_advance(
    plant: *mut UavErgPlant,
    thrust: f64,
    torque: *const f64,
    dt: f64,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: the caller's contract, above.
        let (p, tau) = unsafe {
            (
                get_mut(plant, "plant")?,
                get(torque as *const [f64; 3], "torque")?,
            )
        };
        if !(thrust.is_finite() && tau.iter().all(|c| c.is_finite()) && dt.is_finite() && dt > 0.0)
        {
            return Err((
                UavErgStatus::BadInput,
                format!("invalid command (thrust {thrust}, torque {tau:?}, dt {dt}): must be finite, dt > 0"),
            ));
        }
        let cmd = saturate(thrust, Vector3::from(*tau), p.t_max, p.tau_max);
        p.plant.advance(&cmd, dt);
        Ok(())
    })
}

/// The plant's state.
///
/// # Safety
/// `plant` is a plant from this API; `out` writable.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_plant_state(
    plant: *const UavErgPlant,
    out: *mut UavErgState,
) -> UavErgStatus {
    guard(|| {
        // SAFETY: the caller's contract, above.
        let (p, out) = unsafe { (get(plant, "plant")?, get_mut(out, "out")?) };
        *out = c_state(&p.plant.state());
        Ok(())
    })
}

/// Free a plant (NULL is ignored).
///
/// # Safety
/// `plant` is NULL or a plant from this API, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_plant_free(plant: *mut UavErgPlant) {
    if !plant.is_null() {
        // SAFETY: made by Box::into_raw in uav_erg_plant_new.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(plant) })));
    }
}

/// Copy the message of this thread's last failed call into `buf` (at most `len` bytes
/// with the terminating NUL; `buf` may be NULL to ask the length). Returns the
/// message's length without the NUL (0 if no call failed).
///
/// # Safety
/// `buf` is NULL or points to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn uav_erg_last_error_message(buf: *mut c_char, len: usize) -> usize {
    catch_unwind(AssertUnwindSafe(|| {
        LAST_ERROR.with(|e| {
            let msg = e.borrow();
            if !buf.is_null() && len > 0 {
                let n = msg.len().min(len - 1);
                // SAFETY: `buf` has `len` > n bytes (the caller's contract).
                unsafe {
                    std::ptr::copy_nonoverlapping(msg.as_ptr(), buf.cast::<u8>(), n);
                    *buf.add(n) = 0;
                }
            }
            msg.len()
        })
    }))
    .unwrap_or(0)
}
