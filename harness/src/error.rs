//! The harness's typed error: every variant says what failed and where. The CLI prints
//! it and exits with code 2.

use std::path::PathBuf;
use thiserror::Error;
use uav_erg::ParamError;

#[derive(Debug, Error)]
pub enum HarnessError {
    /// A scenario, parameter, design or initial-condition error from the core
    /// (names the field, its value and the rule).
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A plant could not be built or is not available.
    #[error("plant `{plant}`: {reason}")]
    Plant { plant: &'static str, reason: String },
    /// The MPC reference governor (the baseline of `bench` and `compare`) failed.
    #[error("MPC reference governor: {0}")]
    Mpc(#[source] crate::mpc::MpcError),
    /// The CBF-QP safety filter (a peer of `compare`) failed.
    #[error("CBF safety filter: {0}")]
    Cbf(#[source] crate::cbf::CbfError),
    /// `compare --governors` named a governor that does not exist.
    #[error("unknown governor `{value}` in --governors (accepted: {accepted})")]
    UnknownGovernor {
        value: String,
        accepted: &'static str,
    },
    /// Drawing a figure failed.
    #[error("figure {}: {reason}", path.display())]
    Figure { path: PathBuf, reason: String },
    /// Writing a Rerun recording failed (`--rerun`, `--rerun-worst`).
    #[error("rerun recording {}: {reason}", path.display())]
    Rerun { path: PathBuf, reason: String },
    /// A flag needs a cargo feature this binary was built without.
    #[error("{flag} needs the `{feature}` feature: rebuild with `{how}`")]
    FeatureMissing {
        flag: &'static str,
        feature: &'static str,
        how: &'static str,
    },
    /// Serializing JSON failed.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
}

impl HarnessError {
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> HarnessError {
        let path = path.into();
        move |source| HarnessError::Io { path, source }
    }
}
