//! The SSP 1.0 system of the closed loop (`uav_erg_closed_loop.ssp`), generated from
//! the two variable tables: `SystemStructure.ssd` (the FMI 2.0 controller and plant,
//! their inputs and outputs as connectors, and the connections) and one parameter
//! set (`.ssv`) per component for the paper scenario.
//!
//! Decisions:
//! - Connections join variables of the same name: every plant output that is a
//!   controller input (the measured state p, v, q, omega) and every controller output
//!   that is a plant input (T, tau). The guidance reference r, phi stays unconnected
//!   (its start values are the paper's goal).
//! - Connectors: every output, and the inputs that are connected. An unconnected
//!   input (r, phi) is no connector: a master that drives every input connector
//!   (fmpy's `simulate_ssp` sets unconnected ones to 0.0 each step) would otherwise
//!   overwrite the goal with r = 0; it keeps its start value and can be set like a
//!   parameter in a parameter set (`.ssv`).
//! - The paper scenario is every parameter at its table start value (the tables'
//!   defaults are the paper scenario, `tests/tables.rs`), except a model's named
//!   overrides (the controller's `hold_until_measured = 1`, for masters without
//!   initial value propagation such as fmpy's `simulate_ssp`). One `.ssv` per component,
//!   bound in the component (`ssd:ParameterBindings`), with the variable names as the
//!   parameter names: the form libcosim reads; fmpy's `simulate_ssp` takes a
//!   parameter set whose names are prefixed by the component (`controller.kp`).
//! - FMI 2.0 FMUs: libcosim reads FMI 1.0/2.0 only.
//! - The default experiment is the paper's: 0 to 60 s, with the Open Simulation
//!   Platform annotation of a fixed 1 ms step.

use std::fmt::Write;
use std::path::Path;
use uav_erg_fmu_common::xml::escape;
use uav_erg_fmu_common::{Causality, Kind, Model, Standard, Variable};

/// A component of the system: its name in the SSD and its model.
pub struct Element {
    pub name: &'static str,
    pub identifier: &'static str,
    pub variables: Vec<&'static Variable>,
    /// Parameters whose paper value is not the table's start value: (name, value).
    pub overrides: &'static [(&'static str, f64)],
}

/// The element of model `M` named `name` (FMI 2.0 view of its table), with the
/// parameter `overrides` of the paper set.
pub fn element<M: Model>(name: &'static str, overrides: &'static [(&'static str, f64)]) -> Element {
    Element {
        name,
        identifier: M::INFO.identifier,
        overrides,
        variables: M::REALS
            .iter()
            .chain(M::INTEGERS)
            .filter(|v| v.in_standard(Standard::Fmi2))
            .collect(),
    }
}

/// `(start element, connector, end element)` for every output of one element that
/// is an input of the other, by name.
pub fn connections(elements: &[Element]) -> Vec<(&'static str, &'static str, &'static str)> {
    let mut out = Vec::new();
    for a in elements {
        for b in elements.iter().filter(|b| b.name != a.name) {
            for v in a
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Output)
            {
                if b.variables.iter().any(|w| {
                    w.name == v.name && w.causality == Causality::Input && w.kind == v.kind
                }) {
                    out.push((a.name, v.name, b.name));
                }
            }
        }
    }
    out
}

fn ssc_type(v: &Variable) -> &'static str {
    match v.kind {
        Kind::Float64 => "ssc:Real",
        Kind::Int32 => "ssc:Integer",
    }
}

