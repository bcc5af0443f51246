//! The design carried as data (`uav_erg::design::data`): blob, Rust const and loading
//! give back the design `Design::new` computes, bit for bit; a damaged blob is refused.
//!
//! Golden files in tests/data (regenerate after a deliberate change of the design or
//! of the flight with `UAV_ERG_BLESS=1 cargo test --release -p uav-erg --test design_data`):
//! `paper.design.bin` (= `uav-erg design scenarios/paper.toml --emit bin`),
//! `paper_design.rs` (`--emit rust`) and `paper-flight.digest`, which the no_std test
//! (nostd-check/tests/paper.rs) checks its own flight against.
#![cfg(feature = "std")]

mod common {
    include!("../nostd-check/src/flight.rs");

    pub const DIGEST_FILE: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/paper-flight.digest"
    );

    pub fn golden_digest() -> u64 {
        let text = std::fs::read_to_string(DIGEST_FILE).unwrap();
        let tok = text.split_whitespace().next().unwrap();
        u64::from_str_radix(tok.trim_start_matches("0x"), 16).unwrap()
    }
}

use uav_erg::design::data::{DesignData, DesignDataError, BLOB_LEN, FORMAT_VERSION};
use uav_erg::design::Design;
use uav_erg::model::IdealPlant;
use uav_erg::scenario::Scenario;
use uav_erg::sim::{fly, BallGeometry};

mod golden {
    include!("data/paper_design.rs");
}

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

fn bless() -> bool {
    std::env::var_os("UAV_ERG_BLESS").is_some()
}

fn paper() -> Design {
    Design::new(&Scenario::paper().params()).unwrap()
}

#[test]
fn loading_the_data_gives_the_design_back_for_every_scenario() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let Ok(s) = Scenario::from_file(&path) else {
            continue;
        };
        let Ok(d) = Design::new(&s.params()) else {
            continue;
        };
        let data = d.data().unwrap();
        let back = Design::from_data(&data).unwrap();
        assert_eq!(back, d, "{}", path.display());
        let blob = data.to_bytes();
        assert_eq!(Design::from_blob(&blob).unwrap(), d, "{}", path.display());
        n += 1;
    }
    assert!(n >= 2, "only {n} scenarios");
}

#[test]
fn the_golden_blob_and_const_are_the_paper_design() {
    let data = paper().data().unwrap();
    let blob = data.to_bytes();
    let (bin, rs) = (
        format!("{DATA}/paper.design.bin"),
        format!("{DATA}/paper_design.rs"),
    );
    let title = "uav-erg design of scenario `paper`";
    if bless() {
        std::fs::write(&bin, blob).unwrap();
        std::fs::write(&rs, data.to_rust(title)).unwrap();
    }
    assert!(
        std::fs::read(&bin).unwrap() == blob,
        "tests/data/paper.design.bin is not the current paper design: regenerate (see the file's docs)"
    );
    assert_eq!(std::fs::read_to_string(&rs).unwrap(), data.to_rust(title));
    // the const (compiled from the file) is the data, bit for bit
    assert_eq!(golden::DESIGN, data);
    assert_eq!(Design::from_data(&golden::DESIGN).unwrap(), paper());
}

#[test]
fn every_one_byte_flip_and_truncation_is_refused() {
    let blob = paper().data().unwrap().to_bytes();
    assert_eq!(blob.len(), BLOB_LEN);
    for i in 0..BLOB_LEN {
        for bit in [0x01u8, 0x80] {
            let mut b = blob;
            b[i] ^= bit;
            let e = DesignData::from_bytes(&b).expect_err("a flipped byte was accepted");
            let kind_ok = match i {
                0..=7 => matches!(e, DesignDataError::Magic { .. }),
                8..=11 => matches!(e, DesignDataError::Version { .. }),
                12..=19 => matches!(e, DesignDataError::Layout { .. }),
                _ => matches!(e, DesignDataError::Checksum { .. }),
            };
            assert!(kind_ok, "byte {i}: {e}");
        }
    }
    for len in [0, 7, 20, BLOB_LEN - 1] {
        assert!(DesignData::from_bytes(&blob[..len]).is_err(), "len {len}");
    }
    let mut long = blob.to_vec();
    long.push(0);
    assert!(matches!(
        DesignData::from_bytes(&long),
        Err(DesignDataError::Length { .. })
    ));
}

