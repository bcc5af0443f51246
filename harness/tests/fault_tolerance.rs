//! The fault-tolerant controller (issue 20, `harness/src/fault_tolerant.rs`) on the
//! quadrotor plant: with every option off its path is the old flight bit for bit; a
//! silent rotor fault is detected and handled (no wall or sphere crossed); a reported one
//! is handled at once; the limits at a health level; the adaptive limits in `summary.json`;
//! the guarantee table with integral action.
//!
//! `cargo test --release -p uav-erg-harness --test fault_tolerance -- --nocapture` prints
//! the measured figures.

use std::path::{Path, PathBuf};
use uav_erg::design::certificate::Status;
use uav_erg::design::Design;
use uav_erg::disturbance::FaultSpec;
use uav_erg::fault_tolerance::{FaultToleranceSpec, IntegralSpec};
use uav_erg::scenario::Scenario;
use uav_erg::sim::BallGeometry;
use uav_erg_harness::disturbance;
use uav_erg_harness::fault_tolerant::{
    controller_allocator, crossover_and_margin_pid, fly_tolerant, level_limits,
};
use uav_erg_harness::flight::{fly_scenario, FlyOptions};
use uav_erg_harness::plant::{AnyPlant, PlantKind};
use uav_erg_harness::quad::analysis::crossover_and_margin;
use uav_erg_harness::robustness::{run_case, Class, RobustnessFile};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn class_file() -> RobustnessFile {
    RobustnessFile::from_file(&root().join("scenarios/robustness.toml")).unwrap()
}

/// The class of that name and its index in the file (which seeds its cases).
fn class_named<'a>(f: &'a RobustnessFile, name: &str) -> (usize, &'a Class) {
    f.classes
        .iter()
        .enumerate()
        .find(|(_, c)| c.name == name)
        .unwrap_or_else(|| panic!("no class {name:?}"))
}

/// The paper flight, `duration_s` long, rotor 1 at 70 % from t = 2 s.
fn faulty_paper(duration_s: f64) -> Scenario {
    let mut s = Scenario::paper();
    s.duration_s = duration_s;
    s.faults = vec![FaultSpec::step(1, 0.7, 2.0)];
    s
}

#[test]
fn every_option_off_is_the_disturbed_flight_bit_for_bit() {
    let s = faulty_paper(4.0);
    let design = Design::new(&s.params()).unwrap();
    let fly = |tolerant: bool| {
        let plant = AnyPlant::new(PlantKind::Quadrotor, &s).unwrap();
        let mut geo = BallGeometry::for_scenario(&s);
        let mut samples = Vec::new();
        let rec = |x: &uav_erg::sim::Sample| samples.push(format!("{x:?}"));
        let sum = if tolerant {
            fly_tolerant(&s, &design, plant, &mut geo, None, "quadrotor", rec)
                .unwrap()
                .0
        } else {
            disturbance::fly_disturbed(&s, &design, plant, &mut geo, true, "quadrotor", rec)
                .unwrap()
                .0
        };
        (sum, samples)
    };
    let (a, sa) = fly(false);
    let (b, sb) = fly(true);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
}

#[test]
fn a_silent_fault_is_detected_and_handled_a_reported_one_at_once() {
    let f = class_file();
    for (name, max_delay) in [
        ("rotor 1 at 70 %, fault-tolerant", 0.2),
        ("rotor 1 at 70 % reported, fault-tolerant", 0.002),
        ("all together, fault-tolerant", 0.2),
    ] {
        let (i, c) = class_named(&f, name);
        for case in 0..2 {
            let r = run_case(&f, c, i, 1, case, PlantKind::Quadrotor)
                .unwrap()
                .without;
            println!("{name}, case {case}: {r:?}");
            assert_eq!(
                r.violations.wall + r.violations.obstacle,
                0,
                "{name} {case}"
            );
            assert!(!r.false_detection, "{name} {case}");
            let d = r.detection_delay_s.expect("detected");
            assert!((0.0..max_delay).contains(&d), "{name} {case}: {d}");
        }
    }
    // the nominal class: nothing detected
    let (i, c) = class_named(&f, "nominal, fault-tolerant");
    let r = run_case(&f, c, i, 1, 0, PlantKind::Quadrotor)
        .unwrap()
        .without;
    assert_eq!((r.detection_delay_s, r.false_detection), (None, false));
    assert!(r.reached);
}

