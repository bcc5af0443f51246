//! Health-aware control allocation for the X quadrotor (SPEC sections 12, 16): the rotor
//! forces for a demanded thrust T and torque tau when rotor i delivers only the fraction
//! eta_i in (0, 1] of what it is commanded ([`crate::health`] estimates eta).
//!
//! Effectiveness (PX4's `ActuatorEffectiveness`, scaled by the health as PX4's control
//! allocator updates its matrix): (T, tau) = A diag(eta) f, with f the commanded rotor
//! forces in [f_min, f_max] and A's column i rotor i's contribution: thrust 1, torque
//! r_i x (-e3) (tau_x = -y_i, tau_y = x_i) and the reaction s_i k_m/k_f about b3.
//!
//! A is square and fixed (for the X frame its rows are orthogonal): the allocation works in
//! *delivered* forces d = diag(eta) f, d = A^-1 (T, tau), where the health only narrows
//! rotor i's range to [eta_i f_min, eta_i f_max]; the command is f_i = d_i / eta_i. The
//! inverse is never recomputed from the degraded matrix, so its gains cannot blow up
//! (PX4's near-singular pseudo-inverse after a motor failure gave ~2000x gains).
//! Conditioning check: the command's gain on rotor i is 1/eta_i; a rotor with
//! eta_i < [`ETA_OUT`] (gain > 20) is *out*: commanded f_min, its delivered force the
//! point eta_i f_min (PX4 zeroes a failed motor's column). Its column is then no longer
//! available, the allocation has rank 3 and the refused axis is yaw (the last in
//! priority): the yaw the three others leave is accepted, reported in
//! [`Allocation::unallocated`].
//!
//! Priority when the demand leaves the rotors' ranges ([`MixerPriority::YawLast`]):
//! - every rotor healthy (eta = 1): PX4's `ControlAllocationSequentialDesaturation` with
//!   air-mode off, in rotor thrust (N): (T, roll, pitch) mixed, slid along the thrust column
//!   (downwards only), then the roll, then the pitch column; yaw added and slid back with
//!   15 % headroom above f_max; thrust reduced again if that headroom was used; clipped.
//!   Each slide is PX4's `desaturateActuators`: the gain k_min + k_max that brings the
//!   worst rotors to their limits, then half the remaining gain once more.
//! - some rotor degraded: yaw is the slack first. With (T, roll, pitch) mixed at zero
//!   yaw, the shift s along the yaw column that keeps every rotor in range is an interval
//!   (one per rotor, intersected); s = the demanded yaw clamped to it. When the interval is
//!   empty (no yaw makes (T, roll, pitch) producible), s is its midpoint (the least worst
//!   rotor violation), then thrust (down only), roll and pitch are slid as above, yaw is
//!   moved back towards its demand inside the new interval, thrust slid down once more,
//!   and every rotor clipped. So whenever (T, roll, pitch) is producible it is produced
//!   exactly and yaw is the producible value nearest its demand.
//!
//! Unsaturated demands give f = diag(eta)^-1 A^-1 (T, tau) exactly; with eta = 1 the result
//! is bit for bit that of the harness mixer before this module (which now calls it).
//! Output: f in [f_min, f_max], finite for any input (a NaN demand counts as 0, a NaN or
//! non-positive health as out).
//!
//! # Example
//! ```
//! use uav_erg::allocation::Allocator;
//! use uav_erg::rotors::MixerPriority;
//! let h = 0.225 * std::f64::consts::FRAC_1_SQRT_2;
//! let r = [[h, h], [-h, -h], [h, -h], [-h, h]]; // PX4 quad-X, FRD
//! let a = Allocator::new(&r, &[1.0, 1.0, -1.0, -1.0], 1.5e-5, 2.5e-7, 0.15, 9.81, MixerPriority::YawLast).unwrap();
//! let tau = nalgebra::Vector3::new(0.05, -0.02, 0.01);
//! let healthy = a.allocate(19.62, &tau, &[1.0; 4]);
//! let faulty = a.allocate(19.62, &tau, &[0.7, 1.0, 1.0, 1.0]);
//! assert!((faulty.f[0] - healthy.f[0] / 0.7).abs() < 1e-12); // rotor 1 asked for more
//! assert!((faulty.achieved - healthy.achieved).norm() < 1e-12); // the same wrench
//! ```

use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;
use nalgebra::{Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// How the mixer resolves a demand the rotors cannot produce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MixerPriority {
    /// PX4's sequential desaturation with air-mode off: thrust and roll/pitch first
    /// (thrust is only ever reduced to make room for roll/pitch), yaw last.
    #[default]
    YawLast,
    /// Each rotor's command clipped on its own (no priority; for comparison).
    Clip,
}

/// Below this health a rotor is out (the conditioning check: the command's gain 1/eta
/// on it is capped at 20).
pub const ETA_OUT: f64 = 0.05;