/// The paper parameter set of an element: (variable, value) of every parameter.
fn paper_values(e: &Element) -> impl Iterator<Item = (&'static Variable, f64)> + '_ {
    e.variables
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
        .filter_map(|v| {
            let o = e.overrides.iter().find(|(n, _)| *n == v.name).map(|o| o.1);
            o.or(v.start).map(|s| (*v, s))
        })
}

/// The file name of an element's parameter set inside the SSP.
pub fn ssv_name(e: &Element) -> String {
    format!("resources/{}.paper.ssv", e.identifier)
}

/// `SystemStructure.ssd`.
pub fn ssd(name: &str, elements: &[Element], stop: f64, step: f64) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="{}" generationTool="uav-erg-fmu {}">"#,
        escape(name),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(w, r#"  <ssd:System name="{}">"#, escape(name));
    let _ = writeln!(w, "    <ssd:Elements>");
    let wired: Vec<(&str, &str)> = connections(elements)
        .into_iter()
        .map(|(_, c, b)| (b, c))
        .collect();
    for e in elements {
        let _ = writeln!(
            w,
            r#"      <ssd:Component name="{}" type="application/x-fmu-sharedlibrary" source="resources/{}.fmu">"#,
            e.name, e.identifier
        );
        let _ = writeln!(w, "        <ssd:Connectors>");
        for v in &e.variables {
            let kind = match v.causality {
                Causality::Input if wired.contains(&(e.name, v.name)) => "input",
                Causality::Output => "output",
                Causality::Input | Causality::Parameter => continue,
            };
            let _ = writeln!(
                w,
                r#"          <ssd:Connector name="{}" kind="{kind}"><{}/></ssd:Connector>"#,
                escape(v.name),
                ssc_type(v)
            );
        }
        let _ = writeln!(w, "        </ssd:Connectors>");
        let _ = writeln!(w, "        <ssd:ParameterBindings>");
        let _ = writeln!(
            w,
            r#"          <ssd:ParameterBinding source="{}"/>"#,
            ssv_name(e)
        );
        let _ = writeln!(w, "        </ssd:ParameterBindings>");
        let _ = writeln!(w, "      </ssd:Component>");
    }
    let _ = writeln!(w, "    </ssd:Elements>");
    let _ = writeln!(w, "    <ssd:Connections>");
    for (a, c, b) in connections(elements) {
        let _ = writeln!(
            w,
            r#"      <ssd:Connection startElement="{a}" startConnector="{c}" endElement="{b}" endConnector="{c}"/>"#
        );
    }
    let _ = writeln!(w, "    </ssd:Connections>");
    let _ = writeln!(w, "  </ssd:System>");
    let _ = writeln!(
        w,
        r#"  <ssd:DefaultExperiment startTime="0" stopTime="{stop}">"#
    );
    let _ = writeln!(w, "    <ssd:Annotations>");
    let _ = writeln!(
        w,
        r#"      <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{step}"/></osp:Algorithm></ssc:Annotation>"#
    );
    let _ = writeln!(w, "    </ssd:Annotations>");
    let _ = writeln!(w, "  </ssd:DefaultExperiment>");
    let _ = writeln!(w, "</ssd:SystemStructureDescription>");
    x
}

/// The paper-scenario parameter set of an element (`.ssv`).
pub fn ssv(e: &Element) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="paper">"#
    );
    let _ = writeln!(w, "  <ssv:Parameters>");
    for (v, s) in paper_values(e) {
        let value = match v.kind {
            Kind::Float64 => format!(r#"<ssv:Real value="{s:?}"/>"#),
            Kind::Int32 => format!(r#"<ssv:Integer value="{}"/>"#, s as i64),
        };
        let _ = writeln!(
            w,
            r#"    <ssv:Parameter name="{}">{value}</ssv:Parameter>"#,
            escape(v.name)
        );
    }
    let _ = writeln!(w, "  </ssv:Parameters>");
    let _ = writeln!(w, "</ssv:ParameterSet>");
    x
}

/// `OspSystemStructure.xml` for the Open Simulation Platform (libcosim's own
/// configuration format): the same elements, connections and paper parameters, the
/// FMUs named relative to the file (it sits beside the FMI 2.0 FMUs).
pub fn osp_system_structure(elements: &[Element], step: f64) -> String {
    let mut x = String::new();
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">"#
    );
    let _ = writeln!(w, "  <StartTime>0.0</StartTime>");
    let _ = writeln!(w, "  <BaseStepSize>{step}</BaseStepSize>");
    let _ = writeln!(w, "  <Algorithm>fixedStep</Algorithm>");
    let _ = writeln!(w, "  <Simulators>");
    for e in elements {
        let _ = writeln!(
            w,
            r#"    <Simulator name="{}" source="{}.fmu" stepSize="{step}">"#,
            e.name, e.identifier
        );
        let _ = writeln!(w, "      <InitialValues>");
        for (v, s) in paper_values(e) {
            let value = match v.kind {
                Kind::Float64 => format!(r#"<Real value="{s:?}"/>"#),
                Kind::Int32 => format!(r#"<Integer value="{}"/>"#, s as i64),
            };
            let _ = writeln!(
                w,
                r#"        <InitialValue variable="{}">{value}</InitialValue>"#,
                escape(v.name)
            );
        }
        let _ = writeln!(w, "      </InitialValues>");
        let _ = writeln!(w, "    </Simulator>");
    }
    let _ = writeln!(w, "  </Simulators>");
    let _ = writeln!(w, "  <Connections>");
    for (a, c, b) in connections(elements) {
        let _ = writeln!(
            w,
            r#"    <VariableConnection><Variable simulator="{a}" name="{c}"/><Variable simulator="{b}" name="{c}"/></VariableConnection>"#
        );
    }
    let _ = writeln!(w, "  </Connections>");
    let _ = writeln!(w, "</OspSystemStructure>");
    x
}

/// Write `dir/SystemStructure.ssd` and `dir/resources/*.ssv` (the build adds the
/// FMUs under `dir/resources/` and zips `dir`).
pub fn write_dir(
    dir: &Path,
    name: &str,
    elements: &[Element],
    stop: f64,
    step: f64,
) -> Result<(), String> {
    let res = dir.join("resources");
    std::fs::create_dir_all(&res).map_err(|e| format!("{}: {e}", res.display()))?;
    let p = dir.join("SystemStructure.ssd");
    std::fs::write(&p, ssd(name, elements, stop, step))
        .map_err(|e| format!("{}: {e}", p.display()))?;
    for e in elements {
        let p = dir.join(ssv_name(e));
        std::fs::write(&p, ssv(e)).map_err(|err| format!("{}: {err}", p.display()))?;
    }
    Ok(())
}
