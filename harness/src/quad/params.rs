//! The rotor table as markdown; the rotor data ([`Rotors`], [`QUAD_X`]) are the core's
//! (`uav_erg::rotors`).

pub use uav_erg::rotors::{RotorGeometry, Rotors, QUAD_X};

/// The rotor table as a markdown table (for the README and `uav-erg design`).
pub fn table_markdown(arm_m: f64) -> String {
    let mut s = String::from(
        "| rotor | position | r_i (FRD) [m] | spin (seen from above) | reaction torque about b3 |\n|---|---|---|---|---|\n",
    );
    for g in QUAD_X {
        s += &format!(
            "| {} | {} | ({:+.4}, {:+.4}, {:+.4}) | {} | {}k_m w^2 |\n",
            g.number,
            g.name,
            arm_m * g.dir[0],
            arm_m * g.dir[1],
            arm_m * g.dir[2],
            if g.spin > 0 {
                "counter-clockwise"
            } else {
                "clockwise"
            },
            if g.spin > 0 { "+" } else { "-" },
        );
    }
    s
}
