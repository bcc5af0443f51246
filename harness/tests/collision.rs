//! ParryGeometry against analytic distances: random poses of a ball and of a cuboid
//! vehicle against random walls and spheres, and the first-contact interpolation.

use nalgebra::{UnitQuaternion, Vector3};
use uav_erg::model::State;
use uav_erg::params::{Sphere, Wall};
use uav_erg::rng::SplitMix64;
use uav_erg::scenario::ShapeSpec;
use uav_erg::sim::Geometry;
use uav_erg_harness::collision::ParryGeometry;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

fn random_pose(rng: &mut SplitMix64) -> State {
    let p = Vector3::new(
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
        rng.range(-5.0, 5.0),
    );
    let axis = nalgebra::Unit::new_normalize(v3(rng.unit3()));
    let q = UnitQuaternion::from_axis_angle(&axis, rng.range(-3.1, 3.1));
    State {
        p,
        v: Vector3::zeros(),
        q,
        omega: Vector3::zeros(),
    }
}

/// Walls whose planes pass within a few metres of the origin, spheres near it: poses
/// in [-5, 5]^3 give both separated and penetrating cases.
fn random_geometry(rng: &mut SplitMix64) -> (Vec<Wall>, Vec<Sphere>) {
    let walls = (0..3)
        .map(|_| Wall {
            c: v3(rng.unit3()),
            d: rng.range(-2.0, 2.0),
        })
        .collect();
    let spheres = (0..3)
        .map(|_| Sphere {
            center: Vector3::new(
                rng.range(-4.0, 4.0),
                rng.range(-4.0, 4.0),
                rng.range(-4.0, 4.0),
            ),
            radius: rng.range(0.2, 3.0),
        })
        .collect();
    (walls, spheres)
}

/// The 8 corners of the cuboid at pose x, world frame.
fn corners(h: [f64; 3], x: &State) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                out.push(x.p + x.q * Vector3::new(sx * h[0], sy * h[1], sz * h[2]));
            }
        }
    }
    out
}

/// Support function of the posed cuboid: max over corners of n . v.
fn support(c: &[Vector3<f64>], n: &Vector3<f64>) -> f64 {
    c.iter().map(|v| n.dot(v)).fold(f64::NEG_INFINITY, f64::max)
}

/// Signed distance between the posed cuboid and a ball, by brute force on support
/// points: for convex A, B, sd(A, B) = max over unit n of (min_A n.a - max_B n.b)
/// (the distance if separated, minus the penetration depth if not). A Fibonacci
/// grid of directions, then a shrinking random search around the best one.
fn cuboid_ball_support_distance(c: &[Vector3<f64>], s: &Sphere, rng: &mut SplitMix64) -> f64 {
    // Along n (pointing from the ball to the box): min over the box of n.a minus max
    // over the ball of n.b.
    let sep = |n: &Vector3<f64>| -support(c, &-n) - (n.dot(&s.center) + s.radius);
    let m = 4000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut best = (f64::NEG_INFINITY, Vector3::x());
    for i in 0..m {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / m as f64;
        let r = (1.0 - z * z).sqrt();
        let a = golden * i as f64;
        let n = Vector3::new(r * a.cos(), r * a.sin(), z);
        let v = sep(&n);
        if v > best.0 {
            best = (v, n);
        }
    }
    let mut step = 0.05;
    while step > 1e-10 {
        let mut improved = false;
        for _ in 0..100 {
            let n = (best.1 + step * v3(rng.unit3())).normalize();
            let v = sep(&n);
            if v > best.0 {
                best = (v, n);
                improved = true;
            }
        }
        if !improved {
            step *= 0.7;
        }
    }
    best.0
}

/// Signed distance function of the box (exact inside and out) at the ball's centre,
/// minus the radius: the ball-box signed distance.
fn cuboid_ball_sdf(h: [f64; 3], x: &State, s: &Sphere) -> f64 {
    let local = x.q.inverse() * (s.center - x.p);
    let q = local.abs() - v3(h);
    let outside = q.map(|c| c.max(0.0)).norm();
    let inside = q.x.max(q.y).max(q.z).min(0.0);
    outside + inside - s.radius
}

