//! Generates `uav_erg.h` with cbindgen from this crate's `extern "C"` items and the
//! core's `#[repr(C)]` `DesignData` into `$OUT_DIR/include/uav_erg.h`;
//! `tests/c_example.rs` checks that the checked-in `capi/include/uav_erg.h` is it.
fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").unwrap();
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("include");
    std::fs::create_dir_all(&out).unwrap();
    let config = cbindgen::Config::from_file(format!("{dir}/cbindgen.toml")).unwrap();
    cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen could not generate uav_erg.h")
        .write_to_file(out.join("uav_erg.h"));
    println!(
        "cargo:rustc-env=UAV_ERG_GENERATED_HEADER={}",
        out.join("uav_erg.h").display()
    );
    println!("cargo:rerun-if-changed=src/lib.rs");
    println!("cargo:rerun-if-changed=cbindgen.toml");
    println!("cargo:rerun-if-changed=../src/design/data.rs");
}
