//! The CBF-QP safety filter (`uav_erg_harness::cbf`): its QP's output satisfies every
//! barrier condition and cone it was given, it leaves the nominal alone far from every
//! constraint, it keeps the walls behind the goal on the ideal plant, and `compare`
//! refuses an unknown governor name with a typed one-line error.

use nalgebra::Vector3;
use std::path::{Path, PathBuf};
use uav_erg::design::Design;
use uav_erg::model::{IdealPlant, State};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::Scenario;
use uav_erg::sim::BallGeometry;
use uav_erg_harness::cbf::{fly_cbf, CbfConfig, CbfFilter, INFEASIBLE_SLACK};
use uav_erg_harness::mpc::compare::{GovernorKind, Governors, ACCEPTED_GOVERNORS};
use uav_erg_harness::HarnessError;

fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(format!("{name}.toml"))
}

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(&scenario_path(name)).expect("scenario file parses")
}

fn vec3(rng: &mut SplitMix64, lo: f64, hi: f64) -> Vector3<f64> {
    Vector3::new(rng.range(lo, hi), rng.range(lo, hi), rng.range(lo, hi))
}

/// 2 000 random states (position anywhere around the obstacles, admissible or not,
/// speeds up to 15 m/s, nominal accelerations up to 40 m/s^2 per axis) on the two
/// scenarios with walls and spheres: every solve succeeds, and its acceleration meets
/// every barrier row it was given (exactly where the hard problem is feasible, within
/// the reported slack where it is not), the thrust cone m |g e3 - a| <= T_max and the
/// tilt cone.
#[test]
fn qp_output_satisfies_every_barrier_it_was_given() {
    let mut rng = SplitMix64::new(21);
    let (mut active, mut relaxed, mut n) = (0, 0, 0);
    for name in ["walls_and_spheres", "paper"] {
        let s = scenario(name);
        let design = Design::new(&s.params()).unwrap();
        let p = &design.params;
        let cfg = CbfConfig::for_design(&design);
        let tan = cfg.tilt_max.tan();
        let x0 = s.initial_state();
        let mut f = CbfFilter::new(&design, &x0, cfg).unwrap();
        for _ in 0..1000 {
            let mut x = State::at_rest(vec3(&mut rng, -10.0, 70.0), 0.0);
            x.p.z = rng.range(-5.0, 5.0);
            x.v = vec3(&mut rng, -15.0, 15.0);
            let a_nom = vec3(&mut rng, -40.0, 40.0);
            let (a, slack, solved) = f.filter(&x, &a_nom).unwrap();
            assert!(solved, "{name}: solve failed at {x:?}");
            n += 1;
            let tol = 1e-6 * (1.0 + a_nom.norm());
            for row in f.rows() {
                let r = row.residual(&a);
                if slack <= INFEASIBLE_SLACK {
                    assert!(r >= -tol, "{name}: barrier {row:?} residual {r} at {x:?}");
                } else {
                    assert!(r >= -slack - tol, "{name}: {r} below slack {slack}");
                }
                active += usize::from(r.abs() < 1e-4);
            }
            relaxed += usize::from(slack > INFEASIBLE_SLACK);
            let u = p.vehicle.g * Vector3::z() - a;
            assert!(
                p.vehicle.m * u.norm() <= p.limits.t_max * (1.0 + 1e-9),
                "thrust {u}"
            );
            assert!(u.xy().norm() <= tan * u.z + 1e-7, "tilt {u}");
        }
    }
    // the sampled states exercise the barriers: many solutions lie on a barrier, and
    // the hard problem is feasible for most of them
    assert!(active > 100, "only {active} active barrier rows");
    assert!(relaxed < n / 2, "{relaxed} of {n} relaxed");
}

/// Far from every wall and sphere (more than 10 m away, slow), a nominal acceleration
/// inside the thrust and tilt cones passes unchanged.
#[test]
fn far_from_every_constraint_the_filter_returns_a_nom() {
    let s = scenario("walls_and_spheres");
    let design = Design::new(&s.params()).unwrap();
    let p = &design.params;
    let cfg = CbfConfig::for_design(&design);
    let mut f = CbfFilter::new(&design, &s.initial_state(), cfg).unwrap();
    let mut rng = SplitMix64::new(7);
    let mut checked = 0;
    while checked < 300 {
        let mut x = State::at_rest(vec3(&mut rng, -40.0, 100.0), 0.0);
        x.p.y = rng.range(-4.0, 4.0);
        x.v = vec3(&mut rng, -1.0, 1.0);
        let far = p.walls.iter().all(|w| w.distance(&x.p) > 10.0)
            && p.spheres.iter().all(|sp| sp.distance(&x.p) > 10.0);
        if !far {
            continue;
        }
        let a_nom = vec3(&mut rng, -3.0, 3.0); // tilt <= atan(4.3/6.8) < 35 deg
        let (a, slack, solved) = f.filter(&x, &a_nom).unwrap();
        assert!(solved && slack <= INFEASIBLE_SLACK);
        assert!((a - a_nom).norm() < 1e-6, "{a} vs {a_nom} at {x:?}");
        checked += 1;
    }
    assert_eq!(f.stats.interventions, 0);
}

