//! What the rotors can produce, against the constraint set the ERG enforces (issue 32,
//! row `rotor_capacity`): T in [0, T_max] and |tau| <= tau_max (eq. 4a, 4b).
//!
//! The allocation is linear: rotor i's force for (T, tau) is f_i = a_i0 T + a_i . tau,
//! with (a_i0, a_i) row i of A^-1 ([`crate::allocation::Allocator`]). Over the torque
//! ball |tau| <= tau_max the largest and least f_i at thrust T are a_i0 T +- tau_max |a_i|
//! (Cauchy-Schwarz, attained at tau = +-tau_max a_i / |a_i|), so every (T, tau) of the
//! ball is producible, f_i in [f_min, f_max] for every i, exactly when
//!
//!   T_floor = max_i (f_min + tau_max |a_i|) / a_i0  <=  T  <=  min_i (f_max - tau_max |a_i|) / a_i0 = T_cap.
//!
//! The whole ball, yaw included: with the priority `yaw_last` (PX4's sequential
//! desaturation) (T, tau_x, tau_y) would be produced whenever it alone is producible and
//! the yaw given away, but the attitude constraint binds the whole error angle alpha~,
//! yaw included (eq. 19, 34), and a yaw the rotors give away grows it: the falsifier
//! found exactly that (rotors of 25 N at w_max, an 8 % attitude violation on the
//! quadrotor, 25 Dec) while the cap used the roll and pitch columns only. So the cap
//! uses |a_i| over all three torque columns; the roll/pitch bound is reported beside it.
//!
//! The design flies T_max_effective = min(T_max, T_cap) (`Design::new`: a tightening
//! like the others, in the certificate as `rotor_thrust`); T_cap <= m g is refused. The
//! lower end is not a constraint the ERG enforces: it is compared with the least thrust
//! the certificate's flights command (a sampled bound).

use super::RotorsSpec;
use crate::error::ParamError;
#[cfg(not(feature = "std"))]
use crate::nostd::*;

/// The rotors' thrust range at which the torque ball is producible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capacity {
    /// T_cap \[N\]: the largest thrust at which every torque of the ball |tau| <= tau_max
    /// is producible.
    pub t_cap: f64,
    /// T_floor \[N\]: the least such thrust.
    pub t_floor: f64,
    /// The same two for the roll and pitch torques only (yaw zero), for the report: what
    /// a mixer that gives yaw away first could keep exact.
    pub t_cap_roll_pitch: f64,
    pub t_floor_roll_pitch: f64,
    /// 4 k_f w_max^2 and 4 k_f w_min^2 \[N\].
    pub thrust_max: f64,
    pub thrust_min: f64,
}