/// PX4's "allow some yaw response at maximum thrust": yaw may use this fraction of the
/// rotor range above f_max before thrust gives way (healthy rotors only).
pub const YAW_HEADROOM: f64 = 0.15;

/// The effectiveness matrix A (healthy rotors), its inverse, the rotor limits and the
/// priority.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocator {
    /// (T, tau_x, tau_y, tau_z) = a diag(eta) f.
    pub a: Matrix4<f64>,
    pub a_inv: Matrix4<f64>,
    /// Commanded rotor force limits k_f w_min^2, k_f w_max^2 \[N\].
    pub f_min: f64,
    pub f_max: f64,
    pub priority: MixerPriority,
}

/// One allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Commanded rotor forces after the priority and clipping, in [f_min, f_max] \[N\].
    pub f: [f64; 4],
    /// diag(eta)^-1 A^-1 (T, tau): the commands the demand needs, before any limit \[N\].
    pub f_demanded: [f64; 4],
    /// A diag(eta) f: the wrench the rotors produce (T, tau_x, tau_y, tau_z).
    pub achieved: Vector4<f64>,
    /// Some rotor of `f_demanded` is outside its range (the priority decided).
    pub saturated: bool,
    /// Demand minus achieved (PX4's `ControlAllocatorStatus` unallocated thrust/torque).
    pub unallocated: Vector4<f64>,
    /// Rotors taken out by the conditioning check (eta < [`ETA_OUT`]).
    pub out: [bool; 4],
}

impl Allocator {
    /// From the hub positions (x_i, y_i) (FRD body \[m\]), the spin senses s_i (+-1), the
    /// thrust and moment coefficients and the commanded force limits.
    pub fn new(
        r: &[[f64; 2]; 4],
        spin: &[f64; 4],
        k_f: f64,
        k_m: f64,
        f_min: f64,
        f_max: f64,
        priority: MixerPriority,
    ) -> Result<Allocator, ParamError> {
        let ratio = k_m / k_f;
        let a = Matrix4::from_fn(|row, i| match row {
            0 => 1.0,
            1 => -r[i][1],
            2 => r[i][0],
            _ => spin[i] * ratio,
        });
        // Rows of A mutually orthogonal (any symmetric X: A A^T diagonal, exactly in
        // floating point): A^-1 = A^T (A A^T)^-1 entry by entry, so the rotors of a
        // symmetric frame get bit-identical shares (hover trim is exact).
        let aat = a * a.transpose();
        let diagonal = (0..4).all(|i| (0..4).all(|k| i == k || aat[(i, k)] == 0.0));
        let inverse = if diagonal && (0..4).all(|i| aat[(i, i)] > 0.0) {
            Some(Matrix4::from_fn(|i, row| a[(row, i)] / aat[(row, row)]))
        } else {
            a.try_inverse()
        };
        let a_inv = inverse.ok_or_else(|| ParamError::Invalid {
            field: "rotors.spin".into(),
            value: format!("{spin:?}"),
            rule: "the allocation matrix must be invertible (diagonal rotors spin the same way)",
        })?;
        Ok(Allocator {
            a,
            a_inv,
            f_min,
            f_max,
            priority,
        })
    }

    /// The wrench A diag(eta) f of commanded forces f at health eta.
    pub fn wrench(&self, f: &[f64; 4], eta: &[f64; 4]) -> Vector4<f64> {
        self.a * Vector4::from(core::array::from_fn::<f64, 4, _>(|i| eta[i] * f[i]))
    }

