//! The uav-erg harness: plants behind one trait, the closed loop, recorders and the CLI.
