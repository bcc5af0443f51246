//! The core's types as Python classes: `Scenario`, `Design`, `Governor` and the
//! `StepOutput` of one ERG sample. Thin wrappers: every computation is the core's.
//!
//! Conventions are the core's (SPEC): z-down world, FRD body, Hamilton quaternion
//! scalar first, body -> world; angles in radians (`phi`, `theta`), SI units.
//! A state is 13 numbers `p(3), v(3), q(4: w, x, y, z), omega(3)` (the order of the
//! trajectory columns) or a mapping with keys `p`, `v`, `q`, `omega`.

use crate::error;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyMapping};
use uav_erg::erg::{Active, Reference};
use uav_erg::model::State;
use uav_erg_harness::report::DesignReport;

/// `json.loads(text)`: the binding hands Python the same JSON the CLI writes.
pub fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

fn json_err(e: serde_json::Error) -> PyErr {
    error::harness(e.into())
}

/// A flight scenario (`scenarios/*.toml`), validated as the CLI validates it.
#[pyclass(module = "uav_erg", frozen)]
#[derive(Clone)]
pub struct Scenario {
    pub inner: uav_erg::scenario::Scenario,
}

#[pymethods]
impl Scenario {
    /// Read and validate a TOML scenario file (errors as `uav-erg fly FILE` reports them).
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Scenario> {
        uav_erg::scenario::Scenario::from_file(&path)
            .map(|inner| Scenario { inner })
            .map_err(error::param)
    }

    /// Parse and validate TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Scenario> {
        uav_erg::scenario::Scenario::from_toml(text)
            .map(|inner| Scenario { inner })
            .map_err(error::param)
    }

    /// A scenario from a dict with the TOML file's keys (`to_dict()`'s form). The dict
    /// is written as TOML and parsed by the same code as a file, so the same rules hold.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Scenario> {
        let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        let mut value: serde_json::Value = serde_json::from_str(&text).map_err(json_err)?;
        drop_nulls(&mut value);
        let toml_text = toml::to_string(&value).map_err(|e| {
            error::param(uav_erg::ParamError::Scenario(format!(
                "the dict cannot be written as TOML: {e}"
            )))
        })?;
        Scenario::from_toml(&toml_text)
    }

    /// The paper's section 6 example (`scenarios/paper.toml`).
    #[staticmethod]
    fn paper() -> Scenario {
        Scenario {
            inner: uav_erg::scenario::Scenario::paper(),
        }
    }

    /// This scenario flown with the margins `dsm` ("lyapunov" or "trajectory") and the
    /// step rule `step_rule` ("field", the default, or "verified_jump", trajectory
    /// margins only): the kappas, horizon_s and kappa_terminal are this scenario's if
    /// it already uses `dsm`, else that kind's defaults (`default_kappas(dsm)`; the
    /// kinds' kappas have different units). Everything else is kept.
    #[pyo3(signature = (dsm, step_rule="field"))]
    fn with_margins(&self, dsm: &str, step_rule: &str) -> PyResult<Scenario> {
        let dsm = dsm_of(dsm)?;
        let rule: uav_erg::params::StepRule = serde_json::from_value(serde_json::Value::String(
            step_rule.to_string(),
        ))
        .map_err(|_| {
            error::invalid(
                "step_rule",
                format!("{step_rule:?}"),
                "must be \"field\" or \"verified_jump\" (erg.step_rule)",
            )
        })?;
        let mut inner = self.inner.clone();
        inner.erg = inner.erg.for_margins(dsm, rule);
        inner.params().validated().map_err(error::param)?;
        Ok(Scenario { inner })
    }

    /// The scenario as a dict (the TOML file's keys).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &serde_json::to_string(&self.inner).map_err(json_err)?)
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s
    }

    /// The initial state, 13 numbers (p, v, q scalar first, omega).
    fn initial_state(&self) -> Vec<f64> {
        state_to_vec(&self.inner.initial_state())
    }

    /// The reference (r, phi \[rad\]) that holds at time t.
    fn reference_at(&self, t: f64) -> ([f64; 3], f64) {
        let r = self.inner.reference_at(t);
        (r.r.into(), r.phi)
    }

    /// The vehicle's bounding radius \[m\] (walls and spheres are inflated by it).
    #[getter]
    fn bounding_radius(&self) -> f64 {
        self.inner.vehicle.shape.bounding_radius()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, duration_s={}, walls={}, spheres={}, references={})",
            self.inner.name,
            self.inner.duration_s,
            self.inner.walls.len(),
            self.inner.spheres.len(),
            self.inner.references.len()
        )
    }
}

