//! The core without std: a design blob loaded into a governor flies the paper flight
//! exactly as the std build's governor from `Design::new` does.
//!
//! The blob is the core's `tests/data/paper.design.bin` or the file named by
//! `UAV_ERG_DESIGN_BLOB` (scripts/test.sh writes one with
//! `uav-erg design scenarios/paper.toml --emit bin --out FILE`). The core's
//! tests/design_data.rs checks, with std, that the golden blob, const and flight digest
//! are those of `Design::new` and of `uav_erg::sim::fly`.

use uav_erg::design::data::DesignData;
use uav_erg::design::Design;
use uav_erg::erg::Governor;
use uav_erg::model::State;
use uav_erg_nostd_check::paper_flight;

mod golden {
    include!("../../tests/data/paper_design.rs");
}

fn blob() -> Vec<u8> {
    match std::env::var_os("UAV_ERG_DESIGN_BLOB") {
        Some(p) => std::fs::read(&p).unwrap_or_else(|e| panic!("{p:?}: {e}")),
        None => include_bytes!("../../tests/data/paper.design.bin").to_vec(),
    }
}

fn golden_digest() -> u64 {
    let text = include_str!("../../tests/data/paper-flight.digest");
    let tok = text.split_whitespace().next().unwrap();
    u64::from_str_radix(tok.trim_start_matches("0x"), 16).unwrap()
}

#[test]
fn a_loaded_blob_gives_the_governor_and_flight_of_design_new() {
    let data = DesignData::from_bytes(&blob()).unwrap();
    assert_eq!(data, golden::DESIGN, "the blob is not the paper design");
    let design = Design::from_data(&data).unwrap();
    assert_eq!(Design::from_data(&golden::DESIGN).unwrap(), design);
    let x0 = State::at_rest(nalgebra::Vector3::zeros(), 0.0);
    let gov = Governor::new(&design, &x0, None).unwrap();
    assert_eq!(gov, Governor::at(x0.p, 0.0));
    let (digest, samples, last) = paper_flight(&design);
    assert_eq!(samples, 60_001);
    assert!((last.p - nalgebra::Vector3::new(0.0, 80.0, 0.0)).norm() < 0.1);
    assert_eq!(
        digest,
        golden_digest(),
        "the no_std flight differs from the std flight of Design::new"
    );
}

#[test]
fn a_blob_with_one_flipped_byte_is_refused() {
    let good = blob();
    for i in [0, 9, 13, 17, 21, 100, 500, good.len() - 1] {
        let mut b = good.clone();
        b[i] ^= 0x10;
        assert!(DesignData::from_bytes(&b).is_err(), "byte {i}");
    }
}
