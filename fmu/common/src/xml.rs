//! What both `modelDescription.xml` generators share: the unit definitions, XML
//! escaping and the GUID / instantiation token.

use crate::model::Model;
use crate::variable::Variable;

fn fnv(seed: u64, data: &[u8]) -> u64 {
    let mut h = seed;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Every attribute of a row (both standards' GUIDs hash it).
pub fn describe(v: &Variable) -> String {
    format!(
        "{}|{}|{:?}|{:?}|{:?}|{}|{:?}|{:?}|{:?}|{}|{:?}|{:?}|{:?}|{:?}",
        v.name,
        v.vr,
        v.kind,
        v.causality,
        v.variability,
        v.unit,
        v.start.map(f64::to_bits),
        v.min.map(f64::to_bits),
        v.max.map(f64::to_bits),
        v.description,
        v.array,
        v.array_start
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>(),
        v.element_of,
        v.structural_max.map(f64::to_bits)
    )
}

/// A GUID-shaped token, `{8-4-4-4-12}` hex: two FNV-1a 64 hashes of `salt`, the
/// identifier, the version and every attribute of every row. It changes exactly when
/// the interface does, and is reproducible (no generation date).
pub fn token<M: Model>(salt: &str) -> String {
    let mut text = format!("{salt}{}|{}|", M::INFO.identifier, M::INFO.version);
    for v in M::REALS.iter().chain(M::INTEGERS) {
        text.push_str(&describe(v));
        text.push('\n');
    }
    let a = fnv(0xcbf2_9ce4_8422_2325, text.as_bytes());
    let b = fnv(0x8422_2325_cbf2_9ce4, text.as_bytes());
    let x = format!("{a:016x}{b:016x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &x[0..8],
        &x[8..12],
        &x[12..16],
        &x[16..20],
        &x[20..32]
    )
}

/// A unit of UnitDefinitions: SI base exponents (kg, m, s, rad) and a factor.
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    pub factor: f64,
}

pub const UNITS: &[UnitDef] = &[
    UnitDef {
        name: "m",
        kg: 0,
        m: 1,
        s: 0,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "m/s",
        kg: 0,
        m: 1,
        s: -1,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "m/s2",
        kg: 0,
        m: 1,
        s: -2,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "kg",
        kg: 1,
        m: 0,
        s: 0,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "kg.m2",
        kg: 1,
        m: 2,
        s: 0,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "N",
        kg: 1,
        m: 1,
        s: -2,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "N.m",
        kg: 1,
        m: 2,
        s: -2,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "N.m.s",
        kg: 1,
        m: 2,
        s: -1,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "1/s",
        kg: 0,
        m: 0,
        s: -1,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "1/s2",
        kg: 0,
        m: 0,
        s: -2,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "rad",
        kg: 0,
        m: 0,
        s: 0,
        rad: 1,
        factor: 1.0,
    },
    UnitDef {
        name: "rad/s",
        kg: 0,
        m: 0,
        s: -1,
        rad: 1,
        factor: 1.0,
    },
    UnitDef {
        name: "N.s2/rad2",
        kg: 1,
        m: 1,
        s: 0,
        rad: -2,
        factor: 1.0,
    },
    UnitDef {
        name: "N.m.s2/rad2",
        kg: 1,
        m: 2,
        s: 0,
        rad: -2,
        factor: 1.0,
    },
    UnitDef {
        name: "kg/rad",
        kg: 1,
        m: 0,
        s: 0,
        rad: -1,
        factor: 1.0,
    },
    UnitDef {
        name: "kg/m",
        kg: 1,
        m: -1,
        s: 0,
        rad: 0,
        factor: 1.0,
    },
    UnitDef {
        name: "deg",
        kg: 0,
        m: 0,
        s: 0,
        rad: 1,
        factor: std::f64::consts::PI / 180.0,
    },
];

/// Escape text for an XML attribute.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The units the rows use, in the order of [`UNITS`]; fails on a unit not defined.
pub fn units_used(vars: &[&Variable]) -> Result<Vec<&'static UnitDef>, String> {
    for v in vars {
        if !v.unit.is_empty() && !UNITS.iter().any(|u| u.name == v.unit) {
            return Err(format!(
                "variable `{}`: unit `{}` is not defined",
                v.name, v.unit
            ));
        }
    }
    Ok(UNITS
        .iter()
        .filter(|u| vars.iter().any(|v| v.unit == u.name))
        .collect())
}
