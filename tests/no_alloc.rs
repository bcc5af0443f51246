//! The per-sample path allocates nothing: a counting global allocator around
//! `Governor::step` and `IdealPlant::advance` over a stretch of the paper flight, with
//! the Lyapunov margins and with the trajectory margins.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::{Command, IdealPlant, Plant};
use uav_erg::scenario::Scenario;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// One test: the allocation counter is global, a second test thread would count too.
#[test]
fn step_and_plant_do_not_allocate() {
    count_allocations(Scenario::paper(), 20_000);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let s = Scenario::from_file(&dir.join("paper_trajectory.toml")).unwrap();
    assert_eq!(s.erg.dsm, uav_erg::params::Dsm::Trajectory);
    count_allocations(s, 3_000);
}

/// Fly `steps` samples of `s`; no allocation between the first and the last.
fn count_allocations(s: Scenario, steps: usize) {
    let d = Design::new(&s.params()).unwrap();
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut gov = Governor::new(&d, &plant.state(), None).unwrap();
    let r = s.reference_at(0.0);
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut thrust = 0.0;
    for _ in 0..steps {
        let out = gov.step(&d, &plant.state(), &r);
        thrust += out.thrust;
        plant.advance(
            &Command {
                thrust: out.thrust,
                torque: out.torque,
            },
            d.params.erg.erg_step,
        );
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(thrust > 0.0);
    assert_eq!(after - before, 0, "the per-sample path allocated");
    // and the vehicle did move (the loop is real)
    assert!(plant.state().p.y > 0.1);
}
