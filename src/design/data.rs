//! A design computed on the ground and carried to the target as data.
//!
//! [`DesignData`] is a plain, fixed-size (`Copy`, `#[repr(C)]`) value holding the
//! validated parameters and every result of the offline design: everything the
//! per-sample path ([`crate::erg::Governor::step`]) and the ideal plant read.
//! [`Design::from_data`] turns it back into the [`Design`] the governor borrows, equal
//! to the one [`Design::new`] computed, bit for bit (the chi table and the theory report
//! are recomputed from it). It needs neither std nor the convex solver: a `no_std`
//! build loads a design this way.
//!
//! Three carriers, all written by `uav-erg design SCENARIO --emit rust|c|bin --out FILE`:
//! - [`DesignData::to_bytes`] / [`DesignData::from_bytes`]: a versioned little-endian
//!   binary with a CRC-32 ([`BLOB_LEN`] bytes, layout below). A corrupted, truncated,
//!   foreign or other-version blob is refused with a [`DesignDataError`], never used;
//! - [`DesignData::to_rust`]: a Rust `const` (for `include!` in firmware);
//! - [`DesignData::to_c`]: a C header with a struct initializer for the C API's
//!   `UavErgDesignData` (`capi/include/uav_erg.h`).
//!
//! Blob layout (all integers and floats little-endian):
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `UAVERGD\0` |
//! | 8 | 4 | format version ([`FORMAT_VERSION`]) |
//! | 12 | 2 + 2 | [`MAX_WALLS`], [`MAX_SPHERES`] of the writer |
//! | 16 | 4 | payload length in bytes |
//! | 20 | 8 | `n_walls`, `n_spheres` (u32 each) |
//! | 28 | 8 each | every `f64` field of [`DesignData`] in declaration order |
//! | end - 4 | 4 | CRC-32 (ISO-HDLC, as zlib's) of all the bytes before it |
//!
//! ```
//! use uav_erg::design::{data::DesignData, Design};
//! use uav_erg::params::Params;
//! let design = Design::new(&Params::paper()).unwrap();
//! let blob = DesignData::from_design(&design).unwrap().to_bytes();
//! // ... on the target:
//! let loaded = Design::from_data(&DesignData::from_bytes(&blob).unwrap()).unwrap();
//! assert_eq!(loaded, design);
//! let mut bad = blob;
//! bad[100] ^= 0x01;
//! assert!(DesignData::from_bytes(&bad).is_err());
//! ```

use super::certificate::{Certificate, CERTIFICATE_WORDS};
const _: () = assert!(CERTIFICATE_WORDS == 38 && ROTOR_WORDS == 16);
use super::lmi::LyapunovMatrix;
use super::robust::RobustMargin;
use super::Design;
use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use crate::params::{
    DesignChoices, Dsm, ErgTuning, Gains, Limits, Params, Sphere, StepRule, Vehicle, Wall,
};
use core::fmt::Write as _;
use nalgebra::{Matrix2, Matrix3, Vector3};
use thiserror::Error;

/// The most walls a [`DesignData`] holds.
pub const MAX_WALLS: usize = 8;
/// The most spherical no-fly zones a [`DesignData`] holds.
pub const MAX_SPHERES: usize = 8;
/// The binary format's version: bumped whenever the layout or a field's meaning changes.
pub const FORMAT_VERSION: u32 = 4;
/// The blob's first 8 bytes.
pub const MAGIC: [u8; 8] = *b"UAVERGD\0";
/// Header bytes before the payload.
const HEADER_LEN: usize = 20;
/// Payload bytes: the two counts and the `f64` fields.
const PAYLOAD_LEN: usize = core::mem::size_of::<DesignData>();
/// The `f64` fields of a [`DesignData`] (all but the two `u32` counts).
#[cfg(test)]
const F64_WORDS: usize = (PAYLOAD_LEN - 8) / 8;
/// Length of a blob of this format, in bytes.
pub const BLOB_LEN: usize = HEADER_LEN + PAYLOAD_LEN + 4;
/// Words of [`DesignData::rotors`].
pub const ROTOR_WORDS: usize = 16;
/// Name of [`DesignData`] in the C header (cbindgen's `UavErg` prefix).
pub const C_TYPE_NAME: &str = "UavErgDesignData";

