//! The footprint measurement of `uav-erg bench` (harness/src/footprint.rs) works and
//! gives figures in their plausible ranges: instructions per step from callgrind, the
//! step's code size from the symbol table, its stack use from a painted stack.

use std::path::Path;
use uav_erg_harness::footprint::{measure, probe_on_thread};

#[test]
fn the_footprint_is_measured_and_plausible() {
    let f = measure(Path::new(env!("CARGO_BIN_EXE_uav-erg"))).unwrap();
    eprintln!("{f:#?}");
    assert_eq!(f.steps, 60_001);
    // a step is hundreds of instructions, not tens or tens of thousands
    assert!(
        (300.0..5000.0).contains(&f.step_instructions),
        "{} instructions",
        f.step_instructions
    );
    assert!(
        (1000..65_536).contains(&f.step_code_bytes),
        "{}",
        f.step_code_bytes
    );
    assert!(f.step_code_bytes_with_callees >= f.step_code_bytes);
    let stack = f.step_stack_bytes.expect("x86-64");
    assert!((16..8192).contains(&stack), "{stack} bytes");
}

#[test]
fn the_stack_probe_is_deterministic() {
    // the painted-stack probe of a whole flight is deterministic
    let (n1, s1) = probe_on_thread(true).unwrap();
    let (n2, s2) = probe_on_thread(true).unwrap();
    assert_eq!((n1, s1), (n2, s2));
}
