//! Control allocation: (T, tau) = A f with f the four rotor thrusts (SPEC section 12),
//! and the mixer f = A^-1 (T, tau) with a priority for demands the rotors cannot meet.
//!
//! A's columns are rotor i's contribution: thrust 1, torque r_i x (-e3) (the thrust acts
//! along -b3 at r_i: tau_x = -y_i f_i, tau_y = x_i f_i) and the reaction s_i k_m/k_f
//! about b3 (RotorPy's `f_to_TM`, PX4's `computeEffectivenessMatrix`, in FRD).
//!
//! Priority [`MixerPriority::YawLast`] is PX4's `ControlAllocationSequentialDesaturation`
//! with air-mode off, in rotor thrust (N) instead of normalized thrust:
//! 1. thrust + roll/pitch mixed; if a rotor leaves [f_min, f_max], slide along the
//!    thrust column, downwards only (thrust is never raised to unsaturate);
//! 2. then slide along the roll column, then the pitch column (attitude reduced only if
//!    thrust could not make room, e.g. at low thrust);
//! 3. yaw added, and slid back along the yaw column, with 15 % headroom above f_max
//!    (PX4's "allow some yaw response at maximum thrust");
//! 4. thrust reduced again if that headroom was used; finally each rotor clipped.
//!
//! Each slide is PX4's `desaturateActuators`: the gain k_min + k_max that brings the
//! worst rotors to their limits, then half the remaining gain once more. When no rotor
//! leaves its range every gain is 0 and f = A^-1 (T, tau) exactly.

use super::params::Rotors;
use crate::error::HarnessError;
use nalgebra::{Matrix4, Vector3, Vector4};
use uav_erg::rotors::MixerPriority;
use uav_erg::ParamError;

/// The allocation matrix, its inverse and the thrust limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// (T, tau_x, tau_y, tau_z) = a f.
    pub a: Matrix4<f64>,
    pub a_inv: Matrix4<f64>,
    pub f_min: f64,
    pub f_max: f64,
    pub priority: MixerPriority,
}

/// One allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Rotor thrusts after the priority and clipping, in [f_min, f_max] \[N\].
    pub f: [f64; 4],
    /// A^-1 (T, tau): what the demand needs, before any limit \[N\].
    pub f_demanded: [f64; 4],
    /// A f: the wrench the rotors produce (T, tau_x, tau_y, tau_z).
    pub achieved: Vector4<f64>,
    /// Some rotor of `f_demanded` is outside [f_min, f_max].
    pub saturated: bool,
}

impl Mixer {
    pub fn new(rotors: &Rotors) -> Result<Mixer, HarnessError> {
        let ratio = rotors.k_m / rotors.k_f;
        let a = Matrix4::from_fn(|row, i| match row {
            0 => 1.0,
            1 => -rotors.r[i].y,
            2 => rotors.r[i].x,
            _ => rotors.spin[i] * ratio,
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
        let a_inv = inverse.ok_or_else(|| {
            HarnessError::Param(ParamError::Invalid {
                field: "rotors.spin".into(),
                value: format!("{:?}", rotors.spin),
                rule:
                    "the allocation matrix must be invertible (diagonal rotors spin the same way)",
            })
        })?;
        Ok(Mixer {
            a,
            a_inv,
            f_min: rotors.f_min(),
            f_max: rotors.f_max(),
            priority: rotors.priority,
        })
    }

    /// Column `axis` of A^-1 (0 thrust, 1 roll, 2 pitch, 3 yaw).
    fn column(&self, axis: usize) -> [f64; 4] {
        [0, 1, 2, 3].map(|i| self.a_inv[(i, axis)])
    }

    /// The wrench A f of rotor thrusts f.
    pub fn wrench(&self, f: &[f64; 4]) -> Vector4<f64> {
        self.a * Vector4::from(*f)
    }

    /// Rotor thrusts for the demanded thrust and torque.
    pub fn allocate(&self, thrust: f64, torque: &Vector3<f64>) -> Allocation {
        let u = [thrust, torque.x, torque.y, torque.z];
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
        let f_demanded = mix(&[0, 1, 2, 3]);
        let saturated = f_demanded
            .iter()
            .any(|&f| !(self.f_min..=self.f_max).contains(&f));
        let mut f = match (self.priority, saturated) {
            (_, false) => f_demanded,
            (MixerPriority::Clip, true) => f_demanded,
            (MixerPriority::YawLast, true) => {
                let (lo, hi) = (self.f_min, self.f_max);
                let mut f = mix(&[0, 1, 2]);
                desaturate(&mut f, &cols[0], lo, hi, true);
                desaturate(&mut f, &cols[1], lo, hi, false);
                desaturate(&mut f, &cols[2], lo, hi, false);
                for (fi, c) in f.iter_mut().zip(&cols[3]) {
                    *fi += c * u[3];
                }
                desaturate(&mut f, &cols[3], lo, hi + 0.15 * (hi - lo), false);
                desaturate(&mut f, &cols[0], lo, hi, true);
                f
            }
        };
        for fi in &mut f {
            *fi = fi.clamp(self.f_min, self.f_max);
        }
        Allocation {
            f,
            f_demanded,
            achieved: self.wrench(&f),
            saturated,
        }
    }
}

/// PX4's `computeDesaturationGain`: k_min + k_max over the rotors outside [lo, hi] of
/// the gains along `v` that bring each to its limit.
fn desaturation_gain(f: &[f64; 4], v: &[f64; 4], lo: f64, hi: f64) -> f64 {
    let (mut k_min, mut k_max) = (0.0f64, 0.0f64);
    for (fi, vi) in f.iter().zip(v) {
        if vi.abs() < 1e-12 * v.iter().fold(0.0f64, |m, x| m.max(x.abs())) {
            continue;
        }
        let k = if *fi < lo {
            (lo - fi) / vi
        } else if *fi > hi {
            (hi - fi) / vi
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
fn desaturate(f: &mut [f64; 4], v: &[f64; 4], lo: f64, hi: f64, reduce_only: bool) {
    let k = desaturation_gain(f, v, lo, hi);
    if reduce_only && k > 0.0 {
        return;
    }
    for (fi, vi) in f.iter_mut().zip(v) {
        *fi += k * vi;
    }
    let k = 0.5 * desaturation_gain(f, v, lo, hi);
    for (fi, vi) in f.iter_mut().zip(v) {
        *fi += k * vi;
    }
}
