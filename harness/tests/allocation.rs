//! The harness mixer is the core's health-aware allocation (`uav_erg::allocation`) at
//! eta = 1: bit for bit the mixer it replaced (kept below as the reference), saturated
//! demands included, so every existing flight is unchanged.

use nalgebra::{Matrix4, Vector3};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg_harness::quad::mixer::Mixer;
use uav_erg_harness::quad::params::Rotors;

/// The mixer before issue 20 (commit 6408a03, harness/src/quad/mixer.rs), PX4's
/// sequential desaturation with a scalar range.
fn reference(a_inv: &Matrix4<f64>, lo: f64, hi: f64, u: [f64; 4]) -> [f64; 4] {
    fn gain(f: &[f64; 4], v: &[f64; 4], lo: f64, hi: f64) -> f64 {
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
    fn desaturate(f: &mut [f64; 4], v: &[f64; 4], lo: f64, hi: f64, reduce_only: bool) {
        let k = gain(f, v, lo, hi);
        if reduce_only && k > 0.0 {
            return;
        }
        for (fi, vi) in f.iter_mut().zip(v) {
            *fi += k * vi;
        }
        let k = 0.5 * gain(f, v, lo, hi);
        for (fi, vi) in f.iter_mut().zip(v) {
            *fi += k * vi;
        }
    }
    let cols = [0, 1, 2, 3].map(|a| [0, 1, 2, 3].map(|i| a_inv[(i, a)]));
    let mix = |axes: &[usize]| {
        let mut f = [0.0; 4];
        for (i, fi) in f.iter_mut().enumerate() {
            for &a in axes {
                *fi += cols[a][i] * u[a];
            }
        }
        f
    };
    let demanded = mix(&[0, 1, 2, 3]);
    let mut f = if demanded.iter().all(|&f| (lo..=hi).contains(&f)) {
        demanded
    } else {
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
    };
    for fi in &mut f {
        *fi = fi.clamp(lo, hi);
    }
    f
}

#[test]
fn the_mixer_is_bit_identical_to_the_one_it_replaced() {
    let spec = Scenario::paper().rotors.unwrap();
    let rotors = Rotors::from_spec(&spec).unwrap();
    let mixer = Mixer::new(&rotors).unwrap();
    let mut rng = SplitMix64::new(20);
    let mut saturated = 0;
    let n = 200_000;
    for k in 0..n {
        // thrust over [0, 1.2 T_max], torques up to 2 N m (far beyond the rotors)
        let scale = if k % 2 == 0 { 0.2 } else { 2.0 };
        let t = rng.range(0.0, 1.2 * 4.0 * mixer.f_max);
        let tau = Vector3::new(
            rng.range(-scale, scale),
            rng.range(-scale, scale),
            rng.range(-0.2 * scale, 0.2 * scale),
        );
        let a = mixer.allocate(t, &tau);
        let b = mixer.allocate_with_health(t, &tau, &[1.0; 4]);
        let r = reference(
            &mixer.a_inv,
            mixer.f_min,
            mixer.f_max,
            [t, tau.x, tau.y, tau.z],
        );
        assert_eq!(
            a.f.map(f64::to_bits),
            r.map(f64::to_bits),
            "demand {t} {tau:?}"
        );
        assert_eq!(a, b);
        assert_eq!(a.achieved, mixer.wrench(&r));
        saturated += usize::from(a.saturated);
    }
    println!("{n} demands, {saturated} saturated: bit-identical");
    assert!(saturated > n / 4);
}
