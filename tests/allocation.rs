//! The health-aware allocation (`src/allocation.rs`, issue 20): rotor limits and no NaN
//! for any demand and health (two adjacent rotors at 10 % included), exact production of
//! a producible demand, and the priority (thrust and roll/pitch before yaw).

use nalgebra::{Vector3, Vector4};
use proptest::prelude::*;
use uav_erg::allocation::{Allocation, Allocator, ETA_OUT};
use uav_erg::rng::SplitMix64;
use uav_erg::rotors::MixerPriority;

/// The paper's rotors (scenarios/paper.toml), PX4 quad-X in FRD.
fn paper() -> Allocator {
    let h = 0.225 * std::f64::consts::FRAC_1_SQRT_2;
    let r = [[h, h], [-h, -h], [h, -h], [-h, h]];
    let k_f = 1.5328125e-5;
    Allocator::new(
        &r,
        &[1.0, 1.0, -1.0, -1.0],
        k_f,
        2.5e-7,
        k_f * 100.0 * 100.0,
        k_f * 800.0 * 800.0,
        MixerPriority::YawLast,
    )
    .unwrap()
}

/// Adjacent pairs on the X frame: front (1, 3), rear (2, 4), right (1, 4), left (2, 3).
const ADJACENT: [(usize, usize); 4] = [(0, 2), (1, 3), (0, 3), (1, 2)];

fn check_limits(al: &Allocator, a: &Allocation, eta: &[f64; 4]) {
    for i in 0..4 {
        assert!(
            a.f[i].is_finite() && (al.f_min..=al.f_max).contains(&a.f[i]),
            "rotor {} command {} outside [{}, {}] at eta {eta:?}",
            i + 1,
            a.f[i],
            al.f_min,
            al.f_max
        );
    }
    assert!(a.achieved.iter().all(|x| x.is_finite()));
    assert!(a.unallocated.iter().all(|x| x.is_finite()));
    assert!(a.f_demanded.iter().all(|x| !x.is_nan()));
}

