//! The logger callback with FMI log categories.
//!
//! Decisions:
//! - Errors (`logStatusError`) and warnings (`logStatusWarning`, e.g. a theory
//!   condition that fails but lets the controller run) always reach the importer:
//!   they explain a status the importer sees or a risk the user must know.
//!   `logEvents` (state changes, summaries) and `logDesign` (every value of the
//!   offline design) are debug categories: only while debug logging is on for them.
//! - The message is formatted here; how it reaches the importer is the FMI layer's
//!   [`Sink`]: FMI 2.0 passes it as the printf format of the variadic
//!   `fmi2CallbackLogger` with every '%' doubled, FMI 3.0 as the plain message of
//!   `fmi3LogMessageCallback`.

use std::ffi::{c_void, CString};

/// The status a message is logged with (`fmi2Status`/`fmi3Status` share these values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    Ok = 0,
    Warning = 1,
    Error = 3,
}

/// Delivers one message to the importer: `emit(sink, instance, severity, category,
/// message)`. Each FMI layer writes one (it knows its callback's C signature).
pub type Emit = unsafe fn(&Sink, &CString, Severity, &str, &str);

/// The importer's logger callback, type-erased, and its environment pointer.
#[derive(Debug, Clone, Copy)]
pub struct Sink {
    pub emit: Emit,
    /// The importer's callback (a C function pointer), for `emit` to call.
    pub callback: *const c_void,
    /// `componentEnvironment` / `instanceEnvironment`, handed back to the callback.
    pub env: *mut c_void,
}

/// A log category declared in `modelDescription.xml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Category {
    pub name: &'static str,
    pub description: &'static str,
}

/// The categories every FMU of this crate declares (index = bit in the mask).
pub const CATEGORIES: [Category; 4] = [
    Category {
        name: "logEvents",
        description: "Debug: state transitions and per-phase summaries",
    },
    Category {
        name: "logStatusWarning",
        description: "Warnings (always on): e.g. theory conditions that fail but let the model run",
    },
    Category {
        name: "logStatusError",
        description: "Errors (always on): why a function returned fmi2Error / fmi3Error",
    },
    Category {
        name: "logDesign",
        description: "Debug: every value of the offline design and the theory report",
    },
];

pub const EVENTS: usize = 0;
pub const WARNING: usize = 1;
pub const ERROR: usize = 2;
pub const DESIGN: usize = 3;

/// The importer's logger, the instance name and the debug settings.
#[derive(Debug, Clone)]
pub struct Logger {
    sink: Option<Sink>,
    instance: CString,
    debug_on: bool,
    mask: u32,
}

// SAFETY: the environment pointer is only handed back to the importer's own callback.
unsafe impl Send for Logger {}

/// Escape '%' for use as a printf format (FMI 2.0); drop interior NUL bytes.
pub fn printf_safe(message: &str) -> CString {
    c_string(&message.replace('%', "%%"))
}

/// `message` as a C string, interior NUL bytes dropped.
pub fn c_string(message: &str) -> CString {
    let s: String = message.chars().filter(|&c| c != '\0').collect();
    CString::new(s).unwrap_or_default()
}

impl Logger {
    pub fn new(sink: Option<Sink>, instance: &str, debug_on: bool) -> Logger {
        Logger {
            sink,
            instance: CString::new(instance.replace('\0', "")).unwrap_or_default(),
            debug_on,
            mask: u32::MAX,
        }
    }

    /// A logger that drops everything (no callback given).
    pub fn silent(instance: &str) -> Logger {
        Logger::new(None, instance, false)
    }

    pub fn instance_name(&self) -> &str {
        self.instance.to_str().unwrap_or("")
    }

    /// `fmi2SetDebugLogging`: `categories` empty means all categories. Returns the
    /// first unknown category name, if any (nothing is changed then).
    pub fn set_debug(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.debug_on = on;
            self.mask = u32::MAX;
            return Ok(());
        }
        let mut bits = 0u32;
        for c in categories {
            match CATEGORIES.iter().position(|k| k.name == c) {
                Some(i) => bits |= 1 << i,
                None => return Err(c.clone()),
            }
        }
        if on {
            if !self.debug_on {
                self.mask = 0;
            }
            self.debug_on = true;
            self.mask |= bits;
        } else {
            self.mask &= !bits;
        }
        Ok(())
    }

    /// Would a message of this category reach the importer?
    pub fn enabled(&self, category: usize) -> bool {
        self.sink.is_some()
            && (category == ERROR
                || category == WARNING
                || (self.debug_on && self.mask & (1 << category) != 0))
    }

    fn emit(&self, severity: Severity, category: usize, message: &str) {
        if !self.enabled(category) {
            return;
        }
        if let Some(sink) = &self.sink {
            // SAFETY: the importer gave this callback for this instance; the FMI layer's
            // `emit` matches its C signature.
            unsafe {
                (sink.emit)(
                    sink,
                    &self.instance,
                    severity,
                    CATEGORIES[category].name,
                    message,
                )
            };
        }
    }

    pub fn error(&self, message: &str) {
        self.emit(Severity::Error, ERROR, message);
    }

    pub fn warning(&self, message: &str) {
        self.emit(Severity::Warning, WARNING, message);
    }

    /// A debug message of `category` ([`EVENTS`] or [`DESIGN`]).
    pub fn debug(&self, category: usize, message: &str) {
        self.emit(Severity::Ok, category, message);
    }
}