const CRC32: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// Everything the per-sample path reads, as one plain value (see the module docs).
///
/// Units are SI (m, kg, s, rad, N); matrices are row-major. Unused wall and sphere
/// slots are zero. An automatic design choice is stored as NaN.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct DesignData {
    /// Number of walls used in `walls`.
    pub n_walls: u32,
    /// Number of spheres used in `spheres`.
    pub n_spheres: u32,
    /// Mass m (kg).
    pub m: f64,
    /// Inertia J (kg m^2), row-major.
    pub j: [f64; 9],
    /// Gravity g (m/s^2).
    pub g: f64,
    /// Outer-loop gains kp, kd (eq. 10) and inner-loop gains hp, hd (eq. 14).
    pub kp: f64,
    pub kd: f64,
    pub hp: f64,
    pub hd: f64,
    /// T_max (N), tau_max (N m), Delta-alpha (rad) (eq. 4a, 4b, 19).
    pub t_max: f64,
    pub tau_max: f64,
    pub dalpha: f64,
    /// The design choices epsilon and eta as given (NaN: chosen by the design).
    pub epsilon_choice: f64,
    pub eta_choice: f64,
    /// ERG tuning (see [`ErgTuning`]).
    pub kappa_w: f64,
    pub kappa_theta: f64,
    pub kappa_tau: f64,
    pub kappa_t: f64,
    pub kappa_wall: f64,
    pub kappa_obs: f64,
    pub dgamma_in: f64,
    pub dgamma_out: f64,
    pub eta_w: f64,
    pub eta_theta: f64,
    pub zeta: f64,
    pub delta: f64,
    pub circulation_a: f64,
    pub erg_step: f64,
    pub disturbance_accel_max: f64,
    pub observer_bandwidth: f64,
    /// The measurement noise the margins reserve for ([`crate::params::MeasurementNoise`]):
    /// standard deviations per axis of position (m), velocity (m/s), attitude (rad) and
    /// angular rate (rad/s).
    pub noise_sigma_p: f64,
    pub noise_sigma_v: f64,
    pub noise_sigma_attitude: f64,
    pub noise_sigma_omega: f64,
    /// The kind of dynamic safety margins: 0 Lyapunov, 1 trajectory ([`Dsm`]), 2
    /// trajectory with the verified jump ([`StepRule::VerifiedJump`]), and the
    /// trajectory margins' horizon (s) and terminal kappa.
    pub dsm: f64,
    pub horizon_s: f64,
    pub kappa_terminal: f64,
    /// The declared rotors (`Params::rotors`, [`crate::rotors::RotorsSpec`]): present (0
    /// or 1), arm_m, k_f, k_m, w_min, w_max, tau_m, k_d, c_d (3), the spin senses (4; all
    /// 0 for the default), the priority (0 yaw_last, 1 clip); all zero when absent
    /// (`ROTOR_WORDS` = 16 words, a literal for the C header).
    pub rotors: [f64; 16],
    /// Walls (c_x, c_y, c_z, d), |c| = 1, admissible where c^T p + d >= 0 (eq. 4c).
    pub walls: [[f64; 4]; MAX_WALLS],
    /// Spheres (x, y, z, R), admissible where |p - p0| >= R (eq. 4d).
    pub spheres: [[f64; 4]; MAX_SPHERES],
    /// J^-1, row-major.
    pub j_inv: [f64; 9],
    /// The offline design's results, as in [`Design`].
    pub epsilon: f64,
    pub dalpha_max: f64,
    pub gamma_dalpha: f64,
    pub eta: f64,
    pub eta_bar: f64,
    pub phi_in_gain: f64,
    pub gamma_tau: f64,
    pub gamma_tau_level: f64,
    pub phi_in_gamma_tau: f64,
    /// P_W and P_T (eq. 47, 42), 2x2 row-major.
    pub p_w: [f64; 4],
    pub p_t: [f64; 4],
    pub cw_pinv_cw: f64,
    pub gamma_t: f64,
    /// The robust margin (`design::robust`; all zero when `disturbance_accel_max` is 0):
    /// d_max (m/s^2), decay rate lambda (1/s), its P and Q = P^-1 (row-major), the
    /// solver's iteration count, the level s_d and the bound b (m).
    pub robust_d_max: f64,
    pub robust_lambda: f64,
    pub robust_p: [f64; 4],
    pub robust_q: [f64; 4],
    pub robust_iterations: f64,
    pub robust_level: f64,
    pub robust_bound: f64,
    /// The certificate ([`super::certificate::Certificate::to_array`];
    /// `CERTIFICATE_WORDS` = 38 words, a literal for the C header).
    pub certificate: [f64; 38],
}

/// Equal bit for bit (a NaN equals the same NaN, 0 differs from -0).
impl PartialEq for DesignData {
    fn eq(&self, other: &Self) -> bool {
        self.to_bytes()[..BLOB_LEN - 4] == other.to_bytes()[..BLOB_LEN - 4]
    }
}

/// How a field is printed by the emitters.
#[derive(Clone, Copy)]
enum Shape {
    Scalar,
    Array,
    /// Rows of this many values.
    Rows(usize),
}

/// A blob or a design that cannot be loaded. Nothing of a refused blob is used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignDataError {
    /// The blob's length is not that of this format.
    #[error("design blob: {len} bytes, this format has {expected}")]
    Length { len: usize, expected: usize },
    /// The blob does not start with [`MAGIC`].
    #[error("design blob: magic {found:02x?} is not a uav-erg design (`UAVERGD\\0`)")]
    Magic { found: [u8; 8] },
    /// Written by another version of the format.
    #[error("design blob: format version {found}, this build reads version {expected}")]
    Version { found: u32, expected: u32 },
    /// Written with other capacities or another layout.
    #[error("design blob: layout (MAX_WALLS {walls}, MAX_SPHERES {spheres}, payload {payload} bytes) differs from this build's ({MAX_WALLS}, {MAX_SPHERES}, {PAYLOAD_LEN})")]
    Layout {
        walls: u16,
        spheres: u16,
        payload: u32,
    },
    /// The CRC-32 does not match: the blob is corrupted.
    #[error("design blob: CRC-32 {stored:#010x} stored, {computed:#010x} computed (corrupted)")]
    Checksum { stored: u32, computed: u32 },
    /// The values break a rule (an inconsistent or out-of-range design).
    #[error(transparent)]
    Param(#[from] ParamError),
}