/// The per-rotor force an error on each axis stands for (|error| times the largest
/// entry of that column of A^-1).
fn rotor_units(al: &Allocator, e: &Vector4<f64>) -> [f64; 4] {
    core::array::from_fn(|j| e[j].abs() * (0..4).fold(0.0f64, |m, i| m.max(al.a_inv[(i, j)].abs())))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4000))]

    /// The test: a near-singular allocation (two adjacent rotors at 10 %) gives no
    /// command beyond the rotor limits and no NaN.
    #[test]
    fn two_adjacent_rotors_at_10_percent_stay_within_the_rotor_limits(
        pair in 0usize..4,
        t in -50.0f64..100.0,
        tau in prop::array::uniform3(-5.0f64..5.0),
    ) {
        let al = paper();
        let mut eta = [1.0; 4];
        eta[ADJACENT[pair].0] = 0.1;
        eta[ADJACENT[pair].1] = 0.1;
        let a = al.allocate(t, &Vector3::from(tau), &eta);
        check_limits(&al, &a, &eta);
        // what the rotors deliver is in their degraded range
        for (e, f) in eta.iter().zip(&a.f) {
            let d = e * f;
            prop_assert!(d >= e * al.f_min - 1e-12 && d <= e * al.f_max + 1e-12);
        }
    }

    /// Any health in (0, 1] (rotors out below ETA_OUT included) and any demand.
    #[test]
    fn any_health_and_demand_stay_within_the_rotor_limits(
        eta in prop::array::uniform4(1e-9f64..=1.0),
        t in -1e3f64..1e3,
        tau in prop::array::uniform3(-1e2f64..1e2),
    ) {
        let al = paper();
        let a = al.allocate(t, &Vector3::from(tau), &eta);
        check_limits(&al, &a, &eta);
        for (i, e) in eta.iter().enumerate() {
            prop_assert_eq!(a.out[i], *e < ETA_OUT);
            if a.out[i] {
                prop_assert_eq!(a.f[i], al.f_min);
            }
        }
    }

    /// A demand the rotors can produce at their health is produced (to rounding), and the
    /// commands are the ones that produce it.
    #[test]
    fn a_producible_demand_is_produced_exactly(
        f in prop::array::uniform4(0.0f64..1.0),
        eta in prop::array::uniform4(ETA_OUT..=1.0),
        healthy in any::<bool>(),
    ) {
        let al = paper();
        let eta = if healthy { [1.0; 4] } else { eta };
        let f = f.map(|s| al.f_min + s * (al.f_max - al.f_min));
        let u = al.wrench(&f, &eta);
        let a = al.allocate(u[0], &Vector3::new(u[1], u[2], u[3]), &eta);
        let err = rotor_units(&al, &(a.achieved - u));
        prop_assert!(err.iter().all(|&e| e < 1e-12), "{err:?}");
        for i in 0..4 {
            prop_assert!((a.f[i] - f[i]).abs() < 1e-11 / eta[i], "{:?} vs {f:?}", a.f);
        }
    }

    /// Degraded rotors: whenever some yaw makes (T, roll, pitch) producible, they are
    /// produced exactly and yaw is the producible value nearest its demand (the yaw
    /// error is then the only error, so it is not smaller than the others).
    #[test]
    fn degraded_rotors_give_up_yaw_first(
        eta in prop::array::uniform4(0.3f64..=1.0),
        t in 0.0f64..45.0,
        tau in prop::array::uniform3(-1.0f64..1.0),
    ) {
        let al = paper();
        prop_assume!(eta.iter().any(|&e| e < 1.0));
        let a = al.allocate(t, &Vector3::from(tau), &eta);
        check_limits(&al, &a, &eta);
        // the yaw interval of (T, roll, pitch), computed on a fine grid of yaw values
        let u = Vector4::new(t, tau[0], tau[1], tau[2]);
        let producible = |yaw: f64| {
            let d = al.a_inv * Vector4::new(u[0], u[1], u[2], yaw);
            (0..4).all(|i| d[i] >= eta[i] * al.f_min - 1e-12 && d[i] <= eta[i] * al.f_max + 1e-12)
        };
        let grid: Vec<f64> = (-2000..=2000).map(|k| k as f64 * 1e-3).filter(|&y| producible(y)).collect();
        if let (Some(lo), Some(hi)) = (grid.first(), grid.last()) {
            let e = rotor_units(&al, &a.unallocated);
            prop_assert!(e[0] < 1e-9 && e[1] < 1e-9 && e[2] < 1e-9, "{e:?}");
            prop_assert!(e[0].max(e[1]).max(e[2]) <= e[3] + 1e-9);
            // yaw nearest its demand: within a grid step of the clamped demand
            let best = tau[2].clamp(*lo, *hi);
            prop_assert!((a.achieved[3] - best).abs() <= 1e-3 + 1e-9, "yaw {} vs {best}", a.achieved[3]);
        }
    }
}

/// Healthy rotors keep PX4's order: where (T, roll, pitch) at zero yaw is producible,
/// the roll and pitch errors are not larger than yaw's (PX4's final clip after the yaw
/// headroom can cost a little roll/pitch) and thrust gives way only by about the yaw
/// headroom (15 % of the range above f_max).
#[test]
fn healthy_rotors_keep_roll_and_pitch_before_yaw() {
    let al = paper();
    let mut rng = SplitMix64::new(20);
    let (mut saturated, mut yaw_cut, mut exact) = (0, 0, 0);
    for _ in 0..100_000 {
        let t = rng.range(0.0, 45.0);
        let tau = Vector3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let d = al.a_inv * Vector4::new(t, tau.x, tau.y, 0.0);
        if !(0..4).all(|i| (al.f_min..=al.f_max).contains(&d[i])) {
            continue;
        }
        let a = al.allocate(t, &tau, &[1.0; 4]);
        saturated += usize::from(a.saturated);
        let e = rotor_units(&al, &a.unallocated);
        assert!(e[1].max(e[2]) <= e[3] + 1e-9, "{e:?}");
        assert!(e[0] <= 0.15 * (al.f_max - al.f_min) + 1e-9, "{e:?}");
        yaw_cut += usize::from(e[3] > 1e-9);
        exact += usize::from(e[1] < 1e-9 && e[2] < 1e-9);
    }
    println!(
        "{saturated} saturated demands with (T, roll, pitch) producible: yaw reduced in {yaw_cut}, roll/pitch exact in {exact}"
    );
    assert!(saturated > 1000 && yaw_cut > 1000);
    assert!(exact as f64 > 0.95 * saturated as f64);
}