#[test]
fn other_versions_and_inconsistent_values_are_refused() {
    let data = paper().data().unwrap();
    // another version, with a valid checksum: refused for its version
    let mut b = data.to_bytes();
    b[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let crc = crc32(&b[..BLOB_LEN - 4]);
    b[BLOB_LEN - 4..].copy_from_slice(&crc.to_le_bytes());
    let e = DesignData::from_bytes(&b).unwrap_err();
    let expect = format!(
        "format version {}, this build reads version {FORMAT_VERSION}",
        FORMAT_VERSION + 1
    );
    assert!(e.to_string().contains(&expect), "{e}");
    // well-formed blobs of broken designs: refused by their values, naming the field
    type Break = fn(&mut DesignData);
    let cases: [(&str, Break); 8] = [
        ("epsilon", |d| d.epsilon = 1.5),
        ("eta", |d| d.eta = d.eta_bar * 2.0),
        ("gamma_t", |d| d.gamma_t = f64::NAN),
        ("p_w", |d| d.p_w[1] += 1e-3),
        ("cw_pinv_cw", |d| d.cw_pinv_cw *= 1.01),
        ("j_inv", |d| d.j_inv[0] *= 2.0),
        ("walls/spheres", |d| d.walls[5][0] = 1.0),
        ("walls[0].c", |d| d.walls[0][0] *= 1.5),
    ];
    for (field, break_it) in cases {
        let mut d = data;
        break_it(&mut d);
        let e = Design::from_blob(&d.to_bytes()).expect_err(field);
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
    let mut d = data;
    d.m = -1.0;
    assert!(Design::from_data(&d)
        .unwrap_err()
        .to_string()
        .contains("`m`"));
}

#[test]
fn a_loaded_design_flies_the_paper_flight_bit_for_bit() {
    let s = Scenario::paper();
    let d = paper();
    let loaded = Design::from_blob(&d.data().unwrap().to_bytes()).unwrap();
    // the closed loop of uav_erg::sim::fly with Design::new ...
    let mut plant = IdealPlant::new(&d.params.vehicle, s.initial_state(), s.sim.plant_step_s);
    let mut geo = BallGeometry::for_scenario(&s);
    let mut h = common::Fnv::new();
    let sum = fly(&s, &d, &mut plant, &mut geo, true, "ideal", |x| {
        for w in common::sample_words(&x.x, &x.out) {
            h.word(w);
        }
    })
    .unwrap();
    assert!(sum.reached);
    // ... is the no_std-style loop with the loaded design, sample for sample
    let (digest, samples, last) = common::paper_flight(&loaded);
    assert_eq!(samples, sum.samples);
    assert_eq!(digest, h.0, "the loaded design flies differently");
    assert_eq!(last.p, plant.state.p);
    let line = format!(
        "{digest:#018x} FNV-1a of {samples} samples of the paper flight (nostd-check/src/flight.rs)\n"
    );
    if bless() {
        std::fs::write(common::DIGEST_FILE, &line).unwrap();
    }
    assert_eq!(
        common::golden_digest(),
        digest,
        "tests/data/paper-flight.digest is not this flight's: regenerate (see the file's docs)"
    );
}

/// CRC-32 (ISO-HDLC), bitwise: an independent check of the format's checksum.
fn crc32(b: &[u8]) -> u32 {
    let mut c = !0u32;
    for &x in b {
        c ^= u32::from(x);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}
