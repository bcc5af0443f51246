//! Helpers shared by the two models.

use nalgebra::{Matrix3, SymmetricEigen};
use uav_erg_fmu_common::{Causality, Values, Variable};

/// J from (J_xx, J_yy, J_zz, J_xy, J_xz, J_yz), symmetric by construction.
pub fn inertia(j: [f64; 6]) -> Matrix3<f64> {
    let [xx, yy, zz, xy, xz, yz] = j;
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Why J is not a valid inertia, if it is not (finite, positive definite).
pub fn reject_inertia(j: &Matrix3<f64>) -> Option<String> {
    if !j.iter().all(|x| x.is_finite()) {
        return Some("invalid `J`: every entry must be finite".into());
    }
    let lmin = SymmetricEigen::new(*j).eigenvalues.min();
    (lmin <= 0.0).then(|| {
        format!(
            "invalid `J` (J_xx .. J_yz): smallest eigenvalue {lmin:e}: J must be positive definite"
        )
    })
}

/// The bits of every parameter value: equal keys mean the same model parameters.
pub fn params_key(v: &Values, reals: &[Variable], integers: &[Variable]) -> Vec<u64> {
    let r = reals
        .iter()
        .filter(|x| x.causality == Causality::Parameter)
        .map(|x| v.real[x.vr as usize].to_bits());
    let i = integers
        .iter()
        .filter(|x| x.causality == Causality::Parameter)
        .map(|x| v.integer[x.vr as usize] as u64);
    let a = reals
        .iter()
        .filter(|x| x.causality == Causality::Parameter && x.array.is_some())
        .flat_map(|x| {
            let arr = v.array(x.vr as usize);
            std::iter::once(arr.len() as u64).chain(arr.iter().map(|y| y.to_bits()))
        });
    r.chain(i).chain(a).collect()
}
