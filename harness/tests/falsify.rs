//! `uav-erg falsify` (SPEC section 15): the paper's design survives a short search, the
//! same search finds a counterexample once a certificate is weakened after the design,
//! and a bad space is a typed error (library and binary, exit code 2).

use std::path::PathBuf;
use std::process::Command;
use uav_erg::design::Design;
use uav_erg::scenario::Scenario;
use uav_erg_harness::experiments::falsify::{
    check_space, falsify, parse_space, write, FalsifyOptions, FalsifyReport,
};
use uav_erg_harness::plant::PlantKind;
use uav_erg_harness::HarnessError;

const BUDGET: usize = 24;

/// The paper's scenario, shortened (the approach to the wall and the sphere is within
/// the first 20 s).
fn paper() -> Scenario {
    let mut s = Scenario::paper();
    s.duration_s = 20.0;
    s
}

fn options() -> FalsifyOptions {
    FalsifyOptions {
        budget: BUDGET,
        seed: 1,
        plant: PlantKind::Ideal,
        space: None,
        progress: false,
        shards: 1,
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("uav-erg-falsify-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn check_report(r: &FalsifyReport) {
    assert_eq!(r.trials.len(), BUDGET);
    assert_eq!(
        r.refused_count,
        r.trials.iter().filter(|t| t.refused).count()
    );
    for (i, t) in r.trials.iter().enumerate() {
        assert_eq!(t.index, i);
        assert_eq!(t.refused, t.refusal.is_some());
        assert_eq!(t.refused, t.score.is_none());
        assert!(t.refused || !t.verdict.is_empty());
    }
}

#[test]
/// A short search at seed 1 (20 s flights) finds none; seed 3 at budget 200 does (README
/// "The falsifier"): this pins the search and the scoring, not the certificate.
fn the_paper_design_has_no_counterexample_in_a_short_seed_1_search() {
    let r = falsify(&paper(), &options(), &|_| {}).unwrap();
    check_report(&r);
    let dir = out_dir("paper");
    write(&dir, &r).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("falsify.json")).unwrap()).unwrap();
    assert_eq!(json["trials"].as_array().unwrap().len(), BUDGET);
    assert_eq!(json["budget"], BUDGET);
    assert_eq!(json["refused_count"], r.refused_count);
    assert!(dir.join("falsify.png").metadata().unwrap().len() > 1000);
    let flown = r.trials.iter().filter(|t| !t.refused).count();
    eprintln!("{}; flown {flown}, best score {:?}", r.line(), r.best_score);
    assert!(flown > 0, "every trial refused");
    let ce: Vec<_> = r.trials.iter().filter(|t| t.counterexample).collect();
    assert!(
        ce.is_empty(),
        "counterexample(s) on the paper design: {:?}",
        ce.iter()
            .map(|t| (
                &t.parameters,
                &t.counterexample_constraints,
                &t.deepest_violation
            ))
            .collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_weakened_sphere_certificate_is_falsified() {
    // The constraints the ERG enforces are the scenario's, inflated by the vehicle's
    // radius and tightened by the certificate. Hand it a sphere 2 m smaller than that
    // (more than the static margin delta = 1 m and the sampled tightening) and
    // Gamma_obs = dist^2 / cw_pinv_cw 20x larger, while the table still says `sampled`:
    // the path around the sphere on the way to (0, 80, 0) cuts into it.
    let weaken = |d: &mut Design| {
        d.cw_pinv_cw *= 0.05;
        for s in &mut d.params.spheres {
            s.radius -= 2.0;
        }
    };
    let r = falsify(&paper(), &options(), &weaken).unwrap();
    check_report(&r);
    eprintln!("{}", r.line());
    assert!(r.counterexamples_count > 0, "{}", r.line());
    let t = r.first_counterexample().unwrap();
    assert!(!t.counterexample_constraints.is_empty());
    let toml = uav_erg_harness::experiments::falsify::counterexample_toml(t).unwrap();
    assert!(toml.starts_with("# counterexample"));
    // the printed scenario reads back (the flight can be replayed with `uav-erg fly`)
    Scenario::from_toml(&toml).unwrap();
}

#[test]
fn a_bad_space_is_a_typed_error_naming_the_field() {
    let s = paper();
    let unknown = parse_space("[[param]]\nname = \"wall2_d\"\nlo = 0.0\nhi = 1.0\n").unwrap();
    let e = check_space(&s, &unknown).unwrap_err();
    assert!(matches!(e, HarnessError::Param(_)));
    assert!(
        e.to_string().contains("param[0].name") && e.to_string().contains("wall2_d"),
        "{e}"
    );
    let inverted = parse_space("[[param]]\nname = \"kp\"\nlo = 2.0\nhi = 1.0\n").unwrap();
    let e = falsify(
        &s,
        &FalsifyOptions {
            space: Some(inverted),
            ..options()
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("param[0] (kp)") && e.to_string().contains("lo must be <= hi"),
        "{e}"
    );
    assert!(parse_space("[[param]]\nname = \"kp\"\nlow = 1.0\nhi = 2.0\n").is_err());

    // the binary: exit code 2, one line naming the field
    let dir = out_dir("bad-space");
    std::fs::create_dir_all(&dir).unwrap();
    let space = dir.join("space.toml");
    std::fs::write(
        &space,
        "[[param]]\nname = \"no_such_knob\"\nlo = 0.0\nhi = 1.0\n",
    )
    .unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .arg("falsify")
        .arg(root.join("scenarios/paper.toml"))
        .args(["--budget", "4", "--no-progress", "--space"])
        .arg(&space)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("param[0].name") && err.contains("no_such_knob"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sharded: the searches run anywhere (here one by one, as Ray tasks would, through
/// falsify.json's text) and merged give the same report as `falsify` with `shards`,
/// but for wall-clock time; each search is the one-shard search of its own seed.
#[test]
fn sharded_searches_merge_to_the_same_report() {
    use uav_erg_harness::experiments::falsify::{falsify_shard, merge, shard_options};
    let s = Scenario::paper();
    let opts = FalsifyOptions {
        budget: 13,
        shards: 2,
        ..options()
    };
    let whole = falsify(&s, &opts, &|_| {}).unwrap();
    let parts: Vec<FalsifyReport> = [1, 0]
        .iter()
        .map(|&k| {
            let r = falsify_shard(&s, &opts, k, &|_| {}).unwrap();
            // as a Ray task returns it: falsify.json's text
            serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap()
        })
        .collect();
    let mut merged = merge(parts, &opts).unwrap();
    merged.wall_clock_s = whole.wall_clock_s;
    assert_eq!(merged, whole);
    assert_eq!((whole.trials.len(), whole.shards), (13, 2));
    assert_eq!(
        whole.trials.iter().filter(|t| t.shard == 0).count(),
        shard_options(&opts, 0).budget
    );
    assert!(whole.trials.iter().enumerate().all(|(i, t)| t.index == i));
    // a shard missing, or too many shards for the budget: refused with the rule
    let lone = falsify_shard(&s, &opts, 0, &|_| {}).unwrap();
    assert!(merge(vec![lone], &opts)
        .unwrap_err()
        .to_string()
        .contains("exactly once"));
    let e = falsify(&s, &FalsifyOptions { shards: 7, ..opts }, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("--shards"), "{e}");
}

// ---- issue 32, "Why 7": the space covers where the holes are ----

use uav_erg::design::outer::best_epsilon;
use uav_erg::params::{Dsm, MarginKappas, StepRule};
use uav_erg_harness::experiments::falsify::{
    admissible_dalpha_deg, candidate, default_plant, default_space, knob, margins_of_knob,
    ParamRange, DALPHA_CAP_MARGIN_DEG,
};

fn range(name: &str, lo: f64, hi: f64) -> ParamRange {
    ParamRange {
        name: name.into(),
        lo,
        hi,
    }
}

/// The paper's scenario without `[rotors]`, with a second (last) reference.
fn bare() -> Scenario {
    let mut s = paper();
    s.rotors = None;
    let mut last = s.references[0];
    last.t = 5.0;
    last.r = [1.0, 2.0, 3.0];
    last.phi_deg = 30.0;
    s.references.push(last);
    s
}

#[test]
fn every_new_knob_sets_what_it_names_at_both_ends() {
    fn rot(s: &Scenario) -> uav_erg::rotors::RotorsSpec {
        s.rotors.expect("[rotors] materialized")
    }
    type Get = fn(&Scenario) -> f64;
    let knobs: Vec<(&str, f64, f64, Get)> = vec![
        ("rotors_tau_m", 0.0, 0.05, |s| rot(s).tau_m),
        ("rotors_k_d", 0.0, 1e-3, |s| rot(s).k_d),
        ("rotors_c_d_x", 0.0, 0.03, |s| rot(s).c_d[0]),
        ("rotors_c_d_y", 0.0, 0.03, |s| rot(s).c_d[1]),
        ("rotors_c_d_z", 0.0, 0.06, |s| rot(s).c_d[2]),
        ("rotors_w_max", 640.0, 960.0, |s| rot(s).w_max),
        ("rotors_k_m", 1.75e-7, 3.25e-7, |s| rot(s).k_m),
        ("rotors_arm_m", 0.15, 0.3, |s| rot(s).arm_m),
        ("m", 1.4, 2.6, |s| s.vehicle.m),
        ("J_xx", 0.005, 0.011, |s| s.vehicle.j[0][0]),
        ("J_yy", 0.006, 0.012, |s| s.vehicle.j[1][1]),
        ("J_zz", 0.01, 0.02, |s| s.vehicle.j[2][2]),
        ("r_x", -9.0, 11.0, |s| s.references[1].r[0]),
        ("r_y", -8.0, 12.0, |s| s.references[1].r[1]),
        ("r_z", -7.0, 13.0, |s| s.references[1].r[2]),
        ("phi_deg", -150.0, 210.0, |s| s.references[1].phi_deg),
        ("ref1_x", -10.0, 10.0, |s| s.references[0].r[0]),
        ("ref1_y", 70.0, 90.0, |s| s.references[0].r[1]),
        ("ref1_z", -10.0, 10.0, |s| s.references[0].r[2]),
        ("ref1_phi_deg", 0.0, 360.0, |s| s.references[0].phi_deg),
        ("ref2_x", -9.0, 11.0, |s| s.references[1].r[0]),
        ("wall1_cx", 0.5, 0.9, |s| s.walls[0].c[0]),
        ("wall1_cy", 0.5, 0.9, |s| s.walls[0].c[1]),
        ("wall1_cz", -0.2, 0.2, |s| s.walls[0].c[2]),
        ("zeta", 4.0, 7.5, |s| s.erg.zeta),
        ("delta", 0.5, 2.0, |s| s.erg.delta),
        ("eta_w", 0.5, 2.0, |s| s.erg.eta_w),
        ("v0_x", -1.0, 1.0, |s| s.initial.v[0]),
        ("v0_y", -0.5, 1.5, |s| s.initial.v[1]),
        ("v0_z", -1.5, 0.5, |s| s.initial.v[2]),
        ("yaw0_deg", -180.0, 180.0, |s| s.initial.yaw_deg),
    ];
    let base = bare();
    for (name, lo, hi, get) in knobs {
        let space = [range(name, lo, hi)];
        check_space(&base, &space).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(knob(&base, name).is_some(), "{name}");
        for (u, want) in [(0.0, lo), (1.0, hi)] {
            let (s, values) = candidate(&base, &space, &[u]);
            assert_eq!(get(&s), want, "{name} at u = {u}");
            assert_eq!(values[name], want, "{name} at u = {u}");
            if name.starts_with("rotors_") {
                // materialized: the paper's rotors with the knob set
                let mut declared = base.clone();
                declared.rotors = Scenario::paper().rotors;
                assert_eq!(
                    s.rotors,
                    candidate(&declared, &space, &[u]).0.rotors,
                    "{name}"
                );
            } else {
                assert_eq!(s.rotors, None, "{name} materialized [rotors]");
            }
            let j = s.vehicle.j;
            assert!(
                (0..3).all(|a| (0..3).all(|b| j[a][b] == j[b][a])),
                "{name}: J"
            );
        }
    }
    // the factor on all three drag components, applied after the components
    let cd = Scenario::paper().rotors.unwrap().c_d;
    let space = [range("rotors_c_d", 0.0, 2.0)];
    assert_eq!(knob(&base, "rotors_c_d"), Some(1.0));
    let (s0, _) = candidate(&base, &space, &[0.0]);
    assert_eq!(s0.rotors.unwrap().c_d, [0.0; 3]);
    let (s1, _) = candidate(&base, &space, &[1.0]);
    assert_eq!(s1.rotors.unwrap().c_d, cd.map(|c| 2.0 * c));
    let space = [
        range("rotors_c_d", 0.0, 2.0),
        range("rotors_c_d_x", 0.0, 0.1),
    ];
    let (s2, _) = candidate(&base, &space, &[1.0, 1.0]);
    assert_eq!(s2.rotors.unwrap().c_d, [0.2, 2.0 * cd[1], 2.0 * cd[2]]);
    // knobs the scenario does not have
    for name in [
        "ref3_x",
        "wall2_cx",
        "wall1_c",
        "rotors_spin",
        "rotors_c_d_w",
        "v0_w",
        "J_xy",
    ] {
        assert!(
            check_space(&base, &[range(name, 0.0, 1.0)]).is_err(),
            "{name}"
        );
        assert_eq!(knob(&base, name), None, "{name}");
    }
    assert!(check_space(&base, &[range("rotors_nope", 0.0, 1.0)]).is_err());
}

#[test]
fn the_margins_code_knob_maps_to_the_three_margin_kinds() {
    use Dsm::{Lyapunov, Trajectory};
    use StepRule::{Field, VerifiedJump};
    for (v, want) in [
        (-0.5, (Lyapunov, Field)),
        (0.0, (Lyapunov, Field)),
        (0.999, (Lyapunov, Field)),
        (1.0, (Trajectory, Field)),
        (1.7, (Trajectory, Field)),
        (2.0, (Trajectory, VerifiedJump)),
        (3.0, (Trajectory, VerifiedJump)),
        (7.0, (Trajectory, VerifiedJump)),
    ] {
        assert_eq!(margins_of_knob(v), want, "{v}");
    }
    let base = paper();
    assert_eq!(knob(&base, "margins_code"), Some(0.0));
    assert_eq!(
        knob(&Scenario::paper_trajectory(), "margins_code"),
        Some(1.0)
    );
    let space = [
        range("margins_code", 0.0, 3.0),
        range("kappa_w", 0.25, 0.75),
    ];
    let at = |u: [f64; 2]| candidate(&base, &space, &u).0;
    for (u, dsm, rule) in [
        (0.0, Lyapunov, Field),
        (0.5, Trajectory, Field),
        (1.0, Trajectory, VerifiedJump),
    ] {
        let s = at([u, 1.0]);
        assert_eq!((s.erg.dsm, s.erg.step_rule), (dsm, rule), "u = {u}");
        // the kappas keep their multiple of the kind's default (1.5x kappa_w, 1x the rest)
        let k = dsm.default_kappas();
        assert_eq!(s.erg.kappa_w, 1.5 * k.kappa_w, "u = {u}");
        assert_eq!(s.erg.kappa_tau, k.kappa_tau, "u = {u}");
        assert_eq!(s.erg.horizon_s, k.horizon_s, "u = {u}");
        // each kind designs (the verified jump needs the trajectory margins)
        Design::new(&s.params()).unwrap_or_else(|e| panic!("u = {u}: {e}"));
    }
    assert_eq!(MarginKappas::TRAJECTORY.kappa_w, at([0.5, 0.5]).erg.kappa_w);
    // the trajectory margins with the observer: a refused trial, not a panic
    let mut obs = paper();
    obs.erg.observer_bandwidth = 5.0;
    let (s, _) = candidate(&obs, &space[..1], &[0.5]);
    assert!(Design::new(&s.params()).is_err());
}

#[test]
fn the_default_space_of_paper_toml_searches_rotors_vehicle_goal_and_margins() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let s = Scenario::from_file(&root.join("scenarios/paper.toml")).unwrap();
    let space = default_space(&s, default_plant(&s));
    check_space(&s, &space).unwrap();
    let get = |n: &str| {
        space
            .iter()
            .find(|p| p.name == n)
            .unwrap_or_else(|| panic!("{n} not in the default space"))
    };
    for n in [
        // the existing ones
        "kp",
        "kd",
        "hp",
        "hd",
        "T_max",
        "tau_max",
        "dalpha_deg",
        "erg_step",
        "kappa_w",
        "kappa_theta",
        "kappa_tau",
        "kappa_T",
        "kappa_wall",
        "kappa_obs",
        "p0_x",
        "p0_y",
        "p0_z",
        "wall1_d",
        "sphere1_x",
        "sphere1_y",
        "sphere1_z",
        "sphere1_R",
        // the new ones
        "margins_code",
        "horizon_s",
        "kappa_terminal",
        "rotors_tau_m",
        "rotors_k_d",
        "rotors_c_d",
        "rotors_w_max",
        "rotors_k_m",
        "rotors_arm_m",
        "m",
        "J_xx",
        "J_yy",
        "J_zz",
        "r_x",
        "r_y",
        "r_z",
        "phi_deg",
        "wall1_cx",
        "wall1_cy",
        "wall1_cz",
        "zeta",
        "delta",
        "eta_w",
        "v0_x",
        "v0_y",
        "v0_z",
        "yaw0_deg",
    ] {
        get(n);
    }
    // Delta-alpha up to the design's admissible maximum (51.67 deg for the paper's gains)
    let max = best_epsilon(s.gains.kp, s.gains.kd).1.to_degrees();
    assert!((max - 51.67).abs() < 0.01, "{max}");
    assert_eq!(admissible_dalpha_deg(&s), max);
    let da = get("dalpha_deg");
    assert_eq!((da.lo, da.hi), (5.0, max - DALPHA_CAP_MARGIN_DEG));
    // the ranges chosen
    let r = s.rotors.unwrap();
    let tau = get("rotors_tau_m");
    assert_eq!((tau.lo, tau.hi), (0.0, 4.0 * r.tau_m));
    let w = get("rotors_w_max");
    assert_eq!((w.lo, w.hi), (0.8 * r.w_max, 1.2 * r.w_max));
    let (goal, phi) = (get("r_y"), get("phi_deg"));
    assert_eq!((goal.lo, goal.hi, phi.lo, phi.hi), (70.0, 90.0, 0.0, 360.0));
    // delta < zeta over the whole box
    assert!(get("delta").hi < get("zeta").lo);
    // the scenario itself lies in the box
    for p in &space {
        let b = knob(&s, &p.name).unwrap();
        assert!(
            p.lo <= b && b <= p.hi,
            "{}: {b} not in [{}, {}]",
            p.name,
            p.lo,
            p.hi
        );
    }
    // no rotors on the ideal plant of a scenario without [rotors]; the quadrotor's
    // (the paper's, materialized) otherwise
    let mut bare = s.clone();
    bare.rotors = None;
    assert!(!default_space(&bare, PlantKind::Ideal)
        .iter()
        .any(|p| p.name.starts_with("rotors_")));
    let quad = default_space(&bare, PlantKind::Quadrotor);
    assert!(quad.iter().any(|p| p.name == "rotors_tau_m"));
    check_space(&bare, &quad).unwrap();
    // with the robust margin the trajectory margins are not searched (both refuse it)
    let mut robust = s.clone();
    robust.erg.disturbance_accel_max = 0.5;
    assert!(!default_space(&robust, PlantKind::Ideal)
        .iter()
        .any(|p| p.name == "margins_code" || p.name == "horizon_s"));
}

#[test]
fn the_default_plant_is_the_one_the_scenario_declares() {
    let with = paper();
    assert!(with.rotors.is_some());
    assert_eq!(default_plant(&with), PlantKind::Quadrotor);
    let mut without = paper();
    without.rotors = None;
    assert_eq!(default_plant(&without), PlantKind::Ideal);

    // the binary: --plant omitted flies the declared plant, given it wins
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let text = std::fs::read_to_string(root.join("scenarios/paper.toml"))
        .unwrap()
        .replace("duration_s = 60.0", "duration_s = 0.5");
    let bare = &text[..text.find("\n[rotors]").unwrap()];
    let dir = out_dir("default-plant");
    std::fs::create_dir_all(&dir).unwrap();
    for (name, toml, plant, want) in [
        ("rotors", text.as_str(), None, "quadrotor"),
        ("bare", bare, None, "ideal"),
        ("given", text.as_str(), Some("ideal"), "ideal"),
    ] {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, toml).unwrap();
        let out_d = dir.join(name);
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_uav-erg"));
        cmd.arg("falsify")
            .arg(&path)
            .args(["--budget", "2", "--no-progress", "--out"])
            .arg(&out_d);
        if let Some(p) = plant {
            cmd.args(["--plant", p]);
        }
        let out = cmd.output().unwrap();
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_d.join("falsify.json")).unwrap())
                .unwrap();
        assert_eq!(json["plant"], want, "{name}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
