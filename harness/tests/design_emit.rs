//! `uav-erg design SCENARIO --emit rust|c|bin --out FILE`: the design as data for a
//! target. The blob and the Rust const are the core's golden files (which the core's
//! tests/design_data.rs checks against `Design::new` and nostd-check loads without std).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

fn uav_erg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uav-erg"))
        .args(args)
        .output()
        .expect("the uav-erg binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("design_emit");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn emit(kind: &str, out: &Path) -> Output {
    let paper = format!("{ROOT}/scenarios/paper.toml");
    // the rigid body's design: the golden files are what the no_std test flies on
    // the ideal plant (the default for a scenario with [rotors] is the quadrotor's)
    uav_erg(&[
        "design",
        &paper,
        "--plant",
        "ideal",
        "--emit",
        kind,
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn emit_bin_writes_the_golden_blob() {
    let out = tmp("paper.design.bin");
    let o = emit("bin", &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let golden = std::fs::read(format!("{ROOT}/tests/data/paper.design.bin")).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), golden);
    assert!(String::from_utf8_lossy(&o.stdout).contains("1648 bytes"));
}

#[test]
fn emit_rust_and_c_write_the_const_and_the_initializer() {
    let rs = tmp("paper_design.rs");
    assert!(emit("rust", &rs).status.success());
    let text = std::fs::read_to_string(&rs).unwrap();
    let golden = std::fs::read_to_string(format!("{ROOT}/tests/data/paper_design.rs")).unwrap();
    // the same const; only the title line names the scenario's path differently
    let body = |t: &str| t.lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&text), body(&golden));
    let h = tmp("design.h");
    assert!(emit("c", &h).status.success());
    let c = std::fs::read_to_string(&h).unwrap();
    assert!(c.contains("static const UavErgDesignData UAV_ERG_DESIGN = {"));
    assert!(c.contains(".n_spheres = 1,") && c.contains(".gamma_tau = INFINITY,"));
}

#[test]
fn emit_errors_exit_2_with_one_line() {
    let o = uav_erg(&["design", "scenarios/paper.toml", "--emit", "bin"]);
    assert_eq!(o.status.code(), Some(2), "--emit without --out");
    let o = uav_erg(&[
        "design",
        "scenarios/paper.toml",
        "--emit",
        "yaml",
        "--out",
        "x",
    ]);
    assert_eq!(o.status.code(), Some(2), "unknown carrier");
    let paper = format!("{ROOT}/scenarios/paper.toml");
    let o = uav_erg(&[
        "design",
        &paper,
        "--emit",
        "bin",
        "--out",
        "/nonexistent/dir/x.bin",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent/dir/x.bin"), "{err}");
}
