//! The `uav_erg_controller` FMU binary: the 34 FMI 2.0 co-simulation functions over
//! [`uav_erg_fmu_models::controller::Controller`]. Packaged as
//! `binaries/linux64/uav_erg_controller.so` by `scripts/build-fmu.sh`.

use uav_erg_fmu_models::controller::Controller;
uav_erg_fmi2::export_fmi2!(Controller);
