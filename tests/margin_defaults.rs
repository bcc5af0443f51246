//! Defaults that suit the margin kind (issue 21 point 5): the kappas (and the
//! trajectory margins' horizon and terminal kappa) mean different things for the two
//! kinds, so each kind has its own defaults (`MarginKappas::LYAPUNOV`, `::TRAJECTORY`),
//! applied where a front end is given none: a scenario's `[erg]` with the keys omitted,
//! the FMU's kappa starts 0 (fmu/models/tests/tables.rs, fmu/tests/test_trajectory.py).
//! Given values always win. The governor's whole state round-trips through its words
//! (the FMU's serialized state).

use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference};
use uav_erg::model::{IdealPlant, Plant};
use uav_erg::params::{margins_from_code, Dsm, MarginKappas, StepRule, MARGIN_CODES};
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, saturate, BallGeometry, Summary};

/// `scenarios/paper.toml` with its kappas, horizon and terminal kappa removed and
/// `erg.dsm = dsm` (`step_rule` if given): the paper flown with only the margin kind set.
fn paper_with_only(dsm: &str, step_rule: Option<&str>) -> String {
    let text = include_str!("../scenarios/paper.toml");
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        if key.starts_with("kappa_") || key == "horizon_s" {
            continue;
        }
        out.push_str(line);
        out.push('\n');
        if line.trim() == "[erg]" {
            out.push_str(&format!("dsm = \"{dsm}\"\n"));
            if let Some(r) = step_rule {
                out.push_str(&format!("step_rule = \"{r}\"\n"));
            }
        }
    }
    out
}

fn flown(s: &Scenario) -> Summary {
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(s);
    fly(s, &d, &mut plant, &mut geo, true, "ideal", |_| {}).unwrap()
}

#[test]
fn omitted_kappas_take_the_kinds_defaults_and_given_ones_win() {
    for (dsm, want) in [
        ("lyapunov", MarginKappas::LYAPUNOV),
        ("trajectory", MarginKappas::TRAJECTORY),
    ] {
        let s = Scenario::from_toml(&paper_with_only(dsm, None)).unwrap();
        assert_eq!(s.erg.kappas(), want, "{dsm}");
    }
    // the Lyapunov kind's defaults are the tuning every scenario file writes out
    assert_eq!(Scenario::paper().erg.kappas(), MarginKappas::LYAPUNOV);
    // scenarios/paper_trajectory.toml gives no kappas: the trajectory defaults
    assert_eq!(
        Scenario::paper_trajectory().erg.kappas(),
        MarginKappas::TRAJECTORY
    );
    let given = paper_with_only("trajectory", None)
        .replace("[erg]\n", "[erg]\nkappa_w = 0.5\nkappa_terminal = 2.0\n");
    let k = Scenario::from_toml(&given).unwrap().erg.kappas();
    assert_eq!((k.kappa_w, k.kappa_terminal), (0.5, 2.0));
    assert_eq!(k.kappa_tau, MarginKappas::TRAJECTORY.kappa_tau);
    // an unknown key is still an error, with its name
    let e = Scenario::from_toml(&given.replace("kappa_w = 0.5", "kappa_q = 0.5")).unwrap_err();
    assert!(e.to_string().contains("kappa_q"), "{e}");
}

#[test]
fn margin_codes_are_one_table_and_a_bad_code_is_named() {
    for (code, dsm, rule) in MARGIN_CODES {
        assert_eq!(margins_from_code(code).unwrap(), (dsm, rule));
        assert_eq!(uav_erg::params::margins_code(dsm, rule), code);
    }
    assert_eq!(Dsm::from_code(1).unwrap(), Dsm::Trajectory);
    assert!(Dsm::from_code(2).is_err());
    let e = margins_from_code(3).unwrap_err().to_string();
    assert!(e.contains("dsm") && e.contains('3'), "{e}");
}

#[test]
fn only_the_margin_kind_set_reaches_the_paper_goal_no_later_than_the_lyapunov_margins() {
    let lyap = flown(&Scenario::from_toml(&paper_with_only("lyapunov", None)).unwrap());
    let traj = flown(&Scenario::from_toml(&paper_with_only("trajectory", None)).unwrap());
    let fast =
        flown(&Scenario::from_toml(&paper_with_only("trajectory", Some("verified_jump"))).unwrap());
    let t = |s: &Summary| s.time_to_goal_s.unwrap_or(f64::INFINITY);
    eprintln!(
        "time to goal: lyapunov {} s, trajectory {} s, verified jump {} s",
        t(&lyap),
        t(&traj),
        t(&fast)
    );
    for s in [&lyap, &traj, &fast] {
        assert!(s.reached, "{s:#?}");
        assert_eq!(s.violations, Default::default(), "{:?}", s.violations);
    }
    assert!(t(&traj) <= t(&lyap) && t(&fast) <= t(&traj));
}

#[test]
fn the_governor_state_round_trips_through_its_words_mid_flight() {
    // a verified-jump flight restored from words between two jumps flies the same samples
    let mut p = Scenario::paper_trajectory().params();
    p.erg.step_rule = StepRule::VerifiedJump;
    let d = Design::new(&p).unwrap();
    let s = Scenario::paper_trajectory();
    let r = Reference::new([0.0, 80.0, 0.0], std::f64::consts::PI);
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), 1e-3);
    let mut gov = Governor::new(&d, &plant.state(), None).unwrap();
    let advance = |gov: &mut Governor, plant: &mut IdealPlant, n: usize| {
        let mut w = Vec::new();
        for _ in 0..n {
            let out = gov.step(&d, &plant.state(), &r);
            w.push((out.w, out.theta, out.thrust, out.torque));
            let tau_max = d.params.limits.tau_max;
            plant.advance(
                &saturate(out.thrust, out.torque, d.params.limits.t_max, tau_max),
                1e-3,
            );
        }
        w
    };
    advance(&mut gov, &mut plant, 3003);
    let words = gov.to_words();
    let (mut plant2, mut gov2) = (plant.clone(), Governor::from_words(&words).unwrap());
    let a = advance(&mut gov, &mut plant, 2000);
    let b = advance(&mut gov2, &mut plant2, 2000);
    assert!((a[1999].0 - a[0].0).norm() > 1.0, "the reference moved");
    assert_eq!(a, b);
    // a word no state has is refused with its value
    let mut bad = words;
    bad[8] = 0.5; // the carrot flag
    let e = Governor::from_words(&bad).unwrap_err().to_string();
    assert!(e.contains("0.5"), "{e}");
}
