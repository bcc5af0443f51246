//! The disturbance observer (README "Disturbance observer"): with a perfect estimate the
//! loop is the nominal one; a constant disturbance leaves no offset with the observer
//! (and d / kp without it); and the deviation from the nominal flight that the
//! estimation error causes stays within the robust margin's bound for sup |d - d^|.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use uav_erg::design::Design;
use uav_erg::erg::{Governor, Navigator, Reference, StepOutput};
use uav_erg::model::{rotation, Command, Plant, State};
use uav_erg::observer::Observed;
use uav_erg::params::{Params, Vehicle};

/// Eq. 2-3 with an external acceleration d (RK4; the core's plant has none).
struct Pushed {
    v: Vehicle,
    x: State,
    d: Vector3<f64>,
}

impl Plant for Pushed {
    fn state(&self) -> State {
        self.x
    }
    fn advance(&mut self, cmd: &Command, dt: f64) {
        let (m, j, g) = (self.v.m, self.v.j, self.v.g);
        let j_inv = j.try_inverse().unwrap();
        let (t, tau, d) = (cmd.thrust, cmd.torque, self.d);
        type K = (Vector3<f64>, Vector3<f64>, Quaternion<f64>, Vector3<f64>);
        let f = |s: &State| -> K {
            let b3 = rotation(s.q.quaternion()) * Vector3::z();
            (
                s.v,
                Vector3::new(0.0, 0.0, g) - t / m * b3 + d,
                s.q.quaternion() * Quaternion::from_imag(s.omega) * 0.5,
                j_inv * (tau - s.omega.cross(&(j * s.omega))),
            )
        };
        let add = |s: &State, k: &K, c: f64| State {
            p: s.p + c * k.0,
            v: s.v + c * k.1,
            q: UnitQuaternion::new_normalize(s.q.quaternion() + k.2 * c),
            omega: s.omega + c * k.3,
        };
        let x = self.x;
        let k1 = f(&x);
        let k2 = f(&add(&x, &k1, 0.5 * dt));
        let k3 = f(&add(&x, &k2, 0.5 * dt));
        let k4 = f(&add(&x, &k3, dt));
        self.x = State {
            p: x.p + dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
            v: x.v + dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            q: UnitQuaternion::new_normalize(
                x.q.quaternion() + (k1.2 + k2.2 * 2.0 + k3.2 * 2.0 + k4.2) * (dt / 6.0),
            ),
            omega: x.omega + dt / 6.0 * (k1.3 + 2.0 * k2.3 + 2.0 * k3.3 + k4.3),
        };
    }
}

/// The ERG with the true disturbance fed forward (a perfect estimate).
struct Oracle(Governor, Vector3<f64>);
impl Navigator for Oracle {
    fn step(&mut self, design: &Design, x: &State, r: &Reference) -> StepOutput {
        self.0.step_ff(design, x, r, &self.1)
    }
}

/// The hover attitude that balances gravity and d (yaw 0).
fn trim(design: &Design, d: Vector3<f64>) -> State {
    let v = &design.params.vehicle;
    let u = v.m * (Vector3::new(0.0, 0.0, v.g) + d);
    let mut x = State::at_rest(Vector3::zeros(), 0.0);
    x.q = uav_erg::control::thrust_vectoring(&u, 0.0).1;
    x
}

/// Fly `nav` on the pushed plant for t_end seconds towards r from x0; the positions
/// (and the last applied reference w).
fn fly_from(
    design: &Design,
    d: Vector3<f64>,
    x0: State,
    nav: &mut impl Navigator,
    t_end: f64,
) -> (Vec<Vector3<f64>>, Vector3<f64>) {
    let r = Reference::new([6.0, 4.0, -2.0], 0.0);
    let mut plant = Pushed {
        v: design.params.vehicle.clone(),
        x: x0,
        d,
    };
    let mut w = Vector3::zeros();
    let dt = design.params.erg.erg_step;
    let mut out = Vec::new();
    for _ in 0..(t_end / dt) as usize {
        let x = plant.state();
        out.push(x.p);
        let o = nav.step(design, &x, &r);
        w = o.w;
        plant.advance(
            &uav_erg::sim::saturate(
                o.thrust,
                o.torque,
                design.params.limits.t_max,
                design.params.limits.tau_max,
            ),
            dt,
        );
    }
    (out, w)
}

fn fly(
    design: &Design,
    d: Vector3<f64>,
    nav: &mut impl Navigator,
    t_end: f64,
) -> Vec<Vector3<f64>> {
    fly_from(design, d, State::at_rest(Vector3::zeros(), 0.0), nav, t_end).0
}

fn design(bandwidth: f64, d_max: f64) -> Design {
    let mut p = Params::paper();
    p.walls.clear();
    p.spheres.clear();
    p.erg.observer_bandwidth = bandwidth;
    p.erg.disturbance_accel_max = d_max;
    Design::new(&p).unwrap()
}

