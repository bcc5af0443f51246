//! Property tests (proptest): random starts, piecewise-constant random references
//! (switching every few seconds, also inside spheres and behind walls), random walls
//! and spheres meeting Theorem 2's assumptions. On the ideal plant: zero violations of
//! thrust, walls, spheres and attitude error, and convergence to the projected reference;
//! with the Lyapunov margins and with the trajectory margins (`erg.dsm = "trajectory"`).

use proptest::prelude::*;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::{ReferenceSpec, Scenario, SphereSpec, WallSpec};
use uav_erg::sim::{fly, r_star, BallGeometry};

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
    [v[0] / n, v[1] / n, v[2] / n]
}

#[derive(Debug, Clone)]
struct Case {
    start: [f64; 3],
    yaw_deg: f64,
    walls: Vec<([f64; 3], f64)>, // normal (raw), distance from start
    spheres: Vec<([f64; 3], f64, f64)>, // direction from start, gap, radius
    refs: Vec<(u8, [f64; 3], f64, f64)>, // kind (0 free, 1 in sphere, 2 behind wall), offset, yaw, hold
}

fn vec3(r: f64, rz: f64) -> impl Strategy<Value = [f64; 3]> {
    (-r..r, -r..r, -rz..rz).prop_map(|(x, y, z)| [x, y, z])
}

fn case() -> impl Strategy<Value = Case> {
    (
        vec3(10.0, 3.0),
        -180.0..180.0f64,
        prop::collection::vec((vec3(1.0, 0.3), 3.0..20.0f64), 0..3),
        prop::collection::vec((vec3(1.0, 0.3), 3.0..25.0f64, 1.0..6.0f64), 0..3),
        prop::collection::vec(
            (0u8..3, vec3(30.0, 5.0), -180.0..180.0f64, 2.0..6.0f64),
            1..4,
        ),
    )
        .prop_map(|(start, yaw_deg, walls, spheres, refs)| Case {
            start,
            yaw_deg,
            walls,
            spheres,
            refs,
        })
}

/// The trajectory margins with `scenarios/paper_trajectory.toml`'s tuning.
fn trajectory_tuning() -> uav_erg::params::ErgTuning {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    Scenario::from_file(&dir.join("paper_trajectory.toml"))
        .unwrap()
        .erg
}

fn scenario(c: &Case) -> Scenario {
    let mut s = Scenario::paper();
    s.name = "property".into();
    s.initial.p = c.start;
    s.initial.yaw_deg = c.yaw_deg;
    let p0 = nalgebra::Vector3::from(c.start);
    s.walls = c
        .walls
        .iter()
        .map(|(n, dist)| {
            let n = unit(*n);
            let cn = nalgebra::Vector3::from(n);
            WallSpec {
                c: n,
                d: dist - cn.dot(&p0),
            }
        })
        .collect();
    s.spheres = c
        .spheres
        .iter()
        .map(|(dir, gap, r)| {
            let d = nalgebra::Vector3::from(unit(*dir));
            let center = p0 + d * (r + gap);
            SphereSpec {
                center: center.into(),
                r: *r,
            }
        })
        .collect();
    let mut t = 0.0;
    s.references = c
        .refs
        .iter()
        .map(|(kind, off, yaw, hold)| {
            let free = p0 + nalgebra::Vector3::from(*off);
            let r = match (*kind, s.spheres.first(), s.walls.first()) {
                (1, Some(sp), _) => {
                    nalgebra::Vector3::from(sp.center)
                        + 0.5 * sp.r * nalgebra::Vector3::from(unit(*off))
                }
                (2, _, Some(w)) => {
                    let c = nalgebra::Vector3::from(w.c);
                    // 4 m behind the wall plane
                    free - (c.dot(&free) + w.d + 4.0) * c
                }
                _ => free,
            };
            let spec = ReferenceSpec {
                t,
                r: r.into(),
                phi_deg: *yaw,
            };
            t += hold;
            spec
        })
        .collect();
    // hold the last reference long enough to converge
    s.duration_s = t + 60.0;
    s
}

