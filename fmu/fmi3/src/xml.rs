//! The FMI 3.0 `modelDescription.xml` and instantiation token, generated from the same
//! variable table as the FMI 2.0 one.
//!
//! Decisions:
//! - The token hashes the same row attributes as the FMI 2.0 GUID, salted with
//!   "fmi3", so the two FMUs of one model never accept each other's token.
//! - Variables: `time` (independent, value reference 0), then the FMI 3.0 view of
//!   the table (see [`crate::view`] for the value references). Structural
//!   parameters are `UInt64` `structuralParameter`s; arrays have a `Dimension` that
//!   names their structural parameter, and a fixed second one when they are
//!   matrices.
//! - Units as in FMI 2.0 (the same definitions); `rad` and `rad/s` carry the display
//!   unit `deg` / `deg/s`, and every variable in those units names it.
//! - ModelStructure: every output is an `Output` with the inputs it depends on
//!   directly (the model's list, as for FMI 2.0) and an `InitialUnknown` that depends
//!   on all knowns (no `dependencies` attribute).

use crate::view::{type_name, vr_of, TIME_VR};
use std::fmt::Write;
use uav_erg_fmu_common::logger::CATEGORIES;
use uav_erg_fmu_common::xml::{escape, units_used};
use uav_erg_fmu_common::{Causality, Kind, Model, Standard, Variability, Variable};

/// The model's instantiation token, `{8-4-4-4-12}` hex.
pub fn token<M: Model>() -> String {
    uav_erg_fmu_common::xml::token::<M>("fmi3|")
}

/// The display unit a unit gets: (unit, display unit, factor display/unit).
const DISPLAY_UNITS: &[(&str, &str, f64)] = &[
    ("rad", "deg", 180.0 / std::f64::consts::PI),
    ("rad/s", "deg/s", 180.0 / std::f64::consts::PI),
];

fn num(x: f64, kind: Kind) -> String {
    match kind {
        Kind::Float64 => format!("{x}"),
        Kind::Int32 => format!("{}", x as i64),
    }
}

/// The rows of the FMI 3.0 view, in table order.
pub fn variables<M: Model>() -> Vec<&'static Variable> {
    M::REALS
        .iter()
        .chain(M::INTEGERS)
        .filter(|v| v.in_standard(Standard::Fmi3))
        .collect()
}