#[test]
fn a_perfect_estimate_gives_the_nominal_flight() {
    let des = design(0.0, 0.0);
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let d = Vector3::new(1.2, -0.8, 0.3);
    let nominal = fly(
        &des,
        Vector3::zeros(),
        &mut Governor::new(&des, &x0, None).unwrap(),
        20.0,
    );
    // at every state, the fed-forward u cancels d exactly: g e3 - u_ff / m + d equals the
    // nominal g e3 - u / m (what the translational dynamics see with q = q_C)
    let p = &des.params;
    let mut rng = uav_erg::rng::SplitMix64::new(5);
    for _ in 0..1000 {
        let x = State {
            p: Vector3::from(rng.unit3()) * rng.range(0.0, 5.0),
            v: Vector3::from(rng.unit3()) * rng.range(0.0, 3.0),
            ..x0
        };
        let w = Vector3::from(rng.unit3());
        let u = uav_erg::control::thrust_vector(&p.vehicle, &p.gains, &x, &w);
        let q_t = uav_erg::model::yaw_quaternion(0.0);
        let c = uav_erg::control::cascade_yaw_ff(&p.vehicle, &p.gains, &x, &w, &q_t, &d);
        let b3 = rotation(c.q_c.quaternion()) * Vector3::z();
        let acc_ff = -c.thrust / p.vehicle.m * b3 + d;
        assert!(
            (acc_ff + u / p.vehicle.m).norm() < 1e-12,
            "{acc_ff} vs {}",
            -u / p.vehicle.m
        );
    }
    // and in flight, from the trimmed hover, the compensated flight follows the nominal
    // one up to the inner loop tracking a tilted q_C (no offset, no drift)
    let (compensated, _) = fly_from(
        &des,
        d,
        trim(&des, d),
        // (Governor::new would check eq. 56 without the feed-forward)
        &mut Oracle(Governor::at(Vector3::zeros(), 0.0), d),
        20.0,
    );
    let dev = nominal
        .iter()
        .zip(&compensated)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0f64, f64::max);
    let end = (nominal.last().unwrap() - compensated.last().unwrap()).norm();
    eprintln!(
        "perfect estimate: largest deviation from the nominal flight {dev:.3e} m, at the end {end:.3e} m"
    );
    assert!(dev < 0.05, "{dev}");
    assert!(end < 1e-3, "{end}");
}

#[test]
fn a_constant_disturbance_leaves_no_offset_with_the_observer_and_d_over_kp_without() {
    let d = Vector3::new(1.2, -0.8, 0.3);
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let r = Vector3::new(6.0, 4.0, -2.0);
    let plain = design(0.0, 0.0);
    let (p, w) = fly_from(
        &plain,
        d,
        x0,
        &mut Governor::new(&plain, &x0, None).unwrap(),
        80.0,
    );
    // (the offset holds against the applied reference w; a steady offset also uses up
    // Lyapunov margin, so w may stop short of r)
    let offset = p.last().unwrap() - w;
    let kp = plain.params.gains.kp;
    eprintln!("no observer: offset {offset:?} (d / kp = {:?})", d / kp);
    // (w still creeps: 3 %)
    assert!((offset - d / kp).norm() < 0.03 * (d / kp).norm());
    let obs = design(4.0, 0.0);
    let mut nav = Observed::new(Governor::new(&obs, &x0, None).unwrap(), 4.0);
    let (p, w) = fly_from(&obs, d, x0, &mut nav, 80.0);
    let offset = (p.last().unwrap() - w).norm();
    eprintln!("observer: |w - r| at the end {:.3} m", (w - r).norm());
    eprintln!(
        "observer L = 4 rad/s: offset {offset:.2e} m, estimate {:?}",
        nav.obs.estimate()
    );
    assert!(offset < 1e-3, "{offset}");
    assert!((nav.obs.estimate() - d).norm() < 1e-3);
}

#[test]
fn the_estimation_error_is_covered_by_the_robust_bound() {
    // a disturbance stepping on at t = 0: the observer's transient d - d^ = d e^{-L t}
    // is at most |d|; the deviation of the observed flight from the nominal one stays
    // below the robust bound for d_max = sup |d - d^| = |d|
    let d = Vector3::new(0.0, 1.5, 0.0);
    let x0 = State::at_rest(Vector3::zeros(), 0.0);
    let plain = design(0.0, 0.0);
    let nominal = fly(
        &plain,
        Vector3::zeros(),
        &mut Governor::new(&plain, &x0, None).unwrap(),
        20.0,
    );
    let obs = design(3.0, 0.0);
    let mut nav = Observed::new(Governor::new(&obs, &x0, None).unwrap(), 3.0);
    let observed = fly(&obs, d, &mut nav, 20.0);
    let dev = nominal
        .iter()
        .zip(&observed)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0f64, f64::max);
    let bound = design(0.0, d.norm()).robust.unwrap().bound;
    eprintln!(
        "observer L = 3: deviation from the nominal flight {dev:.3} m, bound for |d - d^| <= {}: {bound:.3} m ({:.2})",
        d.norm(),
        dev / bound
    );
    assert!(dev <= bound);
    assert!(dev > 0.01, "the transient is visible");
}

/// One step path (`Governor::step_ff` is `step` with a feed-forward): a trajectory
/// design keeps its verified predictions under `step_ff` (the dispatch on the margin
/// kind is not lost), and a Lyapunov design's `step_ff` with zero feed-forward is `step`.
#[test]
fn step_ff_keeps_the_design_s_margin_kind() {
    for s in [
        uav_erg::scenario::Scenario::paper_trajectory(),
        uav_erg::scenario::Scenario::paper(),
    ] {
        let d = Design::new(&s.params()).unwrap();
        let x0 = s.initial_state();
        let r = Reference::new(s.references[0].r, s.references[0].phi_deg.to_radians());
        let (mut a, mut b) = (
            Governor::new(&d, &x0, None).unwrap(),
            Governor::new(&d, &x0, None).unwrap(),
        );
        let mut x = x0;
        for k in 0..200 {
            let oa = a.step(&d, &x, &r);
            let ob = b.step_ff(&d, &x, &r, &Vector3::zeros());
            assert_eq!(
                (oa.w, oa.delta_w, oa.active),
                (ob.w, ob.delta_w, ob.active),
                "{} {k}",
                s.name
            );
            x.p += 0.01 * (oa.w - x.p); // any motion: both see the same states
        }
    }
}