fn le_u32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn le_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

fn choice(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

fn unchoice(x: f64) -> Option<f64> {
    (!x.is_nan()).then_some(x)
}

fn rows3(m: &Matrix3<f64>) -> [f64; 9] {
    core::array::from_fn(|k| m[(k / 3, k % 3)])
}

fn rows2(m: &Matrix2<f64>) -> [f64; 4] {
    core::array::from_fn(|k| m[(k / 2, k % 2)])
}

impl DesignData {
    /// Every field but the counts, in the blob's order: (name, values, shape). The one
    /// list of fields for the binary format and both emitters (tested to cover the
    /// whole struct).
    fn for_each_field(&mut self, mut f: impl FnMut(&'static str, &mut [f64], Shape)) {
        use Shape::{Array, Rows, Scalar};
        let s = self;
        f("m", core::slice::from_mut(&mut s.m), Scalar);
        f("j", &mut s.j, Array);
        for (name, x) in [
            ("g", &mut s.g),
            ("kp", &mut s.kp),
            ("kd", &mut s.kd),
            ("hp", &mut s.hp),
            ("hd", &mut s.hd),
            ("t_max", &mut s.t_max),
            ("tau_max", &mut s.tau_max),
            ("dalpha", &mut s.dalpha),
            ("epsilon_choice", &mut s.epsilon_choice),
            ("eta_choice", &mut s.eta_choice),
            ("kappa_w", &mut s.kappa_w),
            ("kappa_theta", &mut s.kappa_theta),
            ("kappa_tau", &mut s.kappa_tau),
            ("kappa_t", &mut s.kappa_t),
            ("kappa_wall", &mut s.kappa_wall),
            ("kappa_obs", &mut s.kappa_obs),
            ("dgamma_in", &mut s.dgamma_in),
            ("dgamma_out", &mut s.dgamma_out),
            ("eta_w", &mut s.eta_w),
            ("eta_theta", &mut s.eta_theta),
            ("zeta", &mut s.zeta),
            ("delta", &mut s.delta),
            ("circulation_a", &mut s.circulation_a),
            ("erg_step", &mut s.erg_step),
            ("disturbance_accel_max", &mut s.disturbance_accel_max),
            ("observer_bandwidth", &mut s.observer_bandwidth),
            ("noise_sigma_p", &mut s.noise_sigma_p),
            ("noise_sigma_v", &mut s.noise_sigma_v),
            ("noise_sigma_attitude", &mut s.noise_sigma_attitude),
            ("noise_sigma_omega", &mut s.noise_sigma_omega),
            ("dsm", &mut s.dsm),
            ("horizon_s", &mut s.horizon_s),
            ("kappa_terminal", &mut s.kappa_terminal),
        ] {
            f(name, core::slice::from_mut(x), Scalar);
        }
        f("rotors", &mut s.rotors, Array);
        f("walls", s.walls.as_flattened_mut(), Rows(4));
        f("spheres", s.spheres.as_flattened_mut(), Rows(4));
        f("j_inv", &mut s.j_inv, Array);
        for (name, x) in [
            ("epsilon", &mut s.epsilon),
            ("dalpha_max", &mut s.dalpha_max),
            ("gamma_dalpha", &mut s.gamma_dalpha),
            ("eta", &mut s.eta),
            ("eta_bar", &mut s.eta_bar),
            ("phi_in_gain", &mut s.phi_in_gain),
            ("gamma_tau", &mut s.gamma_tau),
            ("gamma_tau_level", &mut s.gamma_tau_level),
            ("phi_in_gamma_tau", &mut s.phi_in_gamma_tau),
        ] {
            f(name, core::slice::from_mut(x), Scalar);
        }
        f("p_w", &mut s.p_w, Array);
        f("p_t", &mut s.p_t, Array);
        f(
            "cw_pinv_cw",
            core::slice::from_mut(&mut s.cw_pinv_cw),
            Scalar,
        );
        f("gamma_t", core::slice::from_mut(&mut s.gamma_t), Scalar);
        f(
            "robust_d_max",
            core::slice::from_mut(&mut s.robust_d_max),
            Scalar,
        );
        f(
            "robust_lambda",
            core::slice::from_mut(&mut s.robust_lambda),
            Scalar,
        );
        f("robust_p", &mut s.robust_p, Array);
        f("robust_q", &mut s.robust_q, Array);
        for (name, x) in [
            ("robust_iterations", &mut s.robust_iterations),
            ("robust_level", &mut s.robust_level),
            ("robust_bound", &mut s.robust_bound),
        ] {
            f(name, core::slice::from_mut(x), Scalar);
        }
        f("certificate", &mut s.certificate, Array);
    }

    /// The data of a design. Errors if it has more walls or spheres than fit
    /// ([`MAX_WALLS`], [`MAX_SPHERES`]).
    pub fn from_design(d: &Design) -> Result<DesignData, ParamError> {
        let p = &d.params;
        if p.walls.len() > MAX_WALLS {
            return Err(ParamError::invalid(
                "walls",
                p.walls.len(),
                "at most MAX_WALLS = 8 walls fit a design blob",
            ));
        }
        if p.spheres.len() > MAX_SPHERES {
            return Err(ParamError::invalid(
                "spheres",
                p.spheres.len(),
                "at most MAX_SPHERES = 8 spheres fit a design blob",
            ));
        }
        let mut walls = [[0.0; 4]; MAX_WALLS];
        for (slot, w) in walls.iter_mut().zip(&p.walls) {
            *slot = [w.c.x, w.c.y, w.c.z, w.d];
        }
        let mut spheres = [[0.0; 4]; MAX_SPHERES];
        for (slot, s) in spheres.iter_mut().zip(&p.spheres) {
            *slot = [s.center.x, s.center.y, s.center.z, s.radius];
        }
        let (e, g, l) = (&p.erg, &p.gains, &p.limits);
        Ok(DesignData {
            n_walls: p.walls.len() as u32,
            n_spheres: p.spheres.len() as u32,
            m: p.vehicle.m,
            j: rows3(&p.vehicle.j),
            g: p.vehicle.g,
            kp: g.kp,
            kd: g.kd,
            hp: g.hp,
            hd: g.hd,
            t_max: l.t_max,
            tau_max: l.tau_max,
            dalpha: l.dalpha,
            epsilon_choice: choice(p.choices.epsilon),
            eta_choice: choice(p.choices.eta),
            kappa_w: e.kappa_w,
            kappa_theta: e.kappa_theta,
            kappa_tau: e.kappa_tau,
            kappa_t: e.kappa_t,
            kappa_wall: e.kappa_wall,
            kappa_obs: e.kappa_obs,
            dgamma_in: e.dgamma_in,
            dgamma_out: e.dgamma_out,
            eta_w: e.eta_w,
            eta_theta: e.eta_theta,
            zeta: e.zeta,
            delta: e.delta,
            circulation_a: e.circulation_a,
            erg_step: e.erg_step,
            disturbance_accel_max: e.disturbance_accel_max,
            observer_bandwidth: e.observer_bandwidth,
            noise_sigma_p: p.noise.sigma_p,
            noise_sigma_v: p.noise.sigma_v,
            noise_sigma_attitude: p.noise.sigma_attitude,
            noise_sigma_omega: p.noise.sigma_omega,
            dsm: crate::params::margins_code(e.dsm, e.step_rule) as f64,
            horizon_s: e.horizon_s,
            kappa_terminal: e.kappa_terminal,
            rotors: rotor_words(p.rotors.as_ref()),
            walls,
            spheres,
            j_inv: rows3(&d.j_inv),
            epsilon: d.epsilon,
            dalpha_max: d.dalpha_max,
            gamma_dalpha: d.gamma_dalpha,
            eta: d.eta,
            eta_bar: d.eta_bar,
            phi_in_gain: d.phi_in_gain,
            gamma_tau: d.gamma_tau,
            gamma_tau_level: d.gamma_tau_level,
            phi_in_gamma_tau: d.phi_in_gamma_tau,
            p_w: rows2(&d.p_w),
            p_t: rows2(&d.p_t),
            cw_pinv_cw: d.cw_pinv_cw,
            gamma_t: d.gamma_t,
            robust_d_max: d.robust.map_or(0.0, |r| r.d_max),
            robust_lambda: d.robust.map_or(0.0, |r| r.lambda),
            robust_p: d.robust.map_or([0.0; 4], |r| rows2(&r.lyap.p)),
            robust_q: d.robust.map_or([0.0; 4], |r| rows2(&r.lyap.q)),
            robust_iterations: d.robust.map_or(0.0, |r| f64::from(r.lyap.iterations)),
            robust_level: d.robust.map_or(0.0, |r| r.level),
            robust_bound: d.robust.map_or(0.0, |r| r.bound),
            certificate: d.certificate.to_array(),
        })
    }

    /// The [`Design`] these values describe, without the chi table and the theory
    /// report and without the design checks ([`Design::from_data`] does both).
    /// Errors: counts above the capacity, non-zero unused slots, parameters that
    /// [`Params::validated`] refuses or that it would change (wall normals not unit).
    pub(crate) fn design_unchecked(&self) -> Result<Design, ParamError> {
        let (nw, ns) = (self.n_walls as usize, self.n_spheres as usize);
        if nw > MAX_WALLS {
            return Err(ParamError::invalid(
                "n_walls",
                nw,
                "must be <= MAX_WALLS = 8",
            ));
        }
        if ns > MAX_SPHERES {
            return Err(ParamError::invalid(
                "n_spheres",
                ns,
                "must be <= MAX_SPHERES = 8",
            ));
        }
        let unused = self.walls[nw..]
            .iter()
            .chain(&self.spheres[ns..])
            .flatten()
            .any(|x| x.to_bits() != 0);
        if unused {
            return Err(ParamError::invalid(
                "walls/spheres",
                format!("{nw} walls, {ns} spheres"),
                "unused wall and sphere slots must be zero",
            ));
        }
        let whole = self.dsm.fract() == 0.0 && self.dsm.abs() <= i32::MAX as f64;
        let (dsm, step_rule): (Dsm, StepRule) = if whole {
            crate::params::margins_from_code(self.dsm as i32)?
        } else {
            return Err(ParamError::invalid(
                "dsm",
                self.dsm,
                "dsm must be 0 (lyapunov), 1 (trajectory) or 2 (trajectory, verified jump)",
            ));
        };
        let m3 = |a: &[f64; 9]| Matrix3::from_fn(|i, k| a[3 * i + k]);
        let m2 = |a: &[f64; 4]| Matrix2::from_fn(|i, k| a[2 * i + k]);
        let params = Params {
            vehicle: Vehicle {
                m: self.m,
                j: m3(&self.j),
                g: self.g,
            },
            gains: Gains {
                kp: self.kp,
                kd: self.kd,
                hp: self.hp,
                hd: self.hd,
            },
            limits: Limits {
                t_max: self.t_max,
                tau_max: self.tau_max,
                dalpha: self.dalpha,
            },
            choices: DesignChoices {
                epsilon: unchoice(self.epsilon_choice),
                eta: unchoice(self.eta_choice),
            },
            erg: ErgTuning {
                kappa_w: self.kappa_w,
                kappa_theta: self.kappa_theta,
                kappa_tau: self.kappa_tau,
                kappa_t: self.kappa_t,
                kappa_wall: self.kappa_wall,
                kappa_obs: self.kappa_obs,
                dgamma_in: self.dgamma_in,
                dgamma_out: self.dgamma_out,
                eta_w: self.eta_w,
                eta_theta: self.eta_theta,
                zeta: self.zeta,
                delta: self.delta,
                circulation_a: self.circulation_a,
                erg_step: self.erg_step,
                disturbance_accel_max: self.disturbance_accel_max,
                observer_bandwidth: self.observer_bandwidth,
                dsm,
                horizon_s: self.horizon_s,
                kappa_terminal: self.kappa_terminal,
                step_rule,
            },
            walls: self.walls[..nw]
                .iter()
                .map(|w| Wall {
                    c: Vector3::new(w[0], w[1], w[2]),
                    d: w[3],
                })
                .collect(),
            spheres: self.spheres[..ns]
                .iter()
                .map(|s| Sphere {
                    center: Vector3::new(s[0], s[1], s[2]),
                    radius: s[3],
                })
                .collect(),
            noise: crate::params::MeasurementNoise {
                sigma_p: self.noise_sigma_p,
                sigma_v: self.noise_sigma_v,
                sigma_attitude: self.noise_sigma_attitude,
                sigma_omega: self.noise_sigma_omega,
            },
            rotors: rotors_of(&self.rotors)?,
        };
        // the rules of Params::validated; the values are kept as they are (validating
        // again would renormalize the wall normals and could move their last bits)
        params.validated()?;
        for (i, w) in params.walls.iter().enumerate() {
            let n = w.c.norm();
            if (n - 1.0).abs() > 1e-12 {
                return Err(ParamError::invalid(
                    format!("walls[{i}].c"),
                    n,
                    "a wall normal in a design must have unit norm",
                ));
            }
        }
        Ok(Design {
            params,
            j_inv: m3(&self.j_inv),
            epsilon: self.epsilon,
            dalpha_max: self.dalpha_max,
            gamma_dalpha: self.gamma_dalpha,
            eta: self.eta,
            eta_bar: self.eta_bar,
            phi_in_gain: self.phi_in_gain,
            gamma_tau: self.gamma_tau,
            gamma_tau_level: self.gamma_tau_level,
            phi_in_gamma_tau: self.phi_in_gamma_tau,
            p_w: m2(&self.p_w),
            p_t: m2(&self.p_t),
            cw_pinv_cw: self.cw_pinv_cw,
            gamma_t: self.gamma_t,
            chi_table: Vec::new(),
            conditions: Vec::new(),
            robust: self.robust()?,
            certificate: Certificate::from_array(&self.certificate),
            guarantees: Vec::new(),
        })
    }

    /// The robust margin these values carry: present iff `disturbance_accel_max` > 0
    /// (as `Design::new` makes it), its fields all zero otherwise.
    fn robust(&self) -> Result<Option<RobustMargin>, ParamError> {
        let words = [
            self.robust_d_max,
            self.robust_lambda,
            self.robust_iterations,
            self.robust_level,
            self.robust_bound,
        ];
        let all = words.iter().chain(&self.robust_p).chain(&self.robust_q);
        if self.disturbance_accel_max.partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater) {
            if all.clone().any(|x| x.to_bits() != 0) {
                return Err(ParamError::invalid(
                    "robust_*",
                    "non-zero",
                    "the robust margin's fields must be zero when disturbance_accel_max is 0",
                ));
            }
            return Ok(None);
        }
        let it = self.robust_iterations;
        let ok = all.clone().all(|x| x.is_finite())
            && self.robust_d_max == self.disturbance_accel_max
            && self.robust_lambda > 0.0
            && self.robust_bound >= 0.0
            && it >= 0.0
            && it <= f64::from(u32::MAX)
            && it == (it as u32) as f64
            && self.robust_p == self.p_w;
        if !ok {
            return Err(ParamError::invalid(
                "robust_*",
                format!(
                    "d_max {}, lambda {}, bound {}",
                    self.robust_d_max, self.robust_lambda, self.robust_bound
                ),
                "a robust margin needs d_max = disturbance_accel_max, lambda > 0, bound >= 0, P = p_w (design::robust)",
            ));
        }
        let m2 = |a: &[f64; 4]| Matrix2::from_fn(|i, k| a[2 * i + k]);
        Ok(Some(RobustMargin {
            d_max: self.robust_d_max,
            lambda: self.robust_lambda,
            lyap: LyapunovMatrix {
                p: m2(&self.robust_p),
                q: m2(&self.robust_q),
                iterations: it as u32,
            },
            level: self.robust_level,
            bound: self.robust_bound,
        }))
    }

    /// The versioned little-endian blob (layout in the module docs). No allocation.
    pub fn to_bytes(&self) -> [u8; BLOB_LEN] {
        let mut b = [0u8; BLOB_LEN];
        b[..8].copy_from_slice(&MAGIC);
        b[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        b[12..14].copy_from_slice(&(MAX_WALLS as u16).to_le_bytes());
        b[14..16].copy_from_slice(&(MAX_SPHERES as u16).to_le_bytes());
        b[16..20].copy_from_slice(&(PAYLOAD_LEN as u32).to_le_bytes());
        b[20..24].copy_from_slice(&self.n_walls.to_le_bytes());
        b[24..28].copy_from_slice(&self.n_spheres.to_le_bytes());
        let mut at = 28;
        let mut copy = *self;
        copy.for_each_field(|_, xs, _| {
            for x in xs {
                b[at..at + 8].copy_from_slice(&x.to_le_bytes());
                at += 8;
            }
        });
        debug_assert_eq!(at, BLOB_LEN - 4);
        let crc = CRC32.checksum(&b[..BLOB_LEN - 4]);
        b[BLOB_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Read a blob: length, magic, version, layout and CRC-32 are checked before any
    /// value is read. The values' own rules are checked by [`Design::from_data`]
    /// (or use [`Design::from_blob`] for both). No allocation.
    pub fn from_bytes(b: &[u8]) -> Result<DesignData, DesignDataError> {
        if b.len() >= 8 && b[..8] != MAGIC {
            let mut found = [0u8; 8];
            found.copy_from_slice(&b[..8]);
            return Err(DesignDataError::Magic { found });
        }
        if b.len() >= 12 && le_u32(b, 8) != FORMAT_VERSION {
            return Err(DesignDataError::Version {
                found: le_u32(b, 8),
                expected: FORMAT_VERSION,
            });
        }
        if b.len() >= HEADER_LEN {
            let (walls, spheres, payload) = (le_u16(b, 12), le_u16(b, 14), le_u32(b, 16));
            if (walls as usize, spheres as usize, payload as usize)
                != (MAX_WALLS, MAX_SPHERES, PAYLOAD_LEN)
            {
                return Err(DesignDataError::Layout {
                    walls,
                    spheres,
                    payload,
                });
            }
        }
        if b.len() != BLOB_LEN {
            return Err(DesignDataError::Length {
                len: b.len(),
                expected: BLOB_LEN,
            });
        }
        let stored = le_u32(b, BLOB_LEN - 4);
        let computed = CRC32.checksum(&b[..BLOB_LEN - 4]);
        if stored != computed {
            return Err(DesignDataError::Checksum { stored, computed });
        }
        let mut d = DesignData::zeroed();
        d.n_walls = le_u32(b, 20);
        d.n_spheres = le_u32(b, 24);
        let mut at = 28;
        d.for_each_field(|_, xs, _| {
            for x in xs {
                let mut w = [0u8; 8];
                w.copy_from_slice(&b[at..at + 8]);
                *x = f64::from_le_bytes(w);
                at += 8;
            }
        });
        Ok(d)
    }

    /// All fields zero.
    pub const fn zeroed() -> DesignData {
        DesignData {
            n_walls: 0,
            n_spheres: 0,
            m: 0.0,
            j: [0.0; 9],
            g: 0.0,
            kp: 0.0,
            kd: 0.0,
            hp: 0.0,
            hd: 0.0,
            t_max: 0.0,
            tau_max: 0.0,
            dalpha: 0.0,
            epsilon_choice: 0.0,
            eta_choice: 0.0,
            kappa_w: 0.0,
            kappa_theta: 0.0,
            kappa_tau: 0.0,
            kappa_t: 0.0,
            kappa_wall: 0.0,
            kappa_obs: 0.0,
            dgamma_in: 0.0,
            dgamma_out: 0.0,
            eta_w: 0.0,
            eta_theta: 0.0,
            zeta: 0.0,
            delta: 0.0,
            circulation_a: 0.0,
            erg_step: 0.0,
            disturbance_accel_max: 0.0,
            observer_bandwidth: 0.0,
            noise_sigma_p: 0.0,
            noise_sigma_v: 0.0,
            noise_sigma_attitude: 0.0,
            noise_sigma_omega: 0.0,
            dsm: 0.0,
            horizon_s: 0.0,
            kappa_terminal: 0.0,
            rotors: [0.0; ROTOR_WORDS],
            walls: [[0.0; 4]; MAX_WALLS],
            spheres: [[0.0; 4]; MAX_SPHERES],
            j_inv: [0.0; 9],
            epsilon: 0.0,
            dalpha_max: 0.0,
            gamma_dalpha: 0.0,
            eta: 0.0,
            eta_bar: 0.0,
            phi_in_gain: 0.0,
            gamma_tau: 0.0,
            gamma_tau_level: 0.0,
            phi_in_gamma_tau: 0.0,
            p_w: [0.0; 4],
            p_t: [0.0; 4],
            cw_pinv_cw: 0.0,
            gamma_t: 0.0,
            robust_d_max: 0.0,
            robust_lambda: 0.0,
            robust_p: [0.0; 4],
            robust_q: [0.0; 4],
            robust_iterations: 0.0,
            robust_level: 0.0,
            robust_bound: 0.0,
            certificate: [0.0; CERTIFICATE_WORDS],
        }
    }

    /// The fields as `name = value` items, floats in the shortest form that reads back
    /// to the same bits (`{:e}`), with the spellings of `lang` for NaN and infinities.
    fn items(&self, lang: Lang) -> Vec<(&'static str, String)> {
        let num = |x: f64| -> String {
            match (x.is_nan(), x.is_infinite(), lang) {
                (true, _, Lang::Rust) => "f64::NAN".into(),
                (true, _, Lang::C) => "NAN".into(),
                (_, true, Lang::Rust) => if x > 0.0 {
                    "f64::INFINITY"
                } else {
                    "f64::NEG_INFINITY"
                }
                .into(),
                (_, true, Lang::C) => if x > 0.0 { "INFINITY" } else { "-INFINITY" }.into(),
                _ => format!("{x:e}"),
            }
        };
        let (open, close) = match lang {
            Lang::Rust => ("[", "]"),
            Lang::C => ("{", "}"),
        };
        let list = |xs: &[f64]| {
            let v: Vec<String> = xs.iter().map(|&x| num(x)).collect();
            format!("{open}{}{close}", v.join(", "))
        };
        let mut out = vec![
            ("n_walls", self.n_walls.to_string()),
            ("n_spheres", self.n_spheres.to_string()),
        ];
        let mut copy = *self;
        copy.for_each_field(|name, xs, shape| {
            let text = match shape {
                Shape::Scalar => num(xs[0]),
                Shape::Array => list(xs),
                Shape::Rows(n) => {
                    let rows: Vec<String> = xs.chunks(n).map(list).collect();
                    format!("{open}{}{close}", rows.join(", "))
                }
            };
            out.push((name, text));
        });
        out
    }

    /// A Rust source file defining `pub const DESIGN: DesignData` (for `include!`);
    /// `title` goes into its first comment line.
    pub fn to_rust(&self, title: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "// {title}\n// Generated by `uav-erg design --emit rust` (design format {FORMAT_VERSION}); do not edit.\n// Load with `uav_erg::design::Design::from_data(&DESIGN)`."
        );
        let _ = writeln!(
            s,
            "#[allow(clippy::approx_constant, clippy::excessive_precision)]\npub const DESIGN: uav_erg::design::data::DesignData = uav_erg::design::data::DesignData {{"
        );
        for (name, v) in self.items(Lang::Rust) {
            let _ = writeln!(s, "    {name}: {v},");
        }
        s.push_str("};\n");
        s
    }

    /// A C header defining `static const UavErgDesignData UAV_ERG_DESIGN` (include it
    /// after `uav_erg.h`); `title` goes into its first comment.
    pub fn to_c(&self, title: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "/* {title}\n * Generated by `uav-erg design --emit c` (design format {FORMAT_VERSION}); do not edit.\n * Pass &UAV_ERG_DESIGN to uav_erg_governor_new_from_data(). */\n#ifndef UAV_ERG_DESIGN_DATA_H\n#define UAV_ERG_DESIGN_DATA_H\n#include <math.h>\n#include \"uav_erg.h\"\n\nstatic const {C_TYPE_NAME} UAV_ERG_DESIGN = {{"
        );
        for (name, v) in self.items(Lang::C) {
            let _ = writeln!(s, "    .{name} = {v},");
        }
        s.push_str("};\n\n#endif /* UAV_ERG_DESIGN_DATA_H */\n");
        s
    }
}

#[derive(Clone, Copy)]
enum Lang {
    Rust,
    C,
}

/// The checks [`Design::new`] makes of its own results, made of loaded values: each
/// error names the field and the rule.
pub(crate) fn check_design(d: &Design) -> Result<(), ParamError> {
    let positive = |f: &'static str, x: f64| {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(ParamError::invalid(f, x, "must be finite and > 0"))
        }
    };
    if !(d.epsilon > 0.0 && d.epsilon < 1.0) {
        return Err(ParamError::invalid(
            "epsilon",
            d.epsilon,
            "epsilon must lie in (0, 1) (eq. 11)",
        ));
    }
    if !(d.params.limits.dalpha < d.dalpha_max && d.dalpha_max <= core::f64::consts::FRAC_PI_2) {
        return Err(ParamError::invalid(
            "dalpha_max",
            d.dalpha_max,
            "Delta-alpha < dalpha_max <= pi/2 (eq. 19, E1)",
        ));
    }
    positive("gamma_dalpha", d.gamma_dalpha)?;
    positive("eta_bar", d.eta_bar)?;
    if !(d.eta > 0.0 && d.eta < d.eta_bar) {
        return Err(ParamError::invalid(
            "eta",
            d.eta,
            "eta must lie in (0, eta_bar) (Prop. 2)",
        ));
    }
    positive("phi_in_gain", d.phi_in_gain)?;
    let c = &d.certificate;
    if !(c.zoh_radius >= 0.0 && c.zoh_radius < super::certificate::ZOH_RADIUS_MAX) {
        return Err(ParamError::invalid(
            "certificate.zoh_radius",
            c.zoh_radius,
            "the sampled-data inner loop's spectral radius must lie in [0, 1)",
        ));
    }
    if !(c.gamma_dalpha_scale > 0.0 && c.gamma_dalpha_scale <= 1.0) {
        return Err(ParamError::invalid(
            "certificate.gamma_dalpha_scale",
            c.gamma_dalpha_scale,
            "must lie in (0, 1]",
        ));
    }
    let t = &c.tightening;
    for (f, x) in [
        ("certificate.position_tightening", c.position_tightening),
        ("certificate.thrust_tightening", c.thrust_tightening),
        ("certificate.robust_thrust", c.robust_thrust),
        ("certificate.alpha_tightening", c.alpha_tightening),
        (
            "certificate.tightening",
            t.thrust
                .min(t.torque)
                .min(t.alpha)
                .min(t.position)
                .min(t.terminal),
        ),
    ] {
        if !(x.is_finite() && x >= 0.0) {
            return Err(ParamError::invalid(f, x, "must be finite and >= 0"));
        }
    }
    for (f, x) in [
        ("gamma_tau", d.gamma_tau),
        ("gamma_tau_level", d.gamma_tau_level),
        ("phi_in_gamma_tau", d.phi_in_gamma_tau),
    ] {
        if x.is_nan() || x < 0.0 {
            return Err(ParamError::invalid(f, x, "must be >= 0 (may be +inf)"));
        }
    }
    positive("cw_pinv_cw", d.cw_pinv_cw)?;
    positive("gamma_t", d.gamma_t)?;
    for (f, p) in [("p_w", &d.p_w), ("p_t", &d.p_t)] {
        let spd = p.iter().all(|x| x.is_finite())
            && p[(0, 1)] == p[(1, 0)]
            && p[(0, 0)] > 0.0
            && p.determinant() > 0.0;
        if !spd {
            return Err(ParamError::invalid(
                f,
                format!("{p:?}"),
                "must be symmetric positive definite (eq. 42, 47)",
            ));
        }
    }
    let pw_inv_00 = d.p_w[(1, 1)] / d.p_w.determinant();
    if (d.cw_pinv_cw - pw_inv_00).abs() > 1e-9 * pw_inv_00 {
        return Err(ParamError::invalid(
            "cw_pinv_cw",
            d.cw_pinv_cw,
            "must be (P_W^-1)_11 (eq. 48)",
        ));
    }
    let err = (d.params.vehicle.j * d.j_inv - Matrix3::identity())
        .abs()
        .max();
    if err.is_nan() || err >= 1e-9 {
        return Err(ParamError::invalid("j_inv", err, "J j_inv must be I"));
    }
    Ok(())
}