/// Generate the FMI 3.0 `modelDescription.xml`. `output_dependencies` as for FMI 2.0.
pub fn model_description<M: Model>(
    output_dependencies: impl Fn(&Variable) -> Vec<&'static str>,
) -> Result<String, String> {
    let info = M::INFO;
    let vars = variables::<M>();
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{id}" instantiationToken="{tok}" description="{d}" generationTool="uav-erg-fmu {v}" version="{v}" variableNamingConvention="flat">"#,
        id = info.identifier,
        tok = token::<M>(),
        d = escape(info.description),
        v = info.version
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false"/>"#,
        info.identifier
    );
    let used = units_used(&vars)?;
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in used {
        let mut base = String::new();
        for (name, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("rad", u.rad)] {
            if e != 0 {
                let _ = write!(base, r#" {name}="{e}""#);
            }
        }
        if u.factor != 1.0 {
            let _ = write!(base, r#" factor="{}""#, u.factor);
        }
        let mut display = String::new();
        for (unit, d, f) in DISPLAY_UNITS {
            if *unit == u.name {
                let _ = write!(
                    display,
                    r#"<DisplayUnit name="{}" factor="{f}"/>"#,
                    escape(d)
                );
            }
        }
        let _ = writeln!(
            w,
            r#"    <Unit name="{}"><BaseUnit{base}/>{display}</Unit>"#,
            escape(u.name)
        );
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(w, "  <LogCategories>");
    for c in CATEGORIES {
        let _ = writeln!(
            w,
            r#"    <Category name="{}" description="{}"/>"#,
            c.name,
            escape(c.description)
        );
    }
    let _ = writeln!(w, "  </LogCategories>");
    let e = info.experiment;
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        e.start, e.stop, e.step
    );
    let _ = writeln!(w, "  <ModelVariables>");
    let _ = writeln!(
        w,
        r#"    <Float64 name="time" valueReference="{TIME_VR}" causality="independent" variability="continuous" unit="s" description="Simulation time"/>"#
    );
    let structural = |vr: u32| {
        M::INTEGERS
            .get(vr as usize)
            .filter(|v| v.structural_max.is_some())
    };
    for v in &vars {
        let causality = match (v.causality, v.structural_max.is_some()) {
            (_, true) => "structuralParameter",
            (Causality::Parameter, _) => "parameter",
            (Causality::Input, _) => "input",
            (Causality::Output, _) => "output",
        };
        let variability = match v.variability {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        };
        let mut attrs = String::new();
        if !v.unit.is_empty() {
            let _ = write!(attrs, r#" unit="{}""#, escape(v.unit));
            if let Some((_, d, _)) = DISPLAY_UNITS.iter().find(|(u, _, _)| *u == v.unit) {
                let _ = write!(attrs, r#" displayUnit="{d}""#);
            }
        }
        if let Some((lo, hi)) = v.bounds(Standard::Fmi3) {
            let _ = write!(
                attrs,
                r#" min="{}" max="{}""#,
                num(lo, v.kind),
                num(hi, v.kind)
            );
        }
        if v.array.is_some() {
            let s: Vec<String> = v.array_start.iter().map(|x| num(*x, v.kind)).collect();
            let _ = write!(attrs, r#" start="{}""#, s.join(" "));
        } else if let Some(s) = v.start {
            let _ = write!(attrs, r#" start="{}""#, num(s, v.kind));
        }
        let head = format!(
            r#"{} name="{}" valueReference="{}" causality="{causality}" variability="{variability}" description="{}"{attrs}"#,
            type_name(v),
            escape(v.name),
            vr_of::<M>(v),
            escape(v.description)
        );
        match v.array {
            None => {
                let _ = writeln!(w, "    <{head}/>");
            }
            Some(a) => {
                let Some(n) = structural(a.count) else {
                    return Err(format!(
                        "array `{}`: its dimension (Integer value reference {}) is not a structural parameter",
                        v.name, a.count
                    ));
                };
                let n0 = n.start.unwrap_or(0.0) as usize * a.width as usize;
                if v.array_start.len() != n0 {
                    return Err(format!(
                        "array `{}`: {} start values, but `{}` = {} rows of {} need {n0}",
                        v.name,
                        v.array_start.len(),
                        n.name,
                        n.start.unwrap_or(0.0),
                        a.width
                    ));
                }
                let _ = writeln!(w, "    <{head}>");
                let _ = writeln!(
                    w,
                    r#"      <Dimension valueReference="{}"/>"#,
                    vr_of::<M>(n)
                );
                if a.width != 1 {
                    let _ = writeln!(w, r#"      <Dimension start="{}"/>"#, a.width);
                }
                let _ = writeln!(w, "    </{}>", type_name(v));
            }
        }
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<&&Variable> = vars
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    for v in &outputs {
        let mut deps = Vec::new();
        for d in output_dependencies(v) {
            match vars.iter().find(|x| x.name == d) {
                Some(x) if x.causality == Causality::Input => deps.push(vr_of::<M>(x).to_string()),
                _ => {
                    return Err(format!(
                        "output `{}`: dependency `{d}` is not an input",
                        v.name
                    ))
                }
            }
        }
        let _ = writeln!(
            w,
            r#"    <Output valueReference="{}" dependencies="{}"/>"#,
            vr_of::<M>(v),
            deps.join(" ")
        );
    }
    for v in &outputs {
        let _ = writeln!(
            w,
            r#"    <InitialUnknown valueReference="{}"/>"#,
            vr_of::<M>(v)
        );
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    Ok(x)
}
