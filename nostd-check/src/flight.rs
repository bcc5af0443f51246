// The paper flight's closed loop on the ideal plant with the no_std part of the core:
// the loop of `uav_erg::sim::fly` (step, then the saturated command held for one
// sample) and an FNV-1a digest of every sample's bits. Compiled `#![no_std]` in this
// crate and included by the core's tests/design_data.rs, which checks it against
// `uav_erg::sim::fly` with std.

use uav_erg::design::Design;
use uav_erg::erg::{Governor, Reference, StepOutput};
use uav_erg::model::{Command, IdealPlant, Plant, State};

/// FNV-1a over the bytes of 64-bit words.
pub struct Fnv(pub u64);

impl Fnv {
    pub fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    pub fn word(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

impl Default for Fnv {
    fn default() -> Self {
        Fnv::new()
    }
}

/// The f64s of a sample in the digest: the state, then the step's thrust, torque,
/// applied reference (w, theta) and Delta_w.
pub fn sample_words(x: &State, out: &StepOutput) -> [f64; 22] {
    let q = x.q.quaternion();
    [
        x.p.x, x.p.y, x.p.z, x.v.x, x.v.y, x.v.z, q.w, q.i, q.j, q.k, x.omega.x, x.omega.y,
        x.omega.z, out.thrust, out.torque.x, out.torque.y, out.torque.z, out.w.x, out.w.y,
        out.w.z, out.theta, out.delta_w,
    ]
}

/// The paper scenario (`scenarios/paper.toml`): at rest at the origin, yaw 0, reference
/// (0, 80, 0) with phi = 180 deg held for 60 s, the plant's step the controller's.
/// Returns (digest, samples, final state).
pub fn paper_flight(design: &Design) -> (u64, u64, State) {
    let x0 = State::at_rest(nalgebra::Vector3::zeros(), 0.0);
    let dt = design.params.erg.erg_step;
    let lim = design.params.limits;
    let mut plant = IdealPlant::new(&design.params.vehicle, x0, 1e-3);
    let mut gov = Governor::new(design, &x0, None).expect("eq. 56 holds at rest");
    let r = Reference::new([0.0, 80.0, 0.0], 180f64.to_radians());
    let n = (60.0 / dt + 0.5) as u64; // round(duration / dt), as sim::fly
    let mut h = Fnv::new();
    for k in 0..=n {
        let x = plant.state();
        let out = gov.step(design, &x, &r);
        for w in sample_words(&x, &out) {
            h.word(w);
        }
        if k < n {
            // uav_erg::sim::saturate
            let tn = out.torque.norm();
            let cmd = Command {
                thrust: out.thrust.clamp(0.0, lim.t_max),
                torque: if tn > lim.tau_max {
                    out.torque * (lim.tau_max / tn)
                } else {
                    out.torque
                },
            };
            plant.advance(&cmd, dt);
        }
    }
    (h.0, n + 1, plant.state())
}