/// The capacity of `spec`'s healthy rotors for the torque limit `tau_max` (module docs).
pub fn capacity(spec: &RotorsSpec, tau_max: f64) -> Result<Capacity, ParamError> {
    let alloc = spec.allocator()?;
    let (mut cap, mut floor) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut cap_rp, mut floor_rp) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..4 {
        let a0 = alloc.a_inv[(i, 0)];
        let (a1, a2, a3) = (
            alloc.a_inv[(i, 1)],
            alloc.a_inv[(i, 2)],
            alloc.a_inv[(i, 3)],
        );
        if a0.is_nan() || a0 <= 0.0 {
            return Err(ParamError::invalid(
                "rotors",
                a0,
                "every rotor must carry a positive share of the thrust",
            ));
        }
        let rp = (a1 * a1 + a2 * a2).sqrt();
        let full = (a1 * a1 + a2 * a2 + a3 * a3).sqrt();
        cap = cap.min((alloc.f_max - tau_max * full) / a0);
        floor = floor.max((alloc.f_min + tau_max * full) / a0);
        cap_rp = cap_rp.min((alloc.f_max - tau_max * rp) / a0);
        floor_rp = floor_rp.max((alloc.f_min + tau_max * rp) / a0);
    }
    Ok(Capacity {
        t_cap: cap,
        t_floor: floor,
        t_cap_roll_pitch: cap_rp,
        t_floor_roll_pitch: floor_rp,
        thrust_max: 4.0 * alloc.f_max,
        thrust_min: 4.0 * alloc.f_min,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::MixerPriority;
    use crate::rng::SplitMix64;
    use nalgebra::Vector3;

    /// The bound is the allocation's own: at thrusts inside [t_floor, t_cap] every
    /// sampled torque of the ball is allocated exactly (either priority); just above
    /// t_cap the worst direction is not.
    #[test]
    fn every_torque_of_the_ball_is_producible_inside_the_range_and_not_beyond() {
        let mut rng = SplitMix64::new(7);
        for case in 0..200 {
            let spec = RotorsSpec {
                arm_m: rng.range(0.03, 0.5),
                k_f: rng.range(1e-8, 1e-4),
                k_m: rng.range(1e-10, 1e-6),
                w_min: rng.range(0.0, 200.0),
                w_max: rng.range(500.0, 3000.0),
                tau_m: 0.0,
                k_d: 0.0,
                c_d: [0.0; 3],
                spin: None,
                priority: if case % 2 == 0 {
                    MixerPriority::YawLast
                } else {
                    MixerPriority::Clip
                },
            };
            let a = spec.allocator().unwrap();
            let fmax = a.f_max;
            let tau_max = rng.range(0.01, 1.0) * fmax * spec.arm_m;
            let c = capacity(&spec, tau_max).unwrap();
            if c.t_cap <= c.t_floor {
                continue;
            }
            for _ in 0..50 {
                let t = rng.range(c.t_floor, c.t_cap);
                let tau = Vector3::from(rng.unit3()) * (tau_max * rng.uniform().sqrt());
                let out = a.allocate(t, &tau, &[1.0; 4]);
                let want = nalgebra::Vector4::new(t, tau.x, tau.y, tau.z);
                assert!(
                    (out.achieved - want).norm() <= 1e-9 * (t + tau_max / spec.arm_m),
                    "case {case}: T {t} tau {tau:?} achieved {:?}",
                    out.achieved
                );
            }
            // the worst torque direction for the binding rotor, at 1 % above t_cap
            let t = c.t_cap * 1.01 + 1e-9;
            let worst = (0..4)
                .map(|i| {
                    let v = Vector3::new(a.a_inv[(i, 1)], a.a_inv[(i, 2)], a.a_inv[(i, 3)]);
                    v.normalize() * tau_max
                })
                .any(|tau| {
                    let f = a.a_inv * nalgebra::Vector4::new(t, tau.x, tau.y, tau.z);
                    f.iter().any(|&fi| fi > fmax)
                });
            assert!(worst, "case {case}: nothing leaves the range above t_cap");
        }
    }

    #[test]
    fn the_paper_rotors_cap_t_max_at_the_closed_form() {
        let s = crate::scenario::Scenario::paper().rotors.unwrap();
        let c = capacity(&s, 0.2).unwrap();
        // roll and pitch: 4 f_max - sqrt(2) tau_max / (arm / sqrt 2) = 39.24 - 2 * 0.2 / 0.225
        assert!((c.t_cap_roll_pitch - (39.24 - 0.4 / 0.225)).abs() < 1e-9);
        // the whole ball: 4 (f_max - tau_max |a|), |a|^2 = 2 / (4 h)^2 + (k_f / (4 k_m))^2
        let h = 0.225 / 2f64.sqrt();
        let a = (2.0 / (4.0 * h).powi(2) + (s.k_f / (4.0 * s.k_m)).powi(2)).sqrt();
        assert!(
            (c.t_cap - 4.0 * (39.24 / 4.0 - 0.2 * a)).abs() < 1e-9,
            "{}",
            c.t_cap
        );
        assert!(c.t_cap < c.t_cap_roll_pitch);
    }
}
