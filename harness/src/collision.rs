//! Signed distances of the vehicle's collision shape to the walls and spheres, from
//! parry3d-f64 queries, and the first contact time: the [`Geometry`] both plants fly with.
//!
//! Decisions:
//! - Shapes: each wall a `HalfSpace` (outward normal c through -d c), each sphere a
//!   `Ball`, the vehicle the scenario's shape (`Ball` of its radius or `Cuboid` of its
//!   half extents, body frame) posed at the state's p and q. The same constructors as
//!   the rapier world's colliders ([`crate::rapier_plant`]) so the two agree.
//! - Signed distance: `parry::query::contact` with an infinite prediction distance,
//!   obstacle FIRST. parry 0.31.1 returns a wrong distance for
//!   `contact(support_map, halfspace)` (it does not invert the relative pose; see
//!   `contact_support_map_halfspace`), while `contact(halfspace, support_map)` is exact;
//!   ball-ball and ball-cuboid are right in either order. `contact` gives the
//!   penetration depth on overlap (negative distance), which `query::distance` clamps to 0.
//!   Tests (`tests/collision.rs`) pin the distances against analytic formulas.
//! - First contact: the first call whose smallest distance is <= 0, interpolated
//!   linearly in time between that call and the previous one (as the core's
//!   `BallGeometry`), so its resolution is well inside one controller sample.
//! - The distances of the last call are kept per wall and per sphere for recorders.

use crate::rapier_plant::{sphere_shape, vehicle_shape, wall_shape};
use parry3d_f64::math::{Pose, Rotation as DQuat, Vector as DVec3};
use parry3d_f64::query;
use parry3d_f64::shape::SharedShape;
use uav_erg::model::State;
use uav_erg::params::{Sphere, Wall};
use uav_erg::scenario::{Scenario, ShapeSpec};
use uav_erg::sim::Geometry;

/// Parry geometry of one scenario (see the module doc).
#[derive(Clone)]
pub struct ParryGeometry {
    vehicle: SharedShape,
    walls: Vec<(SharedShape, Pose)>,
    spheres: Vec<(SharedShape, Pose)>,
    wall_dist: Vec<f64>,
    sphere_dist: Vec<f64>,
    /// (t, smallest distance) of the previous call.
    last: Option<(f64, f64)>,
    contact: Option<f64>,
}

/// The pose of the vehicle shape for state x.
pub fn vehicle_pose(x: &State) -> Pose {
    let p: DVec3 = x.p.into();
    let q: DQuat = x.q.into();
    Pose::from_parts(p, q)
}

/// Signed distance between `obstacle` at `obstacle_pose` and `vehicle` at
/// `vehicle_pose` (negative: penetration depth). The obstacle goes first (the parry
/// 0.31.1 half-space bug, module doc). NaN only if parry did not support the pair,
/// which cannot happen for the ball, cuboid and half-space used here (tested).
pub fn signed_distance(
    obstacle: &SharedShape,
    obstacle_pose: &Pose,
    vehicle: &SharedShape,
    vehicle_pose: &Pose,
) -> f64 {
    match query::contact(
        obstacle_pose,
        obstacle.as_ref(),
        vehicle_pose,
        vehicle.as_ref(),
        f64::INFINITY,
    ) {
        Ok(Some(c)) => c.dist,
        _ => f64::NAN,
    }
}

impl ParryGeometry {
    /// The vehicle `shape` against `walls` (unit normals) and `spheres`.
    pub fn new(shape: &ShapeSpec, walls: &[Wall], spheres: &[Sphere]) -> Self {
        ParryGeometry {
            vehicle: vehicle_shape(shape),
            walls: walls.iter().map(wall_shape).collect(),
            spheres: spheres.iter().map(sphere_shape).collect(),
            wall_dist: vec![f64::INFINITY; walls.len()],
            sphere_dist: vec![f64::INFINITY; spheres.len()],
            last: None,
            contact: None,
        }
    }

    /// The scenario's vehicle shape, walls and spheres (as given, not inflated).
    pub fn for_scenario(s: &Scenario) -> Self {
        let (walls, spheres) = s.geometry();
        ParryGeometry::new(&s.vehicle.shape, &walls, &spheres)
    }

    /// Signed distances to each wall and each sphere at state x, without touching the
    /// first-contact bookkeeping.
    pub fn measure(&self, x: &State) -> (Vec<f64>, Vec<f64>) {
        let pose = vehicle_pose(x);
        let d = |(s, p): &(SharedShape, Pose)| signed_distance(s, p, &self.vehicle, &pose);
        (
            self.walls.iter().map(d).collect(),
            self.spheres.iter().map(d).collect(),
        )
    }

    /// Per-wall signed distances of the last [`Geometry::distances`] call.
    pub fn wall_distances(&self) -> &[f64] {
        &self.wall_dist
    }

    /// Per-sphere signed distances of the last [`Geometry::distances`] call.
    pub fn sphere_distances(&self) -> &[f64] {
        &self.sphere_dist
    }
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

impl Geometry for ParryGeometry {
    fn distances(&mut self, t: f64, x: &State) -> (f64, f64) {
        let pose = vehicle_pose(x);
        for (d, (s, p)) in self.wall_dist.iter_mut().zip(&self.walls) {
            *d = signed_distance(s, p, &self.vehicle, &pose);
        }
        for (d, (s, p)) in self.sphere_dist.iter_mut().zip(&self.spheres) {
            *d = signed_distance(s, p, &self.vehicle, &pose);
        }
        let (dw, ds) = (min(&self.wall_dist), min(&self.sphere_dist));
        let d = dw.min(ds);
        if self.contact.is_none() && d <= 0.0 {
            self.contact = Some(match self.last {
                Some((t0, d0)) if d0 > 0.0 && d0.is_finite() => t0 + (t - t0) * d0 / (d0 - d),
                _ => t,
            });
        }
        self.last = Some((t, d));
        (dw, ds)
    }

    fn first_contact(&self) -> Option<f64> {
        self.contact
    }
}
