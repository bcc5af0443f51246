//! Typed errors: every one names the offending field, its value and the rule it breaks.
//!
//! # Example
//! ```
//! use uav_erg::params::Params;
//! let mut p = Params::paper();
//! p.limits.t_max = 19.0; // below m g
//! let e = p.validated().unwrap_err();
//! assert_eq!(e.field(), "T_max");
//! assert_eq!(e.to_string(), "invalid `T_max` = 19: T_max must exceed m g (eq. 4a)");
//! ```

#[cfg(not(feature = "std"))]
use crate::nostd::*;
use thiserror::Error;

/// A parameter or scenario value that makes the design or a step impossible.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// A single value breaks a rule.
    #[error("invalid `{field}` = {value}: {rule}")]
    Invalid {
        field: String,
        value: String,
        rule: &'static str,
    },
    /// The initial condition violates eq. 56 (a dynamic safety margin is negative).
    #[error("initial condition violates eq. 56: margin `{margin}` = {value:.6e} < 0 ({rule})")]
    InitialCondition {
        margin: String,
        value: f64,
        rule: &'static str,
    },
    /// The convex design problem (P_W / P_T) could not be solved.
    #[error("design problem `{problem}` failed: {reason}")]
    Solver {
        problem: &'static str,
        reason: String,
    },
    /// The scenario file could not be read or parsed.
    #[error("scenario: {0}")]
    Scenario(String),
}

impl ParamError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        rule: &'static str,
    ) -> Self {
        ParamError::Invalid {
            field: field.into(),
            value: value.to_string(),
            rule,
        }
    }

    /// The field (or margin) this error is about.
    pub fn field(&self) -> &str {
        match self {
            ParamError::Invalid { field, .. } => field,
            ParamError::InitialCondition { margin, .. } => margin,
            ParamError::Solver { problem, .. } => problem,
            ParamError::Scenario(_) => "scenario",
        }
    }
}