/// None (JSON null) means "not given": TOML has no null, and an absent key is an
/// optional field's default.
fn drop_nulls(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|_, x| !x.is_null());
            m.values_mut().for_each(drop_nulls);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_nulls),
        _ => {}
    }
}

/// The offline design of a scenario and its theory report.
#[pyclass(module = "uav_erg", frozen)]
pub struct Design {
    pub report: DesignReport,
}

#[pymethods]
impl Design {
    /// Run the offline design (errors as `uav-erg design` reports them). The initial
    /// condition (eq. 56) is part of the report, not an error here (as in the CLI).
    /// `strict=True` refuses (ValueError) a design whose guarantee table (the report's
    /// `guarantees`) has a row not covered, as `uav-erg design --strict` does. `plant`:
    /// the plant the design is for, as `uav-erg design --plant` (the plant flown is the
    /// plant certified): "quadrotor" declares the rotors (certificate on the rotor
    /// model, T_max capped at what they produce), "ideal" (the default, as `flight`'s)
    /// and "rapier" the rigid body. `uav_erg.rotorpy.ERGController` designs for
    /// "quadrotor": RotorPy's `Multirotor` is a vehicle with rotors.
    #[new]
    #[pyo3(signature = (scenario, strict = false, plant = "ideal"))]
    fn new(scenario: &Scenario, strict: bool, plant: &str) -> PyResult<Design> {
        let kind = crate::plant::plant_kind(plant)?;
        let report = DesignReport::for_plant(scenario.inner.clone(), kind).map_err(error::param)?;
        if strict {
            let line = uav_erg_harness::coverage::not_covered_line(&report.guarantees());
            if !line.is_empty() {
                return Err(error::param(uav_erg::ParamError::Invalid {
                    field: "strict".into(),
                    value: format!("not covered: {line}"),
                    rule: "every guarantee row must be proved or sampled",
                }));
            }
        }
        Ok(Design { report })
    }

    /// The theory report as a dict: `uav-erg design --json`'s keys.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(
            py,
            &serde_json::to_string(&self.report.json()).map_err(json_err)?,
        )
    }

    /// The theory report as text (`uav-erg design`).
    fn text(&self) -> String {
        self.report.text()
    }

    /// Every theory condition holds.
    #[getter]
    fn all_conditions_hold(&self) -> bool {
        self.report.design.all_hold()
    }

    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.report.scenario.clone(),
        }
    }
}

/// The unit-norm tolerance of a quaternion handed in: larger deviations are errors
/// (the core takes q as a unit quaternion; it is used as given, not renormalized,
/// so that a state the core produced goes back in bit for bit).
pub const UNIT_TOL: f64 = 1e-6;

/// A state from 13 numbers or a mapping {p, v, q, omega}.
pub fn state_from(obj: &Bound<'_, PyAny>) -> PyResult<State> {
    const FORM: &str = "a state is 13 finite numbers p(3), v(3), q(4, scalar first), omega(3) or a mapping with keys p, v, q, omega";
    let x: Vec<f64> = if let Ok(m) = obj.cast::<PyMapping>() {
        let mut x = Vec::with_capacity(13);
        for (key, n) in [("p", 3), ("v", 3), ("q", 4), ("omega", 3)] {
            let part: Vec<f64> = m.get_item(key).and_then(|v| v.extract()).map_err(|_| {
                error::invalid(&format!("state.{key}"), "missing or not numbers", FORM)
            })?;
            if part.len() != n {
                return Err(error::invalid(
                    &format!("state.{key}"),
                    format!("{} numbers", part.len()),
                    FORM,
                ));
            }
            x.extend(part);
        }
        x
    } else {
        obj.extract().map_err(|_| {
            error::invalid(
                "state",
                obj.repr().map_or("?".into(), |r| r.to_string()),
                FORM,
            )
        })?
    };
    if x.len() != 13 {
        return Err(error::invalid(
            "state",
            format!("{} numbers", x.len()),
            FORM,
        ));
    }
    if !x.iter().all(|v| v.is_finite()) {
        return Err(error::invalid("state", format!("{x:?}"), FORM));
    }
    let q = Quaternion::new(x[6], x[7], x[8], x[9]);
    if (q.norm() - 1.0).abs() > UNIT_TOL {
        return Err(error::invalid(
            "state.q",
            format!("{:?} (|q| = {})", [x[6], x[7], x[8], x[9]], q.norm()),
            "must be a unit quaternion (| |q| - 1 | <= 1e-6), scalar first",
        ));
    }
    Ok(State {
        p: Vector3::new(x[0], x[1], x[2]),
        v: Vector3::new(x[3], x[4], x[5]),
        q: UnitQuaternion::new_unchecked(q),
        omega: Vector3::new(x[10], x[11], x[12]),
    })
}