/// The goal 20 m behind a wall (ideal plant): the filter keeps the vehicle's shape off
/// the wall (no wall or sphere violation, no contact), stops delta inside it at r* and
/// never falls back; the violations it does not prevent (torque, attitude) are counted.
#[test]
fn goal_behind_wall_flight_keeps_zero_wall_and_sphere_violations() {
    let s = scenario("goal_behind_wall");
    let design = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(
        &design.params.vehicle,
        s.initial_state(),
        s.sim.plant_step_s,
    );
    let mut geo = BallGeometry::for_scenario(&s);
    let cfg = CbfConfig::for_design(&design);
    let (sum, stats) = fly_cbf(&s, &design, cfg, &mut plant, &mut geo, "ideal", |_| {}).unwrap();
    assert_eq!(
        (sum.violations.wall, sum.violations.obstacle),
        (0, 0),
        "{sum:?}"
    );
    assert!(sum.first_contact_s.is_none());
    assert!(sum.min_wall_distance_m > 0.0, "{sum:?}");
    assert_eq!(sum.violations.thrust, 0);
    assert!(sum.reached, "{sum:?}");
    assert_eq!(stats.fallbacks, 0, "{stats:?}");
    assert_eq!(stats.solves, sum.samples);
    assert!(stats.interventions > 0);
}

#[test]
fn governor_names_parse_and_an_unknown_one_is_a_typed_error() {
    assert_eq!(
        Governors::parse("erg-lyapunov,erg-trajectory,mpc").unwrap(),
        Governors::default()
    );
    assert_eq!(
        Governors::parse(" cbf, mpc ,cbf").unwrap().0,
        vec![GovernorKind::Cbf, GovernorKind::Mpc]
    );
    for bad in ["erg-lyapunov,fast", "", "mpc,"] {
        match Governors::parse(bad) {
            Err(e @ HarnessError::UnknownGovernor { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains(ACCEPTED_GOVERNORS), "{msg}");
                assert!(!msg.contains('\n'), "{msg}");
            }
            other => panic!("{bad:?}: {other:?}"),
        }
    }
}

/// The binary: exit 2 and one line naming the value and the accepted names, before any
/// flight.
#[test]
fn compare_cli_rejects_an_unknown_governor_with_exit_2() {
    let out_dir = std::env::temp_dir().join("uav-erg-cbf-test-unknown-governor");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .arg("compare")
        .arg(scenario_path("paper"))
        .args(["--governors", "erg-lyapunov,erg-fastest", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("`erg-fastest`"), "{err}");
    assert!(
        err.contains("erg-lyapunov, erg-trajectory, erg-fast, mpc, cbf"),
        "{err}"
    );
    assert!(!out_dir.join("compare.md").exists());
}

/// A state that cannot stop before the wall (2 m from it at 30 m/s): the hard CBF-QP is
/// infeasible; the filter counts it, returns the least-violation acceleration (braking
/// as hard as the cones allow, inside them) and does not panic. A solver that stops
/// early (an iteration cap of 1) makes it hold the previous acceleration, counted.
#[test]
fn infeasible_and_failed_solves_are_counted_with_their_fallbacks() {
    let s = scenario("goal_behind_wall");
    let design = Design::new(&s.params()).unwrap();
    let p = &design.params;
    let cfg = CbfConfig::for_design(&design);
    let tan = cfg.tilt_max.tan();
    let mut f = CbfFilter::new(&design, &s.initial_state(), cfg).unwrap();
    let wall = p.walls[0];
    let c = wall.c / wall.c.norm();
    // on the admissible side, 2 m + delta from the inflated wall, flying into it
    let mut x = State::at_rest(Vector3::zeros(), 0.0);
    x.p = -c * (wall.d / wall.c.norm() - p.erg.delta - 2.0);
    x.v = -30.0 * c;
    let a_nom = Vector3::new(0.0, 0.0, 0.0);
    let (a, slack, solved) = f.filter(&x, &a_nom).unwrap();
    assert!(solved && slack > INFEASIBLE_SLACK, "slack {slack}");
    assert_eq!((f.stats.infeasible, f.stats.fallbacks), (1, 0));
    let u = p.vehicle.g * Vector3::z() - a;
    assert!(p.vehicle.m * u.norm() <= p.limits.t_max * (1.0 + 1e-9));
    assert!(u.xy().norm() <= tan * u.z + 1e-7);
    // braking away from the wall at (nearly) the tilt cone's limit
    assert!(c.dot(&a) > 0.95 * tan * p.vehicle.g, "{a}");

    let mut capped = CbfFilter::new(
        &design,
        &s.initial_state(),
        CbfConfig {
            max_iter: 1,
            ..CbfConfig::for_design(&design)
        },
    )
    .unwrap();
    let (a, _, solved) = capped.filter(&x, &Vector3::new(1.0, 2.0, 0.5)).unwrap();
    assert!(!solved);
    assert_eq!(a, Vector3::zeros(), "hover before any solved sample");
    assert_eq!(capped.stats.fallbacks, 1);
}

/// The attitude loop is the core's: the cascade's thrust is m |g e3 - a| and its thrust
/// axis b3_C is (g e3 - a)/|g e3 - a| for the filtered a (through w_eq).
#[test]
fn the_core_cascade_flies_the_filtered_acceleration() {
    let s = scenario("paper");
    let design = Design::new(&s.params()).unwrap();
    let p = &design.params;
    let mut f =
        CbfFilter::new(&design, &s.initial_state(), CbfConfig::for_design(&design)).unwrap();
    let mut rng = SplitMix64::new(3);
    for _ in 0..200 {
        let mut x = State::at_rest(vec3(&mut rng, -5.0, 12.0), rng.range(-3.0, 3.0));
        x.v = vec3(&mut rng, -3.0, 3.0);
        let step = f
            .step(&x, &uav_erg::erg::Reference::new([0.0, 80.0, 0.0], 1.0))
            .unwrap();
        let u = p.vehicle.m * (p.vehicle.g * Vector3::z() - step.a);
        assert!((step.out.thrust - u.norm()).abs() < 1e-9 * u.norm());
        let b3 = step.out.cascade.q_c * Vector3::z();
        assert!((b3 - u / u.norm()).norm() < 1e-9, "{b3} vs {u}");
        assert_eq!(step.out.w, step.w_eq);
    }
}
