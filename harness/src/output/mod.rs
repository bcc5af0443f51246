//! Run outputs beyond the CSV/JSON of [`crate::record`]: the Rerun recording
//! (`rerun` feature).
#[cfg(feature = "rerun")]
pub mod rerun;
