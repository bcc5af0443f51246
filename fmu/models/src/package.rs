//! The files of an FMU besides its binary: `modelDescription.xml` and
//! `documentation/index.html`, both generated from the model's variable table.

use std::fmt::Write;
use std::path::Path;
use uav_erg_fmi2::xml::{escape, guid, model_description};
use uav_erg_fmi2::{Causality, Model, Variable};

/// Direct input dependencies of the outputs of both models: none. The controller
/// computes its outputs inside `fmi2DoStep` from the inputs held at the step's start
/// (a sampled controller); the plant's outputs are its state.
pub fn no_direct_feedthrough(_output: &Variable) -> Vec<&'static str> {
    Vec::new()
}

/// `modelDescription.xml` of model `M`.
pub fn model_description_of<M: Model>() -> Result<String, String> {
    model_description::<M>(no_direct_feedthrough)
}

/// `documentation/index.html`: the model's hand-written page and the variable table.
pub fn documentation_of<M: Model>() -> String {
    let info = M::INFO;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}\
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}\
code{{background:#f4f4f4}}</style></head><body>\n<h1>{id} {v}</h1>\n<p>{d}</p>\n<p>FMI 2.0 co-simulation, GUID <code>{g}</code>.</p>\n",
        id = info.identifier,
        v = info.version,
        d = escape(info.description),
        g = guid::<M>()
    );
    h.push_str(&M::documentation());
    h.push_str("\n<h2>Variables</h2>\n<table><tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n");
    for v in M::REALS.iter().chain(M::INTEGERS) {
        let causality = match v.causality {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        };
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{causality}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(v.name),
            v.kind,
            escape(v.unit),
            v.start.map_or(String::new(), |s| format!("{s}")),
            escape(v.description)
        );
    }
    h.push_str("</table>\n</body></html>\n");
    h
}

/// Write `dir/modelDescription.xml` and `dir/documentation/index.html`.
pub fn write_dir<M: Model>(dir: &Path) -> Result<(), String> {
    let xml = model_description_of::<M>()?;
    let doc_dir = dir.join("documentation");
    std::fs::create_dir_all(&doc_dir).map_err(|e| format!("{}: {e}", doc_dir.display()))?;
    let md = dir.join("modelDescription.xml");
    std::fs::write(&md, xml).map_err(|e| format!("{}: {e}", md.display()))?;
    let idx = doc_dir.join("index.html");
    std::fs::write(&idx, documentation_of::<M>()).map_err(|e| format!("{}: {e}", idx.display()))
}
