//! The files of an FMU besides its binary: `modelDescription.xml` and
//! `documentation/index.html`, both generated from the model's variable table, for
//! FMI 2.0 and FMI 3.0.

use std::fmt::Write;
use std::path::Path;
use uav_erg_fmi2::xml::{guid, model_description};
use uav_erg_fmu_common::xml::escape;
use uav_erg_fmu_common::{Causality, Model, Standard, Variable};

/// Direct input dependencies of the outputs of both models: none. The controller
/// computes its outputs inside `fmi2DoStep` from the inputs held at the step's start
/// (a sampled controller); the plant's outputs are its state.
pub fn no_direct_feedthrough(_output: &Variable) -> Vec<&'static str> {
    Vec::new()
}

/// The FMI 2.0 `modelDescription.xml` of model `M`.
pub fn model_description_of<M: Model>() -> Result<String, String> {
    model_description::<M>(no_direct_feedthrough)
}

/// The FMI 3.0 `modelDescription.xml` of model `M`.
pub fn model_description3_of<M: Model>() -> Result<String, String> {
    uav_erg_fmi3::xml::model_description::<M>(no_direct_feedthrough)
}

/// `documentation/index.html`: the model's hand-written page and the variable table.
pub fn documentation_of<M: Model>(std: Standard) -> String {
    let info = M::INFO;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}\
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}\
code{{background:#f4f4f4}}</style></head><body>\n<h1>{id} {v}</h1>\n<p>{d}</p>\n<p>{s} co-simulation, {k} <code>{g}</code>.</p>\n",
        id = info.identifier,
        v = info.version,
        d = escape(info.description),
        s = match std {
            Standard::Fmi2 => "FMI 2.0",
            Standard::Fmi3 => "FMI 3.0",
        },
        k = match std {
            Standard::Fmi2 => "GUID",
            Standard::Fmi3 => "instantiation token",
        },
        g = match std {
            Standard::Fmi2 => guid::<M>(),
            Standard::Fmi3 => uav_erg_fmi3::xml::token::<M>(),
        }
    );
    h.push_str(&M::documentation());
    h.push_str("\n<h2>Variables</h2>\n<table><tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in M::REALS
        .iter()
        .chain(M::INTEGERS)
        .filter(|v| v.in_standard(std))
    {
        let causality = match (v.causality, std, v.structural_max.is_some()) {
            (_, Standard::Fmi3, true) => "structural parameter",
            (Causality::Parameter, ..) => "parameter",
            (Causality::Input, ..) => "input",
            (Causality::Output, ..) => "output",
        };
        let ty = match std {
            Standard::Fmi2 => match v.kind {
                uav_erg_fmu_common::Kind::Float64 => "Real".to_string(),
                uav_erg_fmu_common::Kind::Int32 => "Integer".to_string(),
            },
            Standard::Fmi3 => {
                let t = uav_erg_fmi3::view::type_name(v);
                match v.array {
                    Some(a) if a.width > 1 => {
                        let n = M::INTEGERS[a.count as usize].name;
                        format!("{t}[{n}][{}]", a.width)
                    }
                    Some(a) => format!("{t}[{}]", M::INTEGERS[a.count as usize].name),
                    None => t.to_string(),
                }
            }
        };
        let start = match (v.array, v.start) {
            (Some(_), _) => format!("{:?}", v.array_start),
            (None, Some(s)) => format!("{s}"),
            (None, None) => String::new(),
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{causality}</td><td>{ty}</td><td>{}</td><td>{start}</td><td>{}</td></tr>",
            escape(v.name),
            escape(v.unit),
            escape(v.description)
        );
    }
    h.push_str("</table>\n</body></html>\n");
    h
}

/// Write `dir/modelDescription.xml` and `dir/documentation/index.html` for `std`.
pub fn write_dir<M: Model>(dir: &Path, std: Standard) -> Result<(), String> {
    let xml = match std {
        Standard::Fmi2 => model_description_of::<M>()?,
        Standard::Fmi3 => model_description3_of::<M>()?,
    };
    let doc_dir = dir.join("documentation");
    std::fs::create_dir_all(&doc_dir).map_err(|e| format!("{}: {e}", doc_dir.display()))?;
    let md = dir.join("modelDescription.xml");
    std::fs::write(&md, xml).map_err(|e| format!("{}: {e}", md.display()))?;
    let idx = doc_dir.join("index.html");
    std::fs::write(&idx, documentation_of::<M>(std)).map_err(|e| format!("{}: {e}", idx.display()))
}
