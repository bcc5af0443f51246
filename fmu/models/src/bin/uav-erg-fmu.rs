//! `uav-erg-fmu`: packaging and reference tool for the two FMUs.
//!
//! - `uav-erg-fmu package DIR`: write `DIR/<modelIdentifier>/modelDescription.xml`
//!   and `documentation/index.html` for both models, FMI 2.0, and the same under
//!   `DIR/fmi3/` for FMI 3.0 (scripts/build-fmu.sh adds the binaries and zips them).
//! - `uav-erg-fmu ssp DIR`: write `DIR/SystemStructure.ssd` and the parameter sets
//!   `DIR/resources/*.ssv` of the closed loop (scripts/build-fmu.sh adds the FMI 2.0
//!   FMUs and zips `DIR` into `uav_erg_closed_loop.ssp`), and
//!   `DIR/OspSystemStructure.xml` (the build puts it beside the FMI 2.0 FMUs).
//! - `uav-erg-fmu reference OUT.csv [DURATION_S]`: fly the point-vehicle paper
//!   scenario with `uav_erg::sim::fly` on the ideal plant (1 ms) and write every
//!   controller sample; prints the summary as JSON-like key=value lines.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use uav_erg_fmu_common::Standard;
use uav_erg_fmu_models::controller::{self, Controller};
use uav_erg_fmu_models::{package, plant::Plant, reference, ssp};

fn run(args: &[String]) -> Result<(), String> {
    match args {
        [cmd, dir] if cmd == "package" => {
            let dir = Path::new(dir);
            for (d, std) in [
                (dir.to_path_buf(), Standard::Fmi2),
                (dir.join("fmi3"), Standard::Fmi3),
            ] {
                package::write_dir::<Controller>(&d.join("uav_erg_controller"), std)?;
                package::write_dir::<Plant>(&d.join("uav_plant"), std)?;
            }
            Ok(())
        }
        [cmd, dir] if cmd == "ssp" => {
            let elements = [
                ssp::element::<Controller>("controller", controller::SSP_PARAMETERS),
                ssp::element::<Plant>("plant", &[]),
            ];
            let e = <Controller as uav_erg_fmu_common::Model>::INFO.experiment;
            ssp::write_dir(Path::new(dir), "uav_erg_closed_loop", &elements, e.stop, e.step)?;
            let osp = Path::new(dir).join("OspSystemStructure.xml");
            std::fs::write(&osp, ssp::osp_system_structure(&elements, e.step))
                .map_err(|err| format!("{}: {err}", osp.display()))
        }
        [cmd, out, rest @ ..] if cmd == "reference" && rest.len() <= 1 => {
            let duration = match rest.first() {
                Some(d) => d
                    .parse::<f64>()
                    .map_err(|e| format!("DURATION_S `{d}`: {e}"))?,
                None => 60.0,
            };
            let file = std::fs::File::create(out).map_err(|e| format!("{out}: {e}"))?;
            let mut w = std::io::BufWriter::new(file);
            let mut err = None;
            let _ = writeln!(w, "{}", reference::HEADER);
            let summary = reference::fly_paper(duration, |s| {
                if let Err(e) = writeln!(w, "{}", reference::row(s)) {
                    err.get_or_insert(e);
                }
            })
            .map_err(|e| e.to_string())?;
            if let Some(e) = err {
                return Err(format!("{out}: {e}"));
            }
            w.flush().map_err(|e| format!("{out}: {e}"))?;
            println!(
                "reached={} time_to_goal_s={:?} final_position={:?} r_star={:?} violations={:?}",
                summary.reached,
                summary.time_to_goal_s,
                summary.final_position,
                summary.r_star,
                summary.violations
            );
            Ok(())
        }
        _ => Err(
            "usage: uav-erg-fmu package DIR | uav-erg-fmu ssp DIR | uav-erg-fmu reference OUT.csv [DURATION_S]".into(),
        ),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("uav-erg-fmu: {e}");
            ExitCode::FAILURE
        }
    }
}
