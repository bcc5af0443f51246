//! The `uav_erg_controller` FMU binary: the FMI 2.0 and the FMI 3.0 co-simulation functions over
//! [`uav_erg_fmu_models::controller::Controller`] (the symbol names of the two standards differ, so
//! one library serves both). Packaged as `binaries/linux64/uav_erg_controller.so` (FMI 2.0) and
//! `binaries/x86_64-linux/uav_erg_controller.so` (FMI 3.0) by `scripts/build-fmu.sh`.

use uav_erg_fmu_models::controller::Controller;
uav_erg_fmi2::export_fmi2!(Controller);
uav_erg_fmi3::export_fmi3!(Controller);
