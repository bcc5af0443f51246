//! `modelDescription.xml` and the GUID, generated from a model's variable table.
//!
//! Decisions:
//! - The GUID is a hash (two FNV-1a 64 passes) of the identifier, the version and
//!   every attribute of every variable: it changes exactly when the interface does,
//!   and the XML is reproducible (no generation date).
//! - ModelStructure: every output is listed in `Outputs` with the inputs it depends
//!   on *directly* (within the same communication point); the models declare that
//!   list (`dependencies=""` for outputs computed inside `fmi2DoStep` from held
//!   inputs). Outputs are `initial="calculated"`, so they are also
//!   `InitialUnknowns`, without a `dependencies` attribute ("depends on all
//!   knowns"): their initial values come from the parameters and the initial inputs.

use crate::logger::CATEGORIES;
use crate::model::Model;
use crate::variable::{Causality, Kind, Standard, Variability, Variable};
use std::fmt::Write;
pub use uav_erg_fmu_common::xml::escape;
use uav_erg_fmu_common::xml::{token, units_used};

/// The model's GUID, `{8-4-4-4-12}` hex: a hash of every row's attributes.
pub fn guid<M: Model>() -> String {
    token::<M>("")
}

fn num(x: f64, kind: Kind) -> String {
    match kind {
        Kind::Float64 => format!("{x}"),
        Kind::Int32 => format!("{}", x as i64),
    }
}

/// Generate `modelDescription.xml`. `output_dependencies` gives, for each output, the
/// names of the inputs it depends on directly (empty: none). Fails on a unit that is
/// not defined or a dependency that is not an input.
pub fn model_description<M: Model>(
    output_dependencies: impl Fn(&Variable) -> Vec<&'static str>,
) -> Result<String, String> {
    let info = M::INFO;
    let vars: Vec<&Variable> = M::REALS
        .iter()
        .chain(M::INTEGERS)
        .filter(|v| v.in_standard(Standard::Fmi2))
        .collect();
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{guid}" description="{d}" generationTool="uav-erg-fmu {v}" version="{v}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        id = info.identifier,
        guid = guid::<M>(),
        d = escape(info.description),
        v = info.version
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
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
        let _ = writeln!(
            w,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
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
    for (i, v) in vars.iter().enumerate() {
        let causality = match v.causality {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        };
        let variability = match v.variability {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        };
        let _ = writeln!(w, "    <!-- index {} -->", i + 1);
        let _ = writeln!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{}" causality="{causality}" variability="{variability}" description="{}">"#,
            escape(v.name),
            v.vr,
            escape(v.description)
        );
        let tag = match v.kind {
            Kind::Float64 => "Real",
            Kind::Int32 => "Integer",
        };
        let mut attrs = String::new();
        if !v.unit.is_empty() {
            let _ = write!(attrs, r#" unit="{}""#, escape(v.unit));
        }
        if let Some(m) = v.min {
            let _ = write!(attrs, r#" min="{}""#, num(m, v.kind));
        }
        if let Some(m) = v.max {
            let _ = write!(attrs, r#" max="{}""#, num(m, v.kind));
        }
        if let Some(s) = v.start {
            let _ = write!(attrs, r#" start="{}""#, num(s, v.kind));
        }
        let _ = writeln!(w, "      <{tag}{attrs}/>");
        let _ = writeln!(w, "    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let index_of = |name: &str| vars.iter().position(|v| v.name == name).map(|i| i + 1);
    let outputs: Vec<(usize, &&Variable)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .collect();
    let _ = writeln!(w, "    <Outputs>");
    for (i, v) in &outputs {
        let mut deps = Vec::new();
        for d in output_dependencies(v) {
            match index_of(d) {
                Some(k) if vars[k - 1].causality == Causality::Input => deps.push(k.to_string()),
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
            r#"      <Unknown index="{}" dependencies="{}"/>"#,
            i + 1,
            deps.join(" ")
        );
    }
    let _ = writeln!(w, "    </Outputs>");
    let _ = writeln!(w, "    <InitialUnknowns>");
    for (i, _) in &outputs {
        let _ = writeln!(w, r#"      <Unknown index="{}"/>"#, i + 1);
    }
    let _ = writeln!(w, "    </InitialUnknowns>");
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    Ok(x)
}