/// "all together, fault-tolerant" cases 1, 3 and 7 of seed 1: after the silent fault the
/// yaw torque the vehicle needs (the faulty rotor spins faster, and its rotor drag in the
/// 8 m/s wind turns the vehicle: k_d dw |r| |v_air| ~ 0.08 N m) is at or beyond what the
/// degraded rotors can produce. Without the yaw limit the yaw error grew to 70 deg, the
/// attitude error passed Delta-alpha for 8 608 / 23 098 / 14 604 samples and the ERG held w
/// for the rest of the flight; with it the attitude limit holds.
#[test]
fn a_yaw_torque_out_of_reach_limits_the_yaw_reference_and_keeps_the_attitude_limit() {
    let f = class_file();
    let (i, c) = class_named(&f, "all together, fault-tolerant");
    for case in [1, 3, 7] {
        let r = run_case(&f, c, i, 1, case, PlantKind::Quadrotor)
            .unwrap()
            .without;
        println!("case {case}: {r:?}");
        assert_eq!(r.violations.attitude, 0, "case {case}: {r:?}");
        assert_eq!(r.violations.wall + r.violations.obstacle, 0, "case {case}");
    }
}

#[test]
fn the_limits_at_a_health_level_follow_the_allocation() {
    let s = Scenario::paper();
    let p = s.params();
    let alloc = controller_allocator(&s).unwrap();
    let l1 = level_limits(&alloc, &p, 1.0);
    assert!((l1.t_max - p.limits.t_max).abs() < 1e-12);
    assert!((l1.tau_max - p.limits.tau_max).abs() < 1e-12);
    // T0 = 4 eta f_max; R = (eta f_max - m g / 4) / |a_tau| against the healthy rotors'
    // (m g / 4 - f_min) / |a_tau| (their room down is the smaller)
    let l7 = level_limits(&alloc, &p, 0.7);
    let (f_max, quarter) = (alloc.f_max, p.vehicle.m * p.vehicle.g / 4.0);
    assert!((l7.t_max - 0.7 * p.limits.t_max).abs() < 1e-9, "{l7:?}");
    let ratio = (0.7 * f_max - quarter) / (quarter - alloc.f_min);
    assert!(
        (l7.tau_max - ratio * p.limits.tau_max).abs() < 1e-9,
        "{l7:?}"
    );
    assert_eq!(
        level_limits(&alloc, &p, 0.5).tau_max,
        0.0,
        "nothing left at 50 %"
    );
    println!(
        "limits at 0.7: T_max {:.3} N, tau_max {:.4} N m",
        l7.t_max, l7.tau_max
    );
}

#[test]
fn adaptive_limits_shrink_once_the_fault_is_detected_and_summary_json_says_so() {
    let mut s = faulty_paper(6.0);
    s.fault_tolerance = FaultToleranceSpec {
        health_estimation: true,
        adaptive_limits: true,
        ..Default::default()
    };
    let opts = FlyOptions {
        plant: PlantKind::Quadrotor,
        erg: true,
        record: false,
        progress: false,
    };
    let flight = fly_scenario(&s, &opts).unwrap();
    let t = flight
        .rotors
        .as_ref()
        .and_then(|r| r.tolerance.clone())
        .unwrap();
    println!("{t:?}");
    let detected = t.fault_detected_s.expect("detected");
    assert!((2.0..2.5).contains(&detected), "{detected}");
    assert!(t.limits_in_force.len() >= 2, "{:?}", t.limits_in_force);
    let (t0, tm0, tau0) = t.limits_in_force[0];
    assert_eq!((t0, tm0, tau0), (0.0, 39.24, 0.2));
    for w in t.limits_in_force.windows(2) {
        assert!(
            w[1].0 >= detected && w[1].1 < w[0].1 && w[1].2 < w[0].2,
            "{w:?}"
        );
    }
    assert_eq!(
        flight.summary.violations.wall + flight.summary.violations.obstacle,
        0
    );
    let v = uav_erg_harness::record::summary_json(&flight, &s).unwrap();
    assert_eq!(v["fault_detected_s"].as_f64(), Some(detected));
    assert!(v["limits_in_force"].as_array().unwrap().len() >= 2);
}