/// The property for one case with the given ERG tuning (`hold_s`: how long the last
/// reference is held).
fn check(
    c: &Case,
    erg: Option<uav_erg::params::ErgTuning>,
    hold_s: f64,
) -> Result<(), TestCaseError> {
    let mut s = scenario(c);
    s.duration_s += hold_s - 60.0;
    if let Some(t) = erg {
        // keep the case's geometry parameters (zeta, delta): only the margins change
        s.erg = uav_erg::params::ErgTuning {
            zeta: s.erg.zeta,
            delta: s.erg.delta,
            eta_w: s.erg.eta_w,
            ..t
        };
    }
    let design = designed(&s.params());
    prop_assume!(design.is_ok()); // Theorem 2's non-overlap (checked by the design)
    let d = design.unwrap();
    prop_assume!(Governor::new(&d, &s.initial_state(), None).is_ok()); // eq. 56
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let mut last = None;
    let sum = fly(&s, &d, &mut plant, &mut geo, true, "ideal", |x| {
        last = Some((x.x, x.out.w))
    })
    .unwrap();
    let v = sum.violations;
    prop_assert_eq!(
        (v.thrust, v.wall, v.obstacle, v.attitude),
        (0, 0, 0, 0),
        "{:#?}",
        sum
    );
    // Convergence needs the field's equilibrium inside the set: for two walls whose
    // normals are more than 120 deg apart (a wedge under 60 deg) the linear ramps of
    // eq. 50 cannot balance a unit attraction within delta, and the margins stop w
    // at the boundary instead (safe, not convergent). See README "Findings".
    let wedge_ok = d.params.walls.iter().enumerate().all(|(i, a)| {
        d.params
            .walls
            .iter()
            .skip(i + 1)
            .all(|b| a.c.dot(&b.c) >= -0.4)
    });
    prop_assume!(wedge_ok);
    let (x, w) = last.unwrap();
    let target = r_star(&d, &nalgebra::Vector3::from(s.references.last().unwrap().r));
    prop_assert!(
        (w - target).norm() < 0.3,
        "w = {:?} does not converge to r* = {:?}",
        w.as_slice(),
        target.as_slice()
    );
    prop_assert!(
        (x.p - w).norm() < 0.1 && x.v.norm() < 0.1,
        "p = {:?} does not settle on w = {:?}",
        x.p.as_slice(),
        w.as_slice()
    );
    Ok(())
}

/// `Design::new(p)`, the offline part computed once per (vehicle, gains, limits,
/// margins) and the case's walls and spheres swapped in (`Design::with_constraints`
/// redesigns whenever anything but the geometry and the ERG's kappas differ).
fn designed(p: &uav_erg::params::Params) -> Result<Design, uav_erg::error::ParamError> {
    use std::sync::{Mutex, OnceLock};
    static BASE: OnceLock<Mutex<Vec<Design>>> = OnceLock::new();
    let cache = BASE.get_or_init(Default::default);
    let mut free = p.clone();
    free.walls.clear();
    free.spheres.clear();
    let same = |d: &Design| {
        let q = &d.params;
        (
            &q.vehicle,
            &q.gains,
            &q.limits,
            q.erg.dsm,
            q.erg.horizon_s,
            q.erg.erg_step,
        ) == (
            &free.vehicle,
            &free.gains,
            &free.limits,
            free.erg.dsm,
            free.erg.horizon_s,
            free.erg.erg_step,
        )
    };
    let hit = cache.lock().unwrap().iter().find(|d| same(d)).cloned();
    let base = match hit {
        Some(d) => d,
        None => {
            let d = Design::new(&free)?;
            cache.lock().unwrap().push(d.clone());
            d
        }
    };
    base.with_constraints(p)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, max_global_rejects: 100_000, ..ProptestConfig::default() })]

    #[test]
    fn erg_keeps_every_constraint_and_converges(c in case()) {
        check(&c, None, 60.0)?;
    }
}

proptest! {
    // the prediction costs ~20 us a sample: fewer and shorter cases
    #![proptest_config(ProptestConfig { cases: 24, max_global_rejects: 100_000, ..ProptestConfig::default() })]

    #[test]
    fn trajectory_erg_keeps_every_constraint_and_converges(c in case()) {
        check(&c, Some(trajectory_tuning()), 30.0)?;
    }
}
