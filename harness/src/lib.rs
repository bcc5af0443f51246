//! The uav-erg harness: plants behind one trait, the closed loop, recorders and the CLI.
pub mod bench;
pub mod campaign;
pub mod cbf;
pub mod cli;
pub mod collision;
pub mod coverage;
pub mod disturbance;
pub mod error;
pub mod experiments;
pub mod fault_tolerant;
pub mod figures;
pub mod flight;
pub mod footprint;
pub mod mpc;
pub mod output;
pub mod plant;
pub mod quad;
pub mod rapier_plant;
pub mod record;
pub mod report;
pub mod robustness;

pub use error::HarnessError;