#[test]
fn integral_action_takes_the_torque_and_attitude_rows_out_of_proved() {
    let mut s: Scenario = Scenario::paper();
    let d = Design::new(&s.params()).unwrap();
    let before = uav_erg_harness::coverage::scenario_guarantees(&s, &d);
    s.fault_tolerance.integral = Some(IntegralSpec {
        hi: 2.9,
        tau_max: 0.17,
    });
    let after = uav_erg_harness::coverage::scenario_guarantees(&s, &d);
    assert!(before
        .iter()
        .any(|g| g.constraint == "torque" && g.status != Status::NotCovered));
    for g in after
        .iter()
        .filter(|g| g.margin != "none" && (g.constraint == "torque" || g.constraint == "attitude"))
    {
        assert_eq!(g.status, Status::NotCovered, "{g:?}");
        assert!(g.basis.contains("integral"));
    }
    let row = after
        .iter()
        .find(|g| g.constraint == "attitude_integral")
        .unwrap();
    println!("{}", row.basis);
    // the integral's zero costs phase; hi -> 0 is the PD loop
    let (j, hp, hd, tau, delay) = (0.0082, 0.96, 0.12, 0.02, 0.0105);
    let (w0, pm0) = crossover_and_margin(j, hp, hd, tau, delay);
    let (w1, pm1) = crossover_and_margin_pid(j, hp, hd, 1e-12, tau, delay);
    assert!((w0 - w1).abs() < 1e-6 * w0 && (pm0 - pm1).abs() < 1e-6);
    let (_, pm2) = crossover_and_margin_pid(j, hp, hd, 2.9, tau, delay);
    println!("sensing gains, 20 ms motors, 10 ms delay: phase margin {pm0:.2} deg, with hi = 2.9 {pm2:.2} deg");
    assert!(pm2 < pm0 && pm2 > 45.0);
}

/// `scenarios/paper_rotor_fault.toml` through the command line: the silent fault is
/// detected, the limits in force shrink (summary.json's `limits_in_force`), `limits.png`
/// shows them, and the flight reaches the goal with no wall or sphere crossed.
#[test]
fn the_rotor_fault_scenario_flies_and_draws_the_limits_in_force() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("paper_rotor_fault");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .arg("fly")
        .arg(root().join("scenarios/paper_rotor_fault.toml"))
        .args(["--plant", "quadrotor", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
    let png = std::fs::metadata(out.join("limits.png")).unwrap().len();
    assert!(png > 10_000, "limits.png: {png} bytes");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    println!("{}", s["limits_in_force"]);
    let lim = s["limits_in_force"].as_array().unwrap();
    assert!(lim.len() >= 2, "{lim:?}");
    let t_max = |k: usize| lim[k][1].as_f64().unwrap();
    let detected = s["fault_detected_s"].as_f64().unwrap();
    assert!((5.0..5.3).contains(&detected), "detected at {detected}");
    assert!(t_max(lim.len() - 1) < t_max(0), "{lim:?}");
    assert_eq!(s["reached"], true, "{s}");
    let v = &s["violations"];
    assert_eq!(
        (v["wall"].as_u64(), v["obstacle"].as_u64()),
        (Some(0), Some(0))
    );
}

/// "all together, fault-tolerant", seed 1, cases 0-19: where the yaw torque towards phi is
/// out of the degraded rotors' reach the short way (the faulty rotor's drag in the wind
/// turns the vehicle back), theta stops coming closer to phi and the yaw turns the long
/// way round, where the drag helps. Against the same cases with the detour off
/// (`yaw_detour_s = 0`): some reach the goal (yaw at phi to the class's 3 deg) only with
/// it, none only without it, and the detours cross no wall or sphere.
#[test]
fn a_yaw_blocked_the_short_way_turns_the_long_way_round_and_reaches_phi() {
    let f = class_file();
    let (i, c) = class_named(&f, "all together, fault-tolerant");
    let mut off = c.clone();
    off.fault_tolerance.as_mut().unwrap().yaw_detour_s = Some(0.0);
    let (mut only_with, mut only_without, mut detours) = (Vec::new(), Vec::new(), 0);
    for case in 0..20 {
        let r = run_case(&f, c, i, 1, case, PlantKind::Quadrotor)
            .unwrap()
            .without;
        let r0 = run_case(&f, &off, i, 1, case, PlantKind::Quadrotor)
            .unwrap()
            .without;
        assert!(
            !r0.yaw_detour,
            "case {case}: a detour with yaw_detour_s = 0"
        );
        if r.yaw_detour {
            detours += 1;
            assert!(
                r.yaw_limited,
                "case {case}: a detour without the limit acting"
            );
            assert_eq!(r.violations.wall + r.violations.obstacle, 0, "case {case}");
        }
        match (r.reached, r0.reached) {
            (true, false) => only_with.push(case),
            (false, true) => only_without.push(case),
            _ => {}
        }
    }
    println!(
        "{detours} detours; reached only with them: {only_with:?}, only without: {only_without:?}"
    );
    assert!(
        !only_with.is_empty(),
        "the detour reached no goal the limit alone misses"
    );
    assert!(only_without.is_empty(), "the detour lost {only_without:?}");
}
