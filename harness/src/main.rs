//! `uav-erg`: see `uav_erg_harness::cli`. Exit codes: 0 success, 1 `falsify` found a
//! counterexample, 2 any error (a typed message on stderr naming the field, value and
//! rule; clap's usage errors are also 2).

use clap::Parser;
use std::process::ExitCode;
use uav_erg_harness::cli::Cli;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command.run_code() {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("uav-erg: error: {e}");
            ExitCode::from(2)
        }
    }
}
