//! The Monte-Carlo campaign: on a small campaign of random scenarios meeting Theorem 2
//! the ERG on the ideal plant has no thrust, wall, sphere or attitude violation, the
//! generated scenarios are what they claim (admissible, switching references), and the
//! per-case lines are deterministic whatever the thread count.

use uav_erg_harness::campaign::{self, admissible, generate, CampaignOptions, WEDGE_MIN_COS};
use uav_erg_harness::plant::PlantKind;

fn opts(cases: u64, threads: usize, seed: u64) -> CampaignOptions {
    CampaignOptions {
        cases,
        plant: PlantKind::Ideal,
        seed,
        threads,
        out: std::env::temp_dir().join("uav-erg-campaign-test"),
        progress: false,
    }
}

#[test]
fn fifty_cases_have_no_safety_violation() {
    let (lines, agg) = campaign::run(&opts(50, 0, 7)).expect("campaign runs");
    assert_eq!(lines.len(), 50);
    assert_eq!(agg.cases, 50);
    let v = agg.violations;
    assert_eq!(
        (v.thrust, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0),
        "{agg:#?}"
    );
    for l in &lines {
        assert!(
            l.first_contact_s.is_none(),
            "case {} touched: {l:?}",
            l.case
        );
        assert!(l.thrust_ratio <= 1.0 && l.attitude_ratio <= 1.0, "{l:?}");
        if let Some(d) = l.min_wall_distance_m {
            assert!(d > 0.0, "{l:?}");
        }
        if let Some(d) = l.min_obstacle_distance_m {
            assert!(d > 0.0, "{l:?}");
        }
    }
    // the generator really produces obstacles and switching references
    assert!(agg.walls_total > 0 && agg.spheres_total > 0, "{agg:#?}");
    assert!(lines.iter().any(|l| l.references > 1));
    // most cases settle on r* within the settle time (not all: a reference deep
    // behind an obstacle can take longer)
    assert!(agg.reached >= 40, "{agg:#?}");
}

#[test]
fn lines_are_deterministic_and_independent_of_threads() {
    let (a, _) = campaign::run(&opts(12, 1, 3)).unwrap();
    let (b, agg) = campaign::run(&opts(12, 2, 3)).unwrap();
    assert_eq!(agg.threads, 2);
    assert_eq!(a, b);
    // a case does not depend on the campaign's size
    let (c, _) = campaign::run(&opts(4, 2, 3)).unwrap();
    assert_eq!(&a[..4], &c[..]);
    // another seed gives other cases
    let (d, _) = campaign::run(&opts(4, 2, 4)).unwrap();
    assert_ne!(&a[..4], &d[..]);
}

#[test]
fn generated_scenarios_meet_the_assumptions() {
    for case in 0..40 {
        let (s, d, attempts) = generate(11, case).unwrap();
        assert!(attempts >= 1);
        assert!(admissible(&s).is_some());
        // Theorem 2 as the design checks it: every condition the design reports
        // about non-overlapping influence regions holds
        for c in d.conditions.iter().filter(|c| c.name.contains("Theorem 2")) {
            assert!(c.holds, "case {case}: {c:?}");
        }
        for (i, a) in d.params.walls.iter().enumerate() {
            for b in d.params.walls.iter().skip(i + 1) {
                assert!(a.c.dot(&b.c) >= WEDGE_MIN_COS);
            }
        }
        // references are piecewise constant, switching in time, ending with the settle
        let r = &s.references;
        assert!(r.windows(2).all(|w| w[1].t > w[0].t));
        assert!((s.duration_s - r.last().unwrap().t - campaign::SETTLE_S).abs() < 1e-12);
        assert!(s.duration_s <= 40.0);
        // the start is clear of every obstacle
        let p0 = nalgebra::Vector3::from(s.initial.p);
        for w in &d.params.walls {
            assert!(w.distance(&p0) > 0.0);
        }
        for sp in &d.params.spheres {
            assert!(sp.distance(&p0) > 0.0);
        }
    }
}

#[test]
fn rerun_worst_picks_the_smallest_clearances_and_every_violating_case() {
    let (mut lines, _) = campaign::run(&opts(6, 1, 5)).unwrap();
    let mut by: Vec<(f64, u64)> = lines
        .iter()
        .map(|l| (campaign::clearance(l), l.case))
        .collect();
    by.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut want: Vec<u64> = by.iter().take(2).map(|c| c.1).collect();
    want.sort_unstable();
    assert_eq!(campaign::worst_cases(&lines, 2), want);
    assert!(campaign::worst_cases(&lines, 0).is_empty());
    assert_eq!(campaign::worst_cases(&lines, 100).len(), 6);
    // a violating case is recorded whatever its clearance
    let far = by.last().unwrap().1;
    let l = lines.iter_mut().find(|l| l.case == far).unwrap();
    l.violations.wall = 1;
    assert!(campaign::worst_cases(&lines, 0) == vec![far]);
}

/// `campaign --governor`: the Lyapunov ERG through `compare`'s timed flight flies the
/// campaign's own lines (the same draws, the same flight); the MPC and the CBF fly the
/// same cases (same geometry and start) and the aggregate carries each one's cost per
/// step, the QP governors' solves included; a plant other than the ideal one is refused.
#[test]
fn governor_campaigns_fly_the_same_cases_and_report_their_cost() {
    use uav_erg_harness::mpc::compare::{CompareConfig, GovernorKind};
    let cfg = CompareConfig::default();
    let o = opts(2, 2, 11);
    let (erg, _) = campaign::run(&o).unwrap();
    let (timed, agg) = campaign::run_governor(&o, GovernorKind::ErgLyapunov, &cfg).unwrap();
    assert_eq!(erg, timed);
    let c = agg.governor.as_ref().expect("the governor's cost");
    assert_eq!(c.name, "erg-lyapunov");
    assert!(
        c.step_us_median > 0.0 && c.solve_us_median.is_none(),
        "{c:?}"
    );
    for kind in [GovernorKind::Mpc, GovernorKind::Cbf] {
        let (lines, agg) = campaign::run_governor(&o, kind, &cfg).unwrap();
        for (a, b) in erg.iter().zip(&lines) {
            assert_eq!(
                (a.case, a.seed, a.walls, a.spheres, a.start, a.r_star),
                (b.case, b.seed, b.walls, b.spheres, b.start, b.r_star)
            );
        }
        let c = agg.governor.expect("the governor's cost");
        assert_eq!(c.name, kind.name());
        let solve = c.solve_us_median.expect("a QP governor solves");
        assert!(solve >= c.step_us_median, "{kind:?}: {c:?}");
    }
    // the quadrotor too (issue 32: the evidence on the vehicle), the rapier body not
    let mut quad = opts(1, 1, 11);
    quad.plant = PlantKind::Quadrotor;
    let (lines, agg) = campaign::run_governor(&quad, GovernorKind::Mpc, &cfg).expect("flies");
    assert_eq!((lines.len(), agg.plant), (1, "quadrotor"));
    let mut rapier = quad;
    rapier.plant = PlantKind::Rapier;
    let e = campaign::run_governor(&rapier, GovernorKind::Mpc, &cfg).unwrap_err();
    assert!(e.to_string().contains("ideal plant"), "{e}");
}
