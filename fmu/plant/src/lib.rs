//! The `uav_plant` FMU binary: the 34 FMI 2.0 co-simulation functions over
//! [`uav_erg_fmu_models::plant::Plant`]. Packaged as
//! `binaries/linux64/uav_plant.so` by `scripts/build-fmu.sh`.

use uav_erg_fmu_models::plant::Plant;
uav_erg_fmi2::export_fmi2!(Plant);
