//! A `no_std` consumer of `uav-erg` (built without its `std` feature): the paper flight
//! on the ideal plant from a design loaded as data. Also built for a bare-metal target
//! (`--target thumbv7em-none-eabihf`) by scripts/test.sh.
#![no_std]

include!("flight.rs");