#[test]
fn ball_distances_are_exact() {
    let mut rng = SplitMix64::new(11);
    let mut checked = (0, 0);
    for _ in 0..50 {
        let (walls, spheres) = random_geometry(&mut rng);
        let r = rng.range(0.05, 1.0);
        let g = ParryGeometry::new(&ShapeSpec::Ball { radius: r }, &walls, &spheres);
        for _ in 0..20 {
            let x = random_pose(&mut rng);
            let (dw, ds) = g.measure(&x);
            for (w, d) in walls.iter().zip(&dw) {
                let exact = w.distance(&x.p) - r;
                assert!((d - exact).abs() < 1e-12, "wall: parry {d}, exact {exact}");
                checked.0 += usize::from(exact < 0.0);
            }
            for (s, d) in spheres.iter().zip(&ds) {
                let exact = s.distance(&x.p) - r;
                assert!(
                    (d - exact).abs() < 1e-12,
                    "sphere: parry {d}, exact {exact}"
                );
                checked.1 += usize::from(exact < 0.0);
            }
        }
    }
    // Both signs were exercised.
    assert!(
        checked.0 > 50 && checked.1 > 50,
        "penetrating cases: {checked:?}"
    );
}

#[test]
fn cuboid_distances_match_support_point_brute_force() {
    let mut rng = SplitMix64::new(12);
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    let mut penetrating = (0, 0);
    for _ in 0..20 {
        let (walls, spheres) = random_geometry(&mut rng);
        let h = [
            rng.range(0.05, 0.6),
            rng.range(0.05, 0.6),
            rng.range(0.02, 0.2),
        ];
        let g = ParryGeometry::new(&ShapeSpec::Cuboid { half_extents: h }, &walls, &spheres);
        for _ in 0..10 {
            let x = random_pose(&mut rng);
            let c = corners(h, &x);
            let (dw, ds) = g.measure(&x);
            for (w, d) in walls.iter().zip(&dw) {
                // The wall's signed distance to a convex shape is that of its support
                // point towards -c: the lowest corner.
                let brute = c
                    .iter()
                    .map(|v| w.distance(v))
                    .fold(f64::INFINITY, f64::min);
                worst.0 = worst.0.max((d - brute).abs());
                penetrating.0 += usize::from(brute < 0.0);
            }
            for (s, d) in spheres.iter().zip(&ds) {
                let brute = cuboid_ball_support_distance(&c, s, &mut rng);
                let sdf = cuboid_ball_sdf(h, &x, s);
                worst.1 = worst.1.max((d - brute).abs());
                worst.2 = worst.2.max((d - sdf).abs());
                penetrating.1 += usize::from(sdf < 0.0);
            }
        }
    }
    println!(
        "cuboid: max |parry - brute force| walls {:.2e}, spheres {:.2e}; |parry - box SDF| {:.2e}; penetrating {penetrating:?}",
        worst.0, worst.1, worst.2
    );
    assert!(worst.0 < 1e-12, "walls: {}", worst.0);
    // The direction search stalls on the support function's kinks near 1e-6 m: that
    // is its resolution; the box SDF is the exact check.
    assert!(worst.1 < 1e-5, "spheres vs support points: {}", worst.1);
    assert!(worst.2 < 1e-12, "spheres vs box SDF: {}", worst.2);
    assert!(penetrating.0 > 10 && penetrating.1 > 10, "{penetrating:?}");
}

#[test]
fn first_contact_is_interpolated_within_the_step() {
    // A ball of radius 0.25 moving at 2 m/s along +x towards the wall x <= 10
    // (c = -x, d = 10): touches at x = 9.75, t = 9.75 / 2. Distance is linear in t, so
    // linear interpolation between coarse samples is exact.
    let wall = Wall {
        c: -Vector3::x(),
        d: 10.0,
    };
    let mut g = ParryGeometry::new(&ShapeSpec::Ball { radius: 0.25 }, &[wall], &[]);
    let dt = 0.03;
    let mut t = 0.0;
    while t < 6.0 {
        let x = State::at_rest(Vector3::new(2.0 * t, 0.0, 0.0), 0.0);
        let (dw, ds) = g.distances(t, &x);
        assert!(ds.is_infinite() && (dw - (9.75 - 2.0 * t)).abs() < 1e-12);
        assert_eq!(g.wall_distances().len(), 1);
        t += dt;
    }
    let tc = g.first_contact().expect("contact");
    assert!((tc - 9.75 / 2.0).abs() < 1e-9, "first contact {tc}");
}

#[test]
fn no_contact_when_clear() {
    let sphere = Sphere {
        center: Vector3::new(0.0, 5.0, 0.0),
        radius: 1.0,
    };
    let mut g = ParryGeometry::new(
        &ShapeSpec::Cuboid {
            half_extents: [0.3, 0.3, 0.1],
        },
        &[],
        &[sphere],
    );
    for k in 0..100 {
        let x = State::at_rest(Vector3::new(0.0, 0.03 * k as f64, 0.0), 0.1 * k as f64);
        let (_, ds) = g.distances(0.01 * k as f64, &x);
        assert!(ds > 0.0);
    }
    assert_eq!(g.first_contact(), None);
}