    /// Rotor commands for the demanded thrust and torque at health eta (1 = healthy).
    pub fn allocate(&self, thrust: f64, torque: &Vector3<f64>, eta: &[f64; 4]) -> Allocation {
        let clean = |x: f64| {
            if x.is_nan() {
                0.0
            } else {
                x.clamp(-1e12, 1e12)
            }
        };
        let u = [thrust, torque.x, torque.y, torque.z].map(clean);
        let out = eta.map(|e| e.is_nan() || e < ETA_OUT);
        let eta = core::array::from_fn::<f64, 4, _>(|i| {
            if out[i] {
                eta[i].max(0.0)
            } else {
                eta[i].min(1.0)
            }
        });
        let healthy = eta.iter().all(|&e| e == 1.0);
        // the delivered range of each rotor
        let lo = core::array::from_fn::<f64, 4, _>(|i| eta[i] * self.f_min);
        let hi =
            core::array::from_fn::<f64, 4, _>(|i| if out[i] { lo[i] } else { eta[i] * self.f_max });
        let cols = [0, 1, 2, 3].map(|a| self.column(a));
        let mix = |axes: &[usize]| {
            let mut f = [0.0; 4];
            for (i, fi) in f.iter_mut().enumerate() {
                for &a in axes {
                    *fi += cols[a][i] * u[a];
                }
            }
            f
        };
        let d_demanded = mix(&[0, 1, 2, 3]);
        let saturated = (0..4).any(|i| !(lo[i]..=hi[i]).contains(&d_demanded[i]));
        let mut d = match (self.priority, saturated) {
            (_, false) | (MixerPriority::Clip, true) => d_demanded,
            (MixerPriority::YawLast, true) if healthy => {
                let mut d = mix(&[0, 1, 2]);
                desaturate(&mut d, &cols[0], &lo, &hi, true);
                desaturate(&mut d, &cols[1], &lo, &hi, false);
                desaturate(&mut d, &cols[2], &lo, &hi, false);
                for (di, c) in d.iter_mut().zip(&cols[3]) {
                    *di += c * u[3];
                }
                let head = core::array::from_fn(|i| hi[i] + YAW_HEADROOM * (hi[i] - lo[i]));
                desaturate(&mut d, &cols[3], &lo, &head, false);
                desaturate(&mut d, &cols[0], &lo, &hi, true);
                d
            }
            (MixerPriority::YawLast, true) => {
                let mut d = mix(&[0, 1, 2]);
                let s = yaw_shift(&d, &cols[3], &lo, &hi, u[3]);
                slide(&mut d, &cols[3], s);
                desaturate(&mut d, &cols[0], &lo, &hi, true);
                desaturate(&mut d, &cols[1], &lo, &hi, false);
                desaturate(&mut d, &cols[2], &lo, &hi, false);
                let s2 = yaw_shift(&d, &cols[3], &lo, &hi, u[3] - s);
                slide(&mut d, &cols[3], s2);
                desaturate(&mut d, &cols[0], &lo, &hi, true);
                d
            }
        };
        for i in 0..4 {
            d[i] = d[i].clamp(lo[i], hi[i]);
        }
        let command = |i: usize, x: f64| {
            if out[i] {
                self.f_min
            } else {
                (x / eta[i]).clamp(self.f_min, self.f_max)
            }
        };
        let f = core::array::from_fn(|i| command(i, d[i]));
        let f_demanded = core::array::from_fn(|i| {
            if out[i] {
                self.f_min
            } else {
                d_demanded[i] / eta[i]
            }
        });
        let achieved = self.wrench(&f, &eta);
        Allocation {
            f,
            f_demanded,
            achieved,
            saturated,
            unallocated: Vector4::from(u) - achieved,
            out,
        }
    }

    /// Column `axis` of A^-1 (0 thrust, 1 roll, 2 pitch, 3 yaw).
    fn column(&self, axis: usize) -> [f64; 4] {
        [0, 1, 2, 3].map(|i| self.a_inv[(i, axis)])
    }
}

fn slide(d: &mut [f64; 4], v: &[f64; 4], k: f64) {
    for (di, vi) in d.iter_mut().zip(v) {
        *di += k * vi;
    }
}

/// Whether v_i is negligible against the largest |v| (that rotor is not moved by v).
fn negligible(vi: f64, v: &[f64; 4]) -> bool {
    vi.abs() < 1e-12 * v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// The shift s along the yaw column `v` nearest `target` that keeps every rotor of
/// d + s v in [lo, hi]; the midpoint of the bounds when no shift does.
fn yaw_shift(d: &[f64; 4], v: &[f64; 4], lo: &[f64; 4], hi: &[f64; 4], target: f64) -> f64 {
    let (mut s_lo, mut s_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..4 {
        if negligible(v[i], v) {
            continue;
        }
        let (a, b) = ((lo[i] - d[i]) / v[i], (hi[i] - d[i]) / v[i]);
        s_lo = s_lo.max(a.min(b));
        s_hi = s_hi.min(a.max(b));
    }
    if s_lo <= s_hi {
        target.clamp(s_lo, s_hi)
    } else {
        0.5 * (s_lo + s_hi)
    }
}

/// PX4's `computeDesaturationGain`: k_min + k_max over the rotors outside [lo, hi] of
/// the gains along `v` that bring each to its limit.
fn desaturation_gain(f: &[f64; 4], v: &[f64; 4], lo: &[f64; 4], hi: &[f64; 4]) -> f64 {
    let (mut k_min, mut k_max) = (0.0f64, 0.0f64);
    for i in 0..4 {
        let (fi, vi) = (f[i], v[i]);
        if negligible(vi, v) {
            continue;
        }
        let k = if fi < lo[i] {
            (lo[i] - fi) / vi
        } else if fi > hi[i] {
            (hi[i] - fi) / vi
        } else {
            continue;
        };
        k_min = k_min.min(k);
        k_max = k_max.max(k);
    }
    k_min + k_max
}

/// PX4's `desaturateActuators` along `v` (`reduce_only`: only a negative gain, e.g. less
/// thrust along the thrust column).
fn desaturate(f: &mut [f64; 4], v: &[f64; 4], lo: &[f64; 4], hi: &[f64; 4], reduce_only: bool) {
    let k = desaturation_gain(f, v, lo, hi);
    if reduce_only && k > 0.0 {
        return;
    }
    slide(f, v, k);
    let k = 0.5 * desaturation_gain(f, v, lo, hi);
    slide(f, v, k);
}