/// The words of [`DesignData::rotors`] for `r`.
fn rotor_words(r: Option<&crate::rotors::RotorsSpec>) -> [f64; ROTOR_WORDS] {
    let mut a = [0.0; ROTOR_WORDS];
    if let Some(r) = r {
        a[..11].copy_from_slice(&[
            1.0, r.arm_m, r.k_f, r.k_m, r.w_min, r.w_max, r.tau_m, r.k_d, r.c_d[0], r.c_d[1],
            r.c_d[2],
        ]);
        if let Some(spin) = r.spin {
            for (k, s) in spin.iter().enumerate() {
                a[11 + k] = f64::from(*s);
            }
        }
        a[15] = match r.priority {
            crate::rotors::MixerPriority::YawLast => 0.0,
            crate::rotors::MixerPriority::Clip => 1.0,
        };
    }
    a
}

/// The rotors [`rotor_words`] wrote; words no spec has are an error naming them.
fn rotors_of(a: &[f64; ROTOR_WORDS]) -> Result<Option<crate::rotors::RotorsSpec>, ParamError> {
    match a[0] {
        0.0 if a.iter().all(|&x| x == 0.0) => return Ok(None),
        1.0 => {}
        _ => {
            return Err(ParamError::invalid(
                "rotors",
                a[0],
                "the present flag must be 0 (and every rotor word 0) or 1",
            ))
        }
    }
    let spin = match &a[11..15] {
        [0.0, 0.0, 0.0, 0.0] => None,
        s if s.iter().all(|&x| x == 1.0 || x == -1.0) => {
            Some([s[0] as i32, s[1] as i32, s[2] as i32, s[3] as i32])
        }
        _ => {
            return Err(ParamError::invalid(
                "rotors.spin",
                format!("{:?}", &a[11..15]),
                "each spin sense must be +1 or -1 (or all 0 for the default)",
            ))
        }
    };
    let priority = match a[15] {
        0.0 => crate::rotors::MixerPriority::YawLast,
        1.0 => crate::rotors::MixerPriority::Clip,
        x => {
            return Err(ParamError::invalid(
                "rotors.priority",
                x,
                "must be 0 (yaw_last) or 1 (clip)",
            ))
        }
    };
    Ok(Some(crate::rotors::RotorsSpec {
        arm_m: a[1],
        k_f: a[2],
        k_m: a[3],
        w_min: a[4],
        w_max: a[5],
        tau_m: a[6],
        k_d: a[7],
        c_d: [a[8], a[9], a[10]],
        spin,
        priority,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_list_covers_the_whole_struct() {
        let mut n = 0;
        DesignData::zeroed().for_each_field(|_, xs, _| n += xs.len());
        assert_eq!(n, F64_WORDS);
        assert_eq!(PAYLOAD_LEN, 8 + 8 * F64_WORDS, "padding in DesignData");
    }
}
