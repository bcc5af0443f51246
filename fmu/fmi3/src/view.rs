//! The FMI 3.0 view of the variable table: value references (0 is the independent
//! variable `time`; the Float64 rows follow from 1 in table order, then the Integer
//! rows), the row behind a value reference and a row's FMI 3.0 type. The instance
//! ([`crate::instance`]) and `modelDescription.xml` ([`crate::xml`]) both read it.

use uav_erg_fmu_common::{Kind, Model, Standard, Variable};

/// The FMI 3.0 type of a row.
pub fn type_name(v: &Variable) -> &'static str {
    match (v.kind, v.structural_max.is_some()) {
        (Kind::Float64, _) => "Float64",
        (Kind::Int32, false) => "Int32",
        (Kind::Int32, true) => "UInt64",
    }
}

/// What a value reference names.
#[derive(Debug, Clone, Copy)]
pub enum Slot {
    Time,
    Real(&'static Variable),
    Int(&'static Variable),
}

/// The value reference of the independent variable `time`.
pub const TIME_VR: u32 = 0;

/// The FMI 3.0 value reference of a row.
pub fn vr_of<M: Model>(v: &Variable) -> u32 {
    match v.kind {
        Kind::Float64 => 1 + v.vr,
        Kind::Int32 => 1 + M::REALS.len() as u32 + v.vr,
    }
}

/// The row (or `time`) behind an FMI 3.0 value reference.
pub fn resolve<M: Model>(vr: u32) -> Option<Slot> {
    let nr = M::REALS.len() as u32;
    let slot = match vr {
        TIME_VR => return Some(Slot::Time),
        v if v <= nr => Slot::Real(&M::REALS[(v - 1) as usize]),
        v => Slot::Int(M::INTEGERS.get((v - 1 - nr) as usize)?),
    };
    match slot {
        Slot::Real(v) | Slot::Int(v) if !v.in_standard(Standard::Fmi3) => None,
        s => Some(s),
    }
}