pub fn state_to_vec(x: &State) -> Vec<f64> {
    let q = x.q.quaternion();
    vec![
        x.p.x, x.p.y, x.p.z, x.v.x, x.v.y, x.v.z, q.w, q.i, q.j, q.k, x.omega.x, x.omega.y,
        x.omega.z,
    ]
}

fn vec3(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Vector3<f64>> {
    let a: Vec<f64> = v
        .extract()
        .map_err(|_| error::invalid(name, "not numbers", "must be 3 finite numbers"))?;
    if a.len() != 3 || !a.iter().all(|x| x.is_finite()) {
        return Err(error::invalid(
            name,
            format!("{a:?}"),
            "must be 3 finite numbers",
        ));
    }
    Ok(Vector3::new(a[0], a[1], a[2]))
}

fn active_name(a: Active) -> String {
    match a {
        Active::Attitude => "attitude".into(),
        Active::Torque => "torque".into(),
        Active::Thrust => "thrust".into(),
        Active::Terminal => "terminal".into(),
        Active::Wall(i) => format!("wall[{i}]"),
        Active::Sphere(j) => format!("sphere[{j}]"),
    }
}

/// One ERG sample: the command for now, the applied reference it used, the margins.
#[pyclass(module = "uav_erg", frozen, get_all)]
pub struct StepOutput {
    /// Thrust T \[N\] and body torque tau [N m] (FRD) to apply now.
    pub thrust: f64,
    pub torque: (f64, f64, f64),
    /// The applied reference (w \[m\], theta \[rad\]) this sample's control used.
    pub w: (f64, f64, f64),
    pub theta: f64,
    /// Delta_w, Delta_theta (eq. 30), >= 0.
    pub delta_w: f64,
    pub delta_theta: f64,
    /// The attitude error alpha~ \[rad\].
    pub alpha_err: f64,
    /// The margin that is the minimum in Delta_w: code (1 attitude, 2 torque,
    /// 3 thrust, 11+i wall i, 21+j sphere j; the CSV's `active_constraint`) and name.
    pub active: i32,
    pub active_name: String,
    /// Lyapunov values V_Out, V_In, phi_In(V_In) \[rad\], V_T, V_W.
    pub v_out: f64,
    pub v_in: f64,
    pub phi_in: f64,
    pub v_t: f64,
    pub v_w: f64,
}

#[pymethods]
impl StepOutput {
    fn __repr__(&self) -> String {
        format!(
            "StepOutput(thrust={}, torque={:?}, w={:?}, theta={}, delta_w={}, delta_theta={}, active={:?})",
            self.thrust, self.torque, self.w, self.theta, self.delta_w, self.delta_theta, self.active_name
        )
    }
}

fn tuple(v: &Vector3<f64>) -> (f64, f64, f64) {
    (v.x, v.y, v.z)
}

impl From<&uav_erg::erg::StepOutput> for StepOutput {
    fn from(o: &uav_erg::erg::StepOutput) -> Self {
        let l = &o.lyapunov;
        StepOutput {
            thrust: o.thrust,
            torque: tuple(&o.torque),
            w: tuple(&o.w),
            theta: o.theta,
            delta_w: o.delta_w,
            delta_theta: o.delta_theta,
            alpha_err: o.alpha_err,
            active: o.active.code(),
            active_name: active_name(o.active),
            v_out: l.v_out,
            v_in: l.v_in,
            phi_in: l.phi_in,
            v_t: l.v_t,
            v_w: l.v_w,
        }
    }
}

/// The Explicit Reference Governor over a design: `step` is the core's
/// `Governor::step` (the cascade's command for the current (w, theta), then the Euler
/// update of (w, theta) towards (r, phi)).
#[pyclass(module = "uav_erg")]
pub struct Governor {
    design: Py<Design>,
    inner: uav_erg::erg::Governor,
}

#[pymethods]
impl Governor {
    /// Start at w = p, theta = yaw(q) (or `start = (w, theta)`), checking eq. 56:
    /// `InitialConditionError` names the failing margin.
    #[new]
    #[pyo3(signature = (design, state, start=None))]
    fn new(
        design: Py<Design>,
        state: &Bound<'_, PyAny>,
        start: Option<(Bound<'_, PyAny>, f64)>,
    ) -> PyResult<Governor> {
        let x = state_from(state)?;
        let start = match start {
            Some((w, theta)) => Some((vec3("start.w", &w)?, theta)),
            None => None,
        };
        let inner = uav_erg::erg::Governor::new(&design.get().report.design, &x, start)
            .map_err(error::param)?;
        Ok(Governor { design, inner })
    }

    /// The governor at (w, theta) as it is, without eq. 56's check (the core's
    /// `Governor::at`: restoring a saved state, or probing arbitrary states).
    #[staticmethod]
    fn at(design: Py<Design>, w: &Bound<'_, PyAny>, theta: f64) -> PyResult<Governor> {
        let w = vec3("w", w)?;
        if !theta.is_finite() {
            return Err(error::invalid("theta", theta, "must be finite"));
        }
        Ok(Governor {
            design,
            inner: uav_erg::erg::Governor::at(w, theta),
        })
    }

    /// One sample at state `state` with guidance reference (r \[m\], phi \[rad\]).
    fn step(
        &mut self,
        state: &Bound<'_, PyAny>,
        r: &Bound<'_, PyAny>,
        phi: f64,
    ) -> PyResult<StepOutput> {
        let x = state_from(state)?;
        let r = vec3("r", r)?;
        if !phi.is_finite() {
            return Err(error::invalid("phi", phi, "must be finite"));
        }
        let reference = Reference { r, phi };
        let out = self
            .inner
            .step(&self.design.get().report.design, &x, &reference);
        Ok(StepOutput::from(&out))
    }

    /// The command and margins at `state` for the current (w, theta), without moving them.
    fn output(&self, state: &Bound<'_, PyAny>) -> PyResult<StepOutput> {
        let x = state_from(state)?;
        Ok(StepOutput::from(
            &self.inner.output(&self.design.get().report.design, &x),
        ))
    }

    /// The applied reference w \[m\] and theta \[rad\] for the next sample.
    #[getter]
    fn w(&self) -> (f64, f64, f64) {
        tuple(&self.inner.w)
    }

    #[getter]
    fn theta(&self) -> f64 {
        self.inner.theta
    }

    #[getter]
    fn design(&self, py: Python<'_>) -> Py<Design> {
        self.design.clone_ref(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Governor(w={:?}, theta={})",
            tuple(&self.inner.w),
            self.inner.theta
        )
    }
}

/// A dict from serde_json text, or the error as the CLI words it.
pub fn dict_of<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyDict>> {
    let obj = json_loads(py, &serde_json::to_string(v).map_err(json_err)?)?;
    Ok(obj.cast_into::<PyDict>()?)
}

/// The kind of margins of a name (`erg.dsm`'s values).
pub fn dsm_of(name: &str) -> PyResult<uav_erg::params::Dsm> {
    serde_json::from_value(serde_json::Value::String(name.to_string())).map_err(|_| {
        error::invalid(
            "dsm",
            format!("{name:?}"),
            "must be \"lyapunov\" or \"trajectory\" (erg.dsm)",
        )
    })
}