/// One rotor out (below ETA_OUT): the three others hold (T, roll, pitch) where they can,
/// yaw is the refused axis, no gain blows up.
#[test]
fn a_rotor_out_refuses_yaw_and_keeps_thrust_and_attitude() {
    let al = paper();
    let eta = [0.01, 1.0, 1.0, 1.0];
    // producible by rotors 2, 3, 4: d3 = 6, d2 = 0.31, d4 = 5.69 N
    let tau = Vector3::new(0.1, 0.0, 0.05);
    let a = al.allocate(12.0, &tau, &eta);
    assert!(a.out[0] && a.saturated);
    assert_eq!(a.f[0], al.f_min);
    let e = rotor_units(&al, &a.unallocated);
    assert!(
        e[0] < 1e-9 && e[1] < 1e-9 && e[2] < 1e-9,
        "{:?}",
        a.unallocated
    );
    assert!(e[3] > 1e-3, "yaw given up: {:?}", a.achieved);
    // the same at 10 % (not out): rotor 1's gain 1/eta stays bounded by the limits
    let b = al.allocate(12.0, &tau, &[0.1, 1.0, 1.0, 1.0]);
    check_limits(&al, &b, &[0.1, 1.0, 1.0, 1.0]);
    let eb = rotor_units(&al, &b.unallocated);
    assert!(
        eb[0] < 1e-9 && eb[1] < 1e-9 && eb[2] < 1e-9,
        "{:?}",
        b.unallocated
    );
}

#[test]
fn non_finite_demands_and_health_give_finite_commands() {
    let al = paper();
    for t in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, 1e300] {
        for tz in [f64::NAN, f64::INFINITY, -1e300, 0.1] {
            for eta in [
                [1.0; 4],
                [f64::NAN, 1.0, 0.5, 1.0],
                [0.0, 0.0, 1.0, 1.0],
                [2.0, 1.0, -1.0, 0.1],
            ] {
                let a = al.allocate(t, &Vector3::new(0.1, f64::NAN, tz), &eta);
                check_limits(&al, &a, &eta);
            }
        }
    }
}

#[test]
fn the_paper_rotors_spec_builds_the_same_allocator() {
    // scenarios/paper.toml's [rotors] through RotorsSpec::allocator (the rotor table
    // QUAD_X) is this file's hand-written quad-X, bit for bit
    let spec = uav_erg::scenario::Scenario::paper().rotors.unwrap();
    assert_eq!(spec.allocator().unwrap(), paper());
    let bad = uav_erg::rotors::RotorsSpec { k_f: 0.0, ..spec };
    assert_eq!(bad.allocator().unwrap_err().field(), "rotors.k_f");
}

#[test]
fn the_health_estimator_state_round_trips_through_its_array() {
    use uav_erg::health::{HealthConfig, HealthEstimator};
    use uav_erg::model::State;
    use uav_erg::params::Vehicle;
    let (al, v) = (paper(), Vehicle::paper());
    let cfg = HealthConfig::default();
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let mut a = HealthEstimator::new(&v, &al, cfg, &x0);
    // before any command: no modelled rotor speed, nothing detected
    let fresh = HealthEstimator::from_array(&v, &al, cfg, &a.to_array());
    assert_eq!(fresh, a);
    // rotor 1 delivering 60 % of hover commands (attitude held level, the rates and
    // velocity integrated from the wrench it delivers): the estimate moves and the
    // fault is detected
    let hover = v.m * v.g / 4.0;
    let eta = [0.6, 1.0, 1.0, 1.0];
    let w = al.wrench(&[hover; 4], &eta);
    let tau = Vector3::new(w[1], w[2], w[3]);
    let j_inv = v.j.try_inverse().unwrap();
    let mut x = x0;
    for _ in 0..600 {
        x.omega += 1e-3 * j_inv * tau;
        x.v.z += 1e-3 * (v.g - w[0] / v.m);
        a.update(&x, &[hover; 4], 1e-3);
    }
    assert!(a.estimate()[0] < 0.9 && a.detected().iter().any(|d| d.is_some()));
    let b = HealthEstimator::from_array(&v, &al, cfg, &a.to_array());
    assert_eq!(b, a);
    let (mut a2, mut b2) = (a.clone(), b);
    a2.update(&x, &[hover; 4], 1e-3);
    b2.update(&x, &[hover; 4], 1e-3);
    assert_eq!(
        a2.to_array().map(f64::to_bits),
        b2.to_array().map(f64::to_bits)
    );
}
