//! `uav_erg_controller`: the cascade controller + ERG of the core as an FMI 2.0 and
//! FMI 3.0 co-simulation model (SPEC section 9).
//!
//! Decisions:
//! - Parameters describe a *point* vehicle: walls and spheres are used as given (no
//!   inflation by a collision shape; inflate them yourself if the vehicle has a size).
//! - `epsilon = 0` and `eta = 0` mean "let the offline design choose".
//! - `dsm`: 0 Lyapunov margins, 1 trajectory margins, 2 trajectory margins with the
//!   verified jump (the core's `uav_erg::params::MARGIN_CODES`). The kappas,
//!   `horizon_s` and `kappa_terminal` start at 0 = "the chosen kind's default"
//!   (`uav_erg::params::MarginKappas`): the kinds' kappas have different units, so
//!   setting `dsm` alone flies each kind with its own tuning; a value set wins.
//! - Walls/spheres: the arrays `wall_c`, `wall_d`, `sphere_center`, `sphere_R`. FMI
//!   3.0 shows them as array variables sized by the structural parameters `n_walls`,
//!   `n_spheres` (at most [`MAX_CONSTRAINTS`]); FMI 2.0 shows their first four rows
//!   as the scalars `wall1_c_x` .. `sphere4_R` and uses the first `n_walls` /
//!   `n_spheres` (<= 4) of them, the values of unused slots are ignored.
//! - The offline design ([`Design::new`]) and the eq. 56 check at the initial inputs
//!   ([`Governor::new`]) run in `fmi2ExitInitializationMode`: set the measured state
//!   inputs before it (w(0) = p(0), theta(0) = yaw(q(0))).
//! - Sampling: sample k is at t_start + k erg_step; `fmi2DoStep(t, h)` runs every
//!   sample in [t, t + h) with the inputs as set before the call (zero-order hold) and
//!   leaves the outputs of the last one. With h = erg_step that is one sample at t, so
//!   the outputs read after the step are the command to apply over [t, t + h) (the
//!   same as `uav_erg::sim::fly`). Steps shorter than erg_step run no sample when
//!   none falls inside; outputs then keep their value.
//! - Outputs read in initialization mode or right after `fmi2ExitInitializationMode`
//!   are a preview of sample 0 with the current inputs (the governor does not move).
//! - The quaternion input is normalized; a zero quaternion is an error.
//! - `hold_until_measured` (Integer 0/1, default 0): masters without initial value
//!   propagation (fmpy's `simulate_ssp` sets every connector to 0 and steps before
//!   any connection is applied) hand the controller the all-zero measured state on
//!   their first step(s). With 1, a communication step *before the first valid
//!   measurement* whose 13 state inputs (p, v, q, omega) are all exactly 0 means "no
//!   measurement has arrived" (q = 0 is not a rotation, so it cannot be a
//!   measurement): its samples are consumed, the governor holds w, theta, and the
//!   command is zero (T = 0, tau = 0, Delta_w = Delta_theta = 0,
//!   `active_constraint` = 0). Any other invalid input (a zero quaternion with a
//!   non-zero p, NaN, ...) and the all-zero state after a valid measurement (a lost
//!   sensor in flight, not a late start) stay errors. With 0 (the default) the
//!   all-zero state is an error as any zero quaternion. The SSP's paper parameter
//!   set turns it on ([`SSP_PARAMETERS`]).
//! - Rotor outputs (issue 20, SPEC section 16; rows appended to the tables, so every
//!   earlier variable keeps its value reference and value): each sample's (T, tau) is
//!   allocated by the core's [`Allocator`] to a PX4 quad-X ([`uav_erg::rotors::QUAD_X`],
//!   spin senses fixed) with the rotor parameters (the names of `[rotors]`, defaults
//!   `scenarios/paper.toml`'s, which `--plant quadrotor` flies): `w_cmd_i` =
//!   sqrt(f_i / k_f), `unallocated_*` what the limits leave unproduced. With
//!   `health_estimation` = 1 the core's [`HealthEstimator`] runs on the measured state
//!   and the commanded rotor forces (no rotor measurement inputs: the estimator needs
//!   none, and a plant without ESC telemetry could not feed them), once per
//!   communication step (created on the first measured step, then updated with the
//!   command in force since the last one: exact for h = erg_step), and the allocation
//!   uses the handled health relative to the healthiest rotor (as the harness's
//!   `fault_tolerant::Tolerant`). The drag model of the estimator assumes no wind.
//!   Invalid rotor parameters are errors of `fmi2ExitInitializationMode` naming the FMU
//!   parameter; rotors that cannot hover the vehicle are a warning, since T and tau do
//!   not depend on them.

use crate::common::{inertia, params_key};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_1_SQRT_2, PI};
use std::sync::Arc;
use uav_erg::allocation::Allocator;
use uav_erg::design::Design;
use uav_erg::erg::{Active, Governor, Reference, StepOutput};
use uav_erg::health::{HealthConfig, HealthEstimator};
use uav_erg::model::State;
use uav_erg::observer::DisturbanceObserver;
use uav_erg::params::{
    margins_from_code, DesignChoices, Dsm, ErgTuning, Gains, GivenKappas, Limits, MarginKappas,
    Params, Sphere, StepRule, Vehicle, Wall,
};
use uav_erg::rotors::{MixerPriority, RotorsSpec};
use uav_erg_fmu_common::bytes::{self, Reader};
use uav_erg_fmu_common::logger::{DESIGN, EVENTS};
use uav_erg_fmu_common::{variables, Experiment, Logger, Model, ModelInfo, Values, Variable as V};

variables! {
    /// The Real variables of the controller (value reference = discriminant).
    pub enum R: Float64 {
        P_X = V::input("p_x", "m", 0.0, "Measured position x, world frame (z down)"),
        P_Y = V::input("p_y", "m", 0.0, "Measured position y, world frame"),
        P_Z = V::input("p_z", "m", 0.0, "Measured position z, world frame (down)"),
        V_X = V::input("v_x", "m/s", 0.0, "Measured velocity x, world frame"),
        V_Y = V::input("v_y", "m/s", 0.0, "Measured velocity y, world frame"),
        V_Z = V::input("v_z", "m/s", 0.0, "Measured velocity z, world frame"),
        Q_W = V::input("q_w", "", 1.0, "Measured attitude quaternion, scalar part (body to world, Hamilton; normalized on use)"),
        Q_X = V::input("q_x", "", 0.0, "Measured attitude quaternion, x"),
        Q_Y = V::input("q_y", "", 0.0, "Measured attitude quaternion, y"),
        Q_Z = V::input("q_z", "", 0.0, "Measured attitude quaternion, z"),
        OMEGA_X = V::input("omega_x", "rad/s", 0.0, "Measured angular velocity x, body frame"),
        OMEGA_Y = V::input("omega_y", "rad/s", 0.0, "Measured angular velocity y, body frame"),
        OMEGA_Z = V::input("omega_z", "rad/s", 0.0, "Measured angular velocity z, body frame"),
        R_X = V::input("r_x", "m", 0.0, "Guidance reference position r, x"),
        R_Y = V::input("r_y", "m", 80.0, "Guidance reference position r, y"),
        R_Z = V::input("r_z", "m", 0.0, "Guidance reference position r, z"),
        PHI = V::input("phi", "rad", PI, "Guidance reference yaw phi"),

        T = V::held_output("T", "N", "Thrust command T >= 0 along -b3 (eq. 10), held until the next sample"),
        TAU_X = V::held_output("tau_x", "N.m", "Torque command, body x (eq. 14)"),
        TAU_Y = V::held_output("tau_y", "N.m", "Torque command, body y"),
        TAU_Z = V::held_output("tau_z", "N.m", "Torque command, body z"),
        W_X = V::held_output("w_x", "m", "Applied reference w (ERG state) of this sample, x"),
        W_Y = V::held_output("w_y", "m", "Applied reference w, y"),
        W_Z = V::held_output("w_z", "m", "Applied reference w, z"),
        THETA = V::held_output("theta", "rad", "Applied yaw reference theta of this sample"),
        DELTA_W = V::held_output("delta_w", "", "Delta_w (eq. 30): the smallest dynamic safety margin of w"),
        DELTA_THETA = V::held_output("delta_theta", "", "Delta_theta: min(Delta_alpha^theta, Delta_tau)"),
        ALPHA_ERR_DEG = V::held_output("alpha_err_deg", "deg", "Attitude error alpha~ = 2 acos(q~_R)"),

        M = V::param("m", "kg", 2.0, "Mass"),
        J_XX = V::param("J_xx", "kg.m2", 0.0082, "Inertia J, xx (body frame; J symmetric positive definite)"),
        J_YY = V::param("J_yy", "kg.m2", 0.0082, "Inertia J, yy"),
        J_ZZ = V::param("J_zz", "kg.m2", 0.0164, "Inertia J, zz"),
        J_XY = V::param("J_xy", "kg.m2", 0.0, "Inertia J, xy = yx"),
        J_XZ = V::param("J_xz", "kg.m2", 0.0, "Inertia J, xz = zx"),
        J_YZ = V::param("J_yz", "kg.m2", 0.0, "Inertia J, yz = zy"),
        G = V::param("g", "m/s2", 9.81, "Gravity along +e3 (z down)"),
        KP = V::param("kp", "1/s2", 1.0966, "Outer-loop proportional gain (eq. 10)"),
        KD = V::param("kd", "1/s", 1.4661, "Outer-loop derivative gain (eq. 10)"),
        HP = V::param("hp", "N.m", 22.4808, "Inner-loop proportional gain (eq. 14)"),
        HD = V::param("hd", "N.m.s", 3.7768, "Inner-loop derivative gain (eq. 14)"),
        T_MAX = V::param("T_max", "N", 39.24, "Thrust limit (> m g, eq. 4a)"),
        TAU_MAX = V::param("tau_max", "N.m", 0.2, "Torque norm limit (eq. 4b)"),
        DALPHA_DEG = V::param("dalpha_deg", "deg", 35.0, "Delta-alpha: attitude-error limit of the ERG (eq. 19)"),
        EPSILON = V::param("epsilon", "", 0.0, "epsilon of V_Out (eq. 11) in (0,1); 0 = choose automatically (maximize the admissible Delta-alpha)"),
        ETA = V::param("eta", "", 0.0, "eta of V_In (eq. 15) in (0, eta_bar); 0 = choose automatically"),
        KAPPA_W = V::param("kappa_w", "", 0.0, "kappa_w of Delta_alpha^w (eq. 33; trajectory margins: per rad of attitude slack); 0 = the default of the chosen margin kind dsm (Lyapunov 0.5, trajectory 30)"),
        KAPPA_THETA = V::param("kappa_theta", "", 0.0, "kappa_theta of Delta_alpha^theta (eq. 34); 0 = the default of the chosen margin kind dsm (Lyapunov 1, trajectory 2)"),
        KAPPA_TAU = V::param("kappa_tau", "", 0.0, "kappa_tau of Delta_tau (eq. 38; trajectory margins: per N.m of torque slack); 0 = the default of the chosen margin kind dsm (Lyapunov 20, trajectory 100)"),
        KAPPA_T = V::param("kappa_T", "", 0.0, "kappa_T of Delta_T (eq. 45; trajectory margins: per N of thrust slack); 0 = the default of the chosen margin kind dsm (Lyapunov 0.5, trajectory 0.5)"),
        KAPPA_WALL = V::param("kappa_wall", "", 0.0, "kappa_wall of Delta_wall (eq. 49; trajectory margins: per m of distance); 0 = the default of the chosen margin kind dsm (Lyapunov 5, trajectory 5)"),
        KAPPA_OBS = V::param("kappa_obs", "", 0.0, "kappa_obs of Delta_obs (eq. 52; trajectory margins: per m of distance); 0 = the default of the chosen margin kind dsm (Lyapunov 5, trajectory 5)"),
        DGAMMA_IN = V::param("dGamma_in", "rad", 0.08726646259971647, "Delta Gamma_In of eq. 33 (5 deg)"),
        DGAMMA_OUT = V::param("dGamma_out", "", 1.0, "Delta Gamma_Out of eq. 34"),
        ETA_W = V::param("eta_w", "m", 1.0, "eta_w: attraction smoothing radius (eq. 31a)"),
        ETA_THETA = V::param("eta_theta", "rad", 0.2, "eta_theta: yaw attraction smoothing (eq. 31b)"),
        ZETA = V::param("zeta", "m", 5.0, "zeta: influence distance of walls and spheres (eq. 50, 53)"),
        DELTA = V::param("delta", "m", 1.0, "delta: static safety margin, 0 < delta < zeta (eq. 50, 53)"),
        CIRCULATION_A = V::param("circulation_a", "", 1.0, "a of eq. 55: mix of the two circulation directions").range(0.0, 1.0),
        ERG_STEP = V::param("erg_step", "s", 0.001, "Controller sample period and ERG integration step (<= 0.1 s)"),

        WALL1_C_X = V::param("wall1_c_x", "", FRAC_1_SQRT_2, "Wall 1 normal c, x: constraint c^T p + d >= 0 (normalized on use)").element_of(R::WALL_C as u32, 0),
        WALL1_C_Y = V::param("wall1_c_y", "", FRAC_1_SQRT_2, "Wall 1 normal c, y").element_of(R::WALL_C as u32, 1),
        WALL1_C_Z = V::param("wall1_c_z", "", 0.0, "Wall 1 normal c, z").element_of(R::WALL_C as u32, 2),
        WALL1_D = V::param("wall1_d", "m", 42.42640687119285, "Wall 1 offset d (60/sqrt(2))").element_of(R::WALL_D as u32, 0),
        WALL2_C_X = V::param("wall2_c_x", "", 0.0, "Wall 2 normal c, x (used if n_walls >= 2)").element_of(R::WALL_C as u32, 3),
        WALL2_C_Y = V::param("wall2_c_y", "", 0.0, "Wall 2 normal c, y").element_of(R::WALL_C as u32, 4),
        WALL2_C_Z = V::param("wall2_c_z", "", 0.0, "Wall 2 normal c, z").element_of(R::WALL_C as u32, 5),
        WALL2_D = V::param("wall2_d", "m", 0.0, "Wall 2 offset d").element_of(R::WALL_D as u32, 1),
        WALL3_C_X = V::param("wall3_c_x", "", 0.0, "Wall 3 normal c, x (used if n_walls >= 3)").element_of(R::WALL_C as u32, 6),
        WALL3_C_Y = V::param("wall3_c_y", "", 0.0, "Wall 3 normal c, y").element_of(R::WALL_C as u32, 7),
        WALL3_C_Z = V::param("wall3_c_z", "", 0.0, "Wall 3 normal c, z").element_of(R::WALL_C as u32, 8),
        WALL3_D = V::param("wall3_d", "m", 0.0, "Wall 3 offset d").element_of(R::WALL_D as u32, 2),
        WALL4_C_X = V::param("wall4_c_x", "", 0.0, "Wall 4 normal c, x (used if n_walls = 4)").element_of(R::WALL_C as u32, 9),
        WALL4_C_Y = V::param("wall4_c_y", "", 0.0, "Wall 4 normal c, y").element_of(R::WALL_C as u32, 10),
        WALL4_C_Z = V::param("wall4_c_z", "", 0.0, "Wall 4 normal c, z").element_of(R::WALL_C as u32, 11),
        WALL4_D = V::param("wall4_d", "m", 0.0, "Wall 4 offset d").element_of(R::WALL_D as u32, 3),

        SPHERE1_X = V::param("sphere1_x", "m", 0.0, "Sphere 1 centre x: constraint |p - p0| >= R").element_of(R::SPHERE_CENTER as u32, 0),
        SPHERE1_Y = V::param("sphere1_y", "m", 23.0, "Sphere 1 centre y").element_of(R::SPHERE_CENTER as u32, 1),
        SPHERE1_Z = V::param("sphere1_z", "m", 0.0, "Sphere 1 centre z").element_of(R::SPHERE_CENTER as u32, 2),
        SPHERE1_R = V::param("sphere1_R", "m", 8.0, "Sphere 1 radius R").element_of(R::SPHERE_R as u32, 0),
        SPHERE2_X = V::param("sphere2_x", "m", 0.0, "Sphere 2 centre x (used if n_spheres >= 2)").element_of(R::SPHERE_CENTER as u32, 3),
        SPHERE2_Y = V::param("sphere2_y", "m", 0.0, "Sphere 2 centre y").element_of(R::SPHERE_CENTER as u32, 4),
        SPHERE2_Z = V::param("sphere2_z", "m", 0.0, "Sphere 2 centre z").element_of(R::SPHERE_CENTER as u32, 5),
        SPHERE2_R = V::param("sphere2_R", "m", 0.0, "Sphere 2 radius R").element_of(R::SPHERE_R as u32, 1),
        SPHERE3_X = V::param("sphere3_x", "m", 0.0, "Sphere 3 centre x (used if n_spheres >= 3)").element_of(R::SPHERE_CENTER as u32, 6),
        SPHERE3_Y = V::param("sphere3_y", "m", 0.0, "Sphere 3 centre y").element_of(R::SPHERE_CENTER as u32, 7),
        SPHERE3_Z = V::param("sphere3_z", "m", 0.0, "Sphere 3 centre z").element_of(R::SPHERE_CENTER as u32, 8),
        SPHERE3_R = V::param("sphere3_R", "m", 0.0, "Sphere 3 radius R").element_of(R::SPHERE_R as u32, 2),
        SPHERE4_X = V::param("sphere4_x", "m", 0.0, "Sphere 4 centre x (used if n_spheres = 4)").element_of(R::SPHERE_CENTER as u32, 9),
        SPHERE4_Y = V::param("sphere4_y", "m", 0.0, "Sphere 4 centre y").element_of(R::SPHERE_CENTER as u32, 10),
        SPHERE4_Z = V::param("sphere4_z", "m", 0.0, "Sphere 4 centre z").element_of(R::SPHERE_CENTER as u32, 11),
        SPHERE4_R = V::param("sphere4_R", "m", 0.0, "Sphere 4 radius R").element_of(R::SPHERE_R as u32, 3),

        WALL_C = V::param_array("wall_c", "", &[FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.0], I::N_WALLS as u32, 3, "Wall normals c (n_walls x 3, row k = wall k+1): constraint c^T p + d >= 0 (normalized on use)"),
        WALL_D = V::param_array("wall_d", "m", &[42.42640687119285], I::N_WALLS as u32, 1, "Wall offsets d (n_walls)"),
        SPHERE_CENTER = V::param_array("sphere_center", "m", &[0.0, 23.0, 0.0], I::N_SPHERES as u32, 3, "Sphere centres p0 (n_spheres x 3): constraint |p - p0| >= R"),
        SPHERE_R = V::param_array("sphere_R", "m", &[8.0], I::N_SPHERES as u32, 1, "Sphere radii R (n_spheres)"),
        DISTURBANCE_ACCEL_MAX = V::param("disturbance_accel_max", "m/s2", 0.0, "Robust margin: walls and spheres tightened for an external acceleration bounded by this (0 = off)"),
        OBSERVER_BANDWIDTH = V::param("observer_bandwidth", "rad/s", 0.0, "Disturbance observer bandwidth; its estimate is fed forward in u of eq. 10 (0 = off)"),
        HORIZON_S = V::param("horizon_s", "s", 0.0, "Prediction horizon of the trajectory margins (dsm = 1, 2), at most 20 s; 0 = the default (3 s)"),
        KAPPA_TERMINAL = V::param("kappa_terminal", "m/s", 0.0, "kappa of the trajectory margins' terminal condition (dsm = 1, 2); 0 = the default (10)"),

        // rotor level (issue 20): appended, so the rows above keep their value references
        W_CMD_1 = V::held_output("w_cmd_1", "rad/s", "Rotor 1 (front-right, counter-clockwise) speed command: (T, tau) allocated at the handled rotor health (PX4 quad-X, priority mixer_priority), in [w_min, w_max]"),
        W_CMD_2 = V::held_output("w_cmd_2", "rad/s", "Rotor 2 (rear-left, counter-clockwise) speed command"),
        W_CMD_3 = V::held_output("w_cmd_3", "rad/s", "Rotor 3 (front-left, clockwise) speed command"),
        W_CMD_4 = V::held_output("w_cmd_4", "rad/s", "Rotor 4 (rear-right, clockwise) speed command"),
        ROTOR_HEALTH_1 = V::held_output("rotor_health_1", "", "Rotor 1 health estimate eta_1 in (0, 1]: the fraction of its commanded thrust it delivers (1 while health_estimation = 0)"),
        ROTOR_HEALTH_2 = V::held_output("rotor_health_2", "", "Rotor 2 health estimate eta_2"),
        ROTOR_HEALTH_3 = V::held_output("rotor_health_3", "", "Rotor 3 health estimate eta_3"),
        ROTOR_HEALTH_4 = V::held_output("rotor_health_4", "", "Rotor 4 health estimate eta_4"),
        UNALLOCATED_T = V::held_output("unallocated_T", "N", "Thrust the rotor commands leave unproduced: T minus the thrust of w_cmd at the handled health (0 unless a rotor limit is reached)"),
        UNALLOCATED_TAU_X = V::held_output("unallocated_tau_x", "N.m", "Torque the rotor commands leave unproduced, body x"),
        UNALLOCATED_TAU_Y = V::held_output("unallocated_tau_y", "N.m", "Torque the rotor commands leave unproduced, body y"),
        UNALLOCATED_TAU_Z = V::held_output("unallocated_tau_z", "N.m", "Torque the rotor commands leave unproduced, body z (yaw gives way first)"),
        ARM_M = V::param("arm_m", "m", 0.225, "Rotor hub distance from the centre of mass; hubs at arm_m (+-1/sqrt 2, +-1/sqrt 2, 0) in PX4 quad-X order (FRD body), spin senses fixed (1, 2 counter-clockwise, 3, 4 clockwise)"),
        K_F = V::param("k_f", "N.s2/rad2", 1.5328125e-5, "Rotor thrust coefficient: f_i = k_f w_i^2"),
        K_M = V::param("k_m", "N.m.s2/rad2", 2.5e-7, "Rotor yaw-moment coefficient: reaction torque +-k_m w_i^2 about b3"),
        W_MIN = V::param("w_min", "rad/s", 100.0, "Lowest rotor speed (idle)"),
        W_MAX = V::param("w_max", "rad/s", 800.0, "Highest rotor speed (> w_min)"),
        TAU_M = V::param("tau_m", "s", 0.001, "Motor time constant the health estimator assumes, w' = (w_cmd - w) / tau_m (0: ideal motors)"),
        K_D = V::param("k_d", "kg/rad", 3.95e-4, "Rotor drag (H-force) coefficient, -k_d w_i times the airspeed in the rotor plane: the health estimator's drag model (0: none)"),
        C_D_Z = V::param("c_d_z", "kg/m", 0.0252, "Frame drag coefficient along body z, -c_D,z |v| v_z: the health estimator's drag model (the frame drag along the thrust axis; the in-plane c_D,x, c_D,y do not enter the estimate)"),
        HEALTH_MEMORY_S = V::param("health_memory_s", "s", 0.25, "Health estimator forgetting time T_f (health_estimation = 1)"),
        HEALTH_CONFIRM_S = V::param("health_confirm_s", "s", 0.1, "How long a rotor's relative health must stay below 1 - 0.15 before its fault is detected (health_estimation = 1)"),
        // the vehicle's rotors declared to the design (issue 32), appended
        C_D_X = V::param("c_d_x", "kg/m", 0.0126, "Frame drag coefficient along body x, -c_D,x |v| v_x (the declared rotor model, rotors_declared = 1)"),
        C_D_Y = V::param("c_d_y", "kg/m", 0.0126, "Frame drag coefficient along body y, -c_D,y |v| v_y (the declared rotor model, rotors_declared = 1)"),
    }
}

variables! {
    /// The Integer variables of the controller.
    pub enum I: Int32 {
        ACTIVE = V::int_output("active_constraint", "Which margin is the minimum in Delta_w (0: no measurement yet, hold_until_measured): 1 attitude (eq. 33), 2 torque (eq. 38), 3 thrust (eq. 45), 4 terminal condition (dsm = 1, 2), 10 + k wall k = 1..9 (eq. 49), 20 + k sphere k = 1..9 (eq. 52); FMI 3.0 beyond 9: 1000 + k wall k, 2000 + k sphere k"),
        N_WALLS = V::int_param("n_walls", 1, "Number of walls (FMI 2.0: wall1..wall4 used; FMI 3.0: the length of wall_c, wall_d)").range(0.0, 4.0).structural(MAX_CONSTRAINTS),
        N_SPHERES = V::int_param("n_spheres", 1, "Number of spheres (FMI 2.0: sphere1..sphere4 used; FMI 3.0: the length of sphere_center, sphere_R)").range(0.0, 4.0).structural(MAX_CONSTRAINTS),
        HOLD_UNTIL_MEASURED = V::int_param("hold_until_measured", 0, "1: before the first valid measurement, a step whose measured state (p, v, q, omega) is all zero (no measurement yet: q = 0 is not a rotation) holds the governor and outputs a zero command (active_constraint = 0) instead of failing, for masters without initial value propagation (fmpy simulate_ssp); 0: such a step is an error").range(0.0, 1.0),
        DSM = V::int_param("dsm", 0, "Dynamic safety margins: 0 Lyapunov (the paper's, section 5), 1 trajectory (predicted closed loop with (w, theta) held + Lyapunov terminal set), 2 trajectory with the verified jump (step_rule verified_jump, the fastest governor); the kappas, horizon_s and kappa_terminal left at 0 take this kind's defaults").range(0.0, 2.0),
        STRICT = V::int_param("strict", 0, "1: a design whose guarantee table (logDesign) has a row not covered is an error in exitInitializationMode; 0: such rows are logged as warnings").range(0.0, 1.0),
        // rotor level (issue 20), appended
        HEALTH_ESTIMATION = V::int_param("health_estimation", 0, "1: estimate each rotor's health online from the measured state and the rotor commands (uav_erg::health) and allocate at the handled health (the estimate of rotors whose fault is detected); 0: rotors assumed healthy").range(0.0, 1.0),
        MIXER_PRIORITY = V::int_param("mixer_priority", 0, "What gives way when a rotor would leave [w_min, w_max]: 0 yaw last (PX4's sequential desaturation, air-mode off), 1 each rotor clipped").range(0.0, 1.0),
        ROTOR_FAULT_1 = V::int_output("rotor_fault_1", "1 once rotor 1's fault is detected (latched; health_estimation = 1), else 0"),
        ROTOR_FAULT_2 = V::int_output("rotor_fault_2", "1 once rotor 2's fault is detected"),
        ROTOR_FAULT_3 = V::int_output("rotor_fault_3", "1 once rotor 3's fault is detected"),
        ROTOR_FAULT_4 = V::int_output("rotor_fault_4", "1 once rotor 4's fault is detected"),
        // issue 32, appended
        ROTORS_DECLARED = V::int_param("rotors_declared", 0, "1: the plant these commands drive has the rotors of the rotor parameters (a vehicle, RotorPy's Multirotor, a motor-level model): the design certifies them (the certificate's flights on the rotor model with its lag, drag, allocation and saturation; the trajectory margins predict its drag; T_max capped at what the rotors produce with tau_max; rows rotor_capacity, rotor_thrust_floor, motor_lag, drag in logDesign); 0: the plant applies (T, tau) as commanded (a rigid-body model): the design certifies the rigid body, and the rotor parameters only feed the rotor outputs and the health estimator (the default: the paired uav_plant FMU is a rigid body, and a design that predicts drag the plant does not have is not covered either; a motor time constant or a drag other than the defaults with 0 is warned of)").range(0.0, 1.0),
    }
}

/// The SSP's paper parameter set: the table's start values except these (name, value).
pub const SSP_PARAMETERS: &[(&str, f64)] = &[(I::TABLE[I::HOLD_UNTIL_MEASURED as usize].name, 1.0)];

/// The state inputs p, v, q, omega.
const STATE_INPUTS: [R; 13] = [
    R::P_X,
    R::P_Y,
    R::P_Z,
    R::V_X,
    R::V_Y,
    R::V_Z,
    R::Q_W,
    R::Q_X,
    R::Q_Y,
    R::Q_Z,
    R::OMEGA_X,
    R::OMEGA_Y,
    R::OMEGA_Z,
];

/// The largest `n_walls` / `n_spheres` of the FMI 3.0 controller (the arrays are
/// allocated in Configuration Mode; each constraint costs one margin per sample).
pub const MAX_CONSTRAINTS: f64 = 256.0;

/// Row `k` of a row-major array of `W` columns; NaN beyond its end (the glue sizes
/// the arrays, so that is never read; if it were, the design rejects the NaN).
fn row<const W: usize>(a: &[f64], k: usize) -> [f64; W] {
    std::array::from_fn(|j| a.get(k * W + j).copied().unwrap_or(f64::NAN))
}

fn auto(x: f64) -> Option<f64> {
    (x != 0.0).then_some(x)
}

/// The margin kind and step rule of the `dsm` code ([`margins_from_code`]); an
/// out-of-range code (refused by the variable's range when set, and by
/// [`Controller::design_for`] before a design) reads as 0.
fn margins_of(v: &Values) -> (Dsm, StepRule) {
    margins_from_code(v[I::DSM]).unwrap_or((Dsm::Lyapunov, StepRule::Field))
}

/// The kappas, horizon and terminal kappa: each parameter as set, 0 = the default of
/// the margin kind `dsm` ([`uav_erg::params::MarginKappas`], the core's one table).
fn kappas_of(v: &Values, dsm: Dsm) -> MarginKappas {
    dsm.default_kappas().with_given(&GivenKappas {
        kappa_w: auto(v[R::KAPPA_W]),
        kappa_theta: auto(v[R::KAPPA_THETA]),
        kappa_tau: auto(v[R::KAPPA_TAU]),
        kappa_t: auto(v[R::KAPPA_T]),
        kappa_wall: auto(v[R::KAPPA_WALL]),
        kappa_obs: auto(v[R::KAPPA_OBS]),
        horizon_s: auto(v[R::HORIZON_S]),
        kappa_terminal: auto(v[R::KAPPA_TERMINAL]),
    })
}

/// The core parameters given by the FMU parameters (point vehicle, `n_walls` walls,
/// `n_spheres` spheres). Not yet validated: [`Design::new`] does that.
pub fn params_from(v: &Values) -> Params {
    let (dsm, step_rule) = margins_of(v);
    let k = kappas_of(v, dsm);
    let n_walls = v[I::N_WALLS].max(0) as usize;
    let n_spheres = v[I::N_SPHERES].max(0) as usize;
    Params {
        vehicle: Vehicle {
            m: v[R::M],
            j: inertia([
                v[R::J_XX],
                v[R::J_YY],
                v[R::J_ZZ],
                v[R::J_XY],
                v[R::J_XZ],
                v[R::J_YZ],
            ]),
            g: v[R::G],
        },
        gains: Gains {
            kp: v[R::KP],
            kd: v[R::KD],
            hp: v[R::HP],
            hd: v[R::HD],
        },
        limits: Limits {
            t_max: v[R::T_MAX],
            tau_max: v[R::TAU_MAX],
            dalpha: v[R::DALPHA_DEG].to_radians(),
        },
        choices: DesignChoices {
            epsilon: auto(v[R::EPSILON]),
            eta: auto(v[R::ETA]),
        },
        erg: ErgTuning {
            kappa_w: k.kappa_w,
            kappa_theta: k.kappa_theta,
            kappa_tau: k.kappa_tau,
            kappa_t: k.kappa_t,
            kappa_wall: k.kappa_wall,
            kappa_obs: k.kappa_obs,
            horizon_s: k.horizon_s,
            kappa_terminal: k.kappa_terminal,
            dgamma_in: v[R::DGAMMA_IN],
            dgamma_out: v[R::DGAMMA_OUT],
            eta_w: v[R::ETA_W],
            eta_theta: v[R::ETA_THETA],
            zeta: v[R::ZETA],
            delta: v[R::DELTA],
            circulation_a: v[R::CIRCULATION_A],
            erg_step: v[R::ERG_STEP],
            disturbance_accel_max: v[R::DISTURBANCE_ACCEL_MAX],
            observer_bandwidth: v[R::OBSERVER_BANDWIDTH],
            dsm,
            step_rule,
        },
        walls: (0..n_walls)
            .map(|k| Wall {
                c: Vector3::from(row::<3>(v.array(R::WALL_C), k)),
                d: row::<1>(v.array(R::WALL_D), k)[0],
            })
            .collect(),
        spheres: (0..n_spheres)
            .map(|k| Sphere {
                center: Vector3::from(row::<3>(v.array(R::SPHERE_CENTER), k)),
                radius: row::<1>(v.array(R::SPHERE_R), k)[0],
            })
            .collect(),
        // the FMU is fed the importer's measurements: no noise is declared to the design
        // (README "Where the guarantees end")
        noise: Default::default(),
        // the plant flown is the plant certified (rotors_declared)
        rotors: (v[I::ROTORS_DECLARED] == 1).then(|| RotorsSpec {
            c_d: [v[R::C_D_X], v[R::C_D_Y], v[R::C_D_Z]],
            ..rotors_from(v)
        }),
    }
}

/// The measured state from the inputs (quaternion normalized).
fn state_from(v: &Values) -> Result<State, String> {
    let q = Quaternion::new(v[R::Q_W], v[R::Q_X], v[R::Q_Y], v[R::Q_Z]);
    let n = q.norm();
    if !(n > 1e-9 && n.is_finite()) {
        return Err(format!(
            "the attitude input (q_w, q_x, q_y, q_z) has norm {n}: it must be a non-zero quaternion"
        ));
    }
    Ok(State {
        p: Vector3::new(v[R::P_X], v[R::P_Y], v[R::P_Z]),
        v: Vector3::new(v[R::V_X], v[R::V_Y], v[R::V_Z]),
        q: UnitQuaternion::from_quaternion(q),
        omega: Vector3::new(v[R::OMEGA_X], v[R::OMEGA_Y], v[R::OMEGA_Z]),
    })
}

fn reference_from(v: &Values) -> Reference {
    Reference::new([v[R::R_X], v[R::R_Y], v[R::R_Z]], v[R::PHI])
}

/// The rotors given by the FMU parameters (PX4 quad-X, spin senses fixed). Not yet
/// validated: [`rotor_layer`] does that.
pub fn rotors_from(v: &Values) -> RotorsSpec {
    RotorsSpec {
        arm_m: v[R::ARM_M],
        k_f: v[R::K_F],
        k_m: v[R::K_M],
        w_min: v[R::W_MIN],
        w_max: v[R::W_MAX],
        tau_m: v[R::TAU_M],
        k_d: v[R::K_D],
        // the estimator uses the frame drag along b3 only (uav_erg::health): the in-plane
        // coefficients are not FMU parameters
        c_d: [0.0, 0.0, v[R::C_D_Z]],
        spin: None,
        // an out-of-range code is refused by the variable's range when set
        priority: if v[I::MIXER_PRIORITY] == 1 {
            MixerPriority::Clip
        } else {
            MixerPriority::YawLast
        },
    }
}

/// The health estimator's configuration given by the FMU parameters.
pub fn health_config_from(v: &Values) -> HealthConfig {
    HealthConfig {
        memory_s: v[R::HEALTH_MEMORY_S],
        confirm_s: v[R::HEALTH_CONFIRM_S],
        ..HealthConfig::for_rotors(&rotors_from(v))
    }
}

/// The FMU name of a `[rotors]` field of [`RotorsSpec::check`] (`rotors.c_d[2]` is
/// `c_d_z`).
fn fmu_name(field: &str) -> String {
    let f = field.strip_prefix("rotors.").unwrap_or(field);
    match f {
        "c_d[0]" => "c_d_x".into(),
        "c_d[1]" => "c_d_y".into(),
        "c_d[2]" => "c_d_z".into(),
        f => f.into(),
    }
}

/// The allocation and the estimator's configuration from the rotor parameters, or the
/// error naming the FMU parameter that is wrong. Rotors that cannot hover the vehicle,
/// or a thrust limit T_max beyond what they produce, are warnings: the ERG's command
/// (T, tau) does not depend on the rotors, only w_cmd does (saturated then, the rest
/// in `unallocated_*`).
pub fn rotor_layer(v: &Values, log: &Logger) -> Result<(Allocator, HealthConfig), String> {
    let spec = rotors_from(v);
    let alloc = spec.allocator().map_err(|e| match e {
        uav_erg::ParamError::Invalid { field, value, rule } => format!(
            "rotor parameters: invalid `{}` = {value}: {rule}",
            fmu_name(&field)
        ),
        e => format!("rotor parameters: {e}"),
    })?;
    let cfg = health_config_from(v);
    for (name, x) in [
        ("health_memory_s", cfg.memory_s),
        ("health_confirm_s", cfg.confirm_s),
    ] {
        if !(x.is_finite() && x > 0.0) {
            return Err(format!(
                "rotor parameters: invalid `{name}` = {x}: must be finite and > 0 [s]"
            ));
        }
    }
    let mg = v[R::M] * v[R::G];
    let (lo, hi) = (4.0 * alloc.f_min, 4.0 * alloc.f_max);
    if !(lo..=hi).contains(&mg) {
        log.warning(&format!(
            "rotor parameters: the rotors cannot hover the vehicle: m g = {mg} N outside [4 k_f w_min^2, 4 k_f w_max^2] = [{lo}, {hi}] N (w_cmd saturates)"
        ));
    }
    if v[R::T_MAX] > hi * (1.0 + 1e-12) {
        log.warning(&format!(
            "rotor parameters: T_max = {} N exceeds the rotors' 4 k_f w_max^2 = {hi} N: thrust near T_max is not allocated (unallocated_T)",
            v[R::T_MAX]
        ));
    }
    Ok((alloc, cfg))
}

/// Write the rotor outputs for the command in `v` (T, tau) at health `handled`, with
/// the estimate `estimate` and the detections `fault`; the commanded rotor forces.
fn write_rotor_outputs(
    v: &mut Values,
    alloc: &Allocator,
    k_f: f64,
    handled: &[f64; 4],
    estimate: &[f64; 4],
    fault: [bool; 4],
) -> [f64; 4] {
    let torque = Vector3::new(v[R::TAU_X], v[R::TAU_Y], v[R::TAU_Z]);
    let a = alloc.allocate(v[R::T], &torque, handled);
    let w = [R::W_CMD_1, R::W_CMD_2, R::W_CMD_3, R::W_CMD_4];
    let h = [
        R::ROTOR_HEALTH_1,
        R::ROTOR_HEALTH_2,
        R::ROTOR_HEALTH_3,
        R::ROTOR_HEALTH_4,
    ];
    let d = [
        I::ROTOR_FAULT_1,
        I::ROTOR_FAULT_2,
        I::ROTOR_FAULT_3,
        I::ROTOR_FAULT_4,
    ];
    for i in 0..4 {
        v[w[i]] = (a.f[i].max(0.0) / k_f).sqrt();
        v[h[i]] = estimate[i];
        v[d[i]] = i32::from(fault[i]);
    }
    for (r, x) in [
        R::UNALLOCATED_T,
        R::UNALLOCATED_TAU_X,
        R::UNALLOCATED_TAU_Y,
        R::UNALLOCATED_TAU_Z,
    ]
    .into_iter()
    .zip(a.unallocated.iter())
    {
        v[r] = *x;
    }
    a.f
}

/// The `active_constraint` code: the core's [`Active::code`] for walls and spheres
/// 1..9 (the FMI 2.0 range), 1000 + k / 2000 + k for wall / sphere k >= 10 (FMI 3.0
/// arrays), where 10 + k and 20 + k would collide.
pub fn active_code(a: Active) -> i32 {
    match a {
        Active::Wall(i) if i >= 9 => 1001 + i as i32,
        Active::Sphere(j) if j >= 9 => 2001 + j as i32,
        a => a.code(),
    }
}

/// The outputs of a sample without a measurement (`hold_until_measured`): zero
/// command, the held w and theta, no margin, no active constraint (0).
fn write_no_measurement(v: &mut Values, gov: &Governor) {
    for r in [
        R::T,
        R::TAU_X,
        R::TAU_Y,
        R::TAU_Z,
        R::DELTA_W,
        R::DELTA_THETA,
        R::ALPHA_ERR_DEG,
    ] {
        v[r] = 0.0;
    }
    v[R::W_X] = gov.w.x;
    v[R::W_Y] = gov.w.y;
    v[R::W_Z] = gov.w.z;
    v[R::THETA] = gov.theta;
    v[I::ACTIVE] = 0;
}

fn write_outputs(v: &mut Values, o: &StepOutput) {
    v[R::T] = o.thrust;
    v[R::TAU_X] = o.torque.x;
    v[R::TAU_Y] = o.torque.y;
    v[R::TAU_Z] = o.torque.z;
    v[R::W_X] = o.w.x;
    v[R::W_Y] = o.w.y;
    v[R::W_Z] = o.w.z;
    v[R::THETA] = o.theta;
    v[R::DELTA_W] = o.delta_w;
    v[R::DELTA_THETA] = o.delta_theta;
    v[R::ALPHA_ERR_DEG] = o.alpha_err.to_degrees();
    v[I::ACTIVE] = active_code(o.active);
}

/// Log the offline design (category logDesign) and every failing theory condition
/// (as a warning, always delivered).
fn log_design(d: &Design, log: &Logger) {
    if log.enabled(DESIGN) {
        let lines = [
            format!(
                "offline design: epsilon = {:.6}, admissible Delta-alpha = {:.4} deg, Gamma_dalpha = chi_Out(Delta-alpha) = {:.6e}",
                d.epsilon,
                d.dalpha_max.to_degrees(),
                d.gamma_dalpha
            ),
            format!(
                "offline design: eta = {:.6e} (eta_bar = {:.6e}), phi_In gain = {:.6e}",
                d.eta, d.eta_bar, d.phi_in_gain
            ),
            format!(
                "offline design: Gamma_tau = {:.6e}, phi_In(Gamma_tau) = {:.4} deg",
                d.gamma_tau,
                d.phi_in_gamma_tau.to_degrees()
            ),
            format!(
                "offline design: P_W = [[{:.6}, {:.6}], [{:.6}, {:.6}]], c_W^T P_W^-1 c_W = {:.6e}",
                d.p_w[(0, 0)],
                d.p_w[(0, 1)],
                d.p_w[(1, 0)],
                d.p_w[(1, 1)],
                d.cw_pinv_cw
            ),
            format!(
                "offline design: P_T = [[{:.6}, {:.6}], [{:.6}, {:.6}]], Gamma_T = {:.6e}",
                d.p_t[(0, 0)],
                d.p_t[(0, 1)],
                d.p_t[(1, 0)],
                d.p_t[(1, 1)],
                d.gamma_t
            ),
            format!(
                "offline design: {} wall(s), {} sphere(s), erg_step = {} s, chi_Out table of {} points",
                d.params.walls.len(),
                d.params.spheres.len(),
                d.params.erg.erg_step,
                d.chi_table.len()
            ),
            {
                // as Design::tightened applies it to the walls and spheres in force
                let c = &d.certificate;
                let (excursion, noise) = (c.position_tightening, c.noise.in_force().position);
                let bound = d.robust.map_or(0.0, |r| r.bound);
                format!(
                    "offline design: walls moved and spheres grown by {:.9e} m (the cascade's sampled excursion {excursion:.6e} m, the sensing noise's reserve {noise:.6e} m, the robust margin's bound {bound:.6e} m); T_max reduced by {:.6e} N for the excursion",
                    excursion + noise + bound,
                    c.thrust_tightening
                )
            },
        ];
        for l in &lines {
            log.debug(DESIGN, l);
        }
        for c in &d.conditions {
            log.debug(
                DESIGN,
                &format!(
                    "theory report: [{}] {}: value = {:.6} ({})",
                    if c.holds { "holds" } else { "FAILS" },
                    c.name,
                    c.value,
                    c.rule
                ),
            );
        }
    }
    log.debug(
        DESIGN,
        &format!(
            "margins: {}",
            uav_erg::design::certificate::margins_label(d)
        ),
    );
    for g in &d.guarantees {
        let line = format!(
            "guarantee: [{}] {} ({}): {}",
            g.status.as_str(),
            g.constraint,
            g.margin,
            g.basis
        );
        if g.status == uav_erg::design::certificate::Status::NotCovered {
            log.warning(&line);
        } else {
            log.debug(DESIGN, &line);
        }
    }
    for c in d.conditions.iter().filter(|c| !c.holds) {
        log.warning(&format!(
            "theory condition fails (the controller still runs): {}: value = {:.6} ({})",
            c.name, c.value, c.rule
        ));
    }
}

/// With `rotors_declared` = 0 the design certifies the rigid body: rotor parameters the
/// importer changed from their defaults (a motor lag, a drag) describe a vehicle the
/// certificate does not cover, so say so (issue 32: never silently): the line, or None.
fn undeclared_rotors(values: &Values) -> Option<String> {
    let start = |r: R| R::TABLE[r as usize].start.unwrap_or(f64::NAN);
    let changed: Vec<&str> = [
        (R::TAU_M, "tau_m"),
        (R::K_D, "k_d"),
        (R::C_D_X, "c_d_x"),
        (R::C_D_Y, "c_d_y"),
        (R::C_D_Z, "c_d_z"),
    ]
    .into_iter()
    .filter(|&(r, _)| values[r].to_bits() != start(r).to_bits())
    .map(|(_, n)| n)
    .collect();
    (!changed.is_empty()).then(|| {
        format!(
            "rotors_declared = 0: the design certifies a rigid body that applies (T, tau) as commanded; the rotor parameters set here ({}) describe a vehicle with rotors, which this certificate does not cover: set rotors_declared = 1 to certify them (the motor lag, drag and capacity rows)",
            changed.join(", ")
        )
    })
}

/// The observer bandwidth parameter.
fn values_bandwidth(values: &Values) -> f64 {
    params_from(values).erg.observer_bandwidth
}

/// The controller model: the immutable design, the governor state and the sample clock.
#[derive(Debug, Clone)]
pub struct Controller {
    design: Arc<Design>,
    gov: Governor,
    /// The disturbance observer when `observer_bandwidth` > 0.
    obs: Option<DisturbanceObserver>,
    /// Index of the next sample (at `t0 + next * erg_step`).
    next: u64,
    t0: f64,
    /// A valid measured state has been stepped on (`hold_until_measured` ends).
    measured: bool,
    /// The parameter values the design was built from (for reuse on load).
    key: Vec<u64>,
    /// The rotor level: the allocation, the estimator's configuration and, with
    /// `health_estimation` = 1, the estimator (from the first measured sample on).
    rotors: Rotors,
}

/// The controller's rotor level (module doc "Rotor outputs").
#[derive(Debug, Clone)]
struct Rotors {
    alloc: Allocator,
    config: HealthConfig,
    est: Option<HealthEstimator>,
    /// The rotor forces commanded by the last sample [N] (None: no sample yet).
    f_prev: Option<[f64; 4]>,
    /// The communication time of the measurement the estimator last read [s].
    t_meas: f64,
}

impl Rotors {
    fn new(values: &Values, log: &Logger) -> Result<Rotors, String> {
        let (alloc, config) = rotor_layer(values, log)?;
        Ok(Rotors {
            alloc,
            config,
            est: None,
            f_prev: None,
            t_meas: 0.0,
        })
    }

    /// The estimator's part of a communication step at time t whose first sample reads
    /// the measured state x: started on the first measured step, then updated with the
    /// command in force since its last measurement.
    fn measure(&mut self, values: &Values, vehicle: &Vehicle, x: &State, t: f64) {
        if values[I::HEALTH_ESTIMATION] != 1 {
            return;
        }
        match (&mut self.est, self.f_prev) {
            (None, _) => {
                self.est = Some(HealthEstimator::new(vehicle, &self.alloc, self.config, x));
                self.t_meas = t;
            }
            (Some(e), Some(f)) if t > self.t_meas => {
                e.update(x, &f, t - self.t_meas);
                self.t_meas = t;
            }
            _ => {}
        }
    }

    /// The rotor outputs for the command in `values`.
    fn write(&mut self, values: &mut Values) {
        let (handled, estimate, fault) = match &self.est {
            Some(e) => (
                e.handled_relative(),
                e.estimate(),
                e.detected().map(|d| d.is_some()),
            ),
            None => ([1.0; 4], [1.0; 4], [false; 4]),
        };
        let k_f = values[R::K_F];
        self.f_prev = Some(write_rotor_outputs(
            values,
            &self.alloc,
            k_f,
            &handled,
            &estimate,
            fault,
        ));
    }

    fn save(&self, out: &mut Vec<u8>) {
        bytes::put_f64(out, self.t_meas);
        bytes::put_u64(out, self.f_prev.is_some() as u64);
        for x in self.f_prev.unwrap_or([0.0; 4]) {
            bytes::put_f64(out, x);
        }
        bytes::put_u64(out, self.est.is_some() as u64);
        if let Some(e) = &self.est {
            for x in e.to_array() {
                bytes::put_f64(out, x);
            }
        }
    }

    fn load(&mut self, r: &mut Reader, vehicle: &Vehicle) -> Result<(), String> {
        self.t_meas = r.f64()?;
        let has_f = r.u64()? != 0;
        let f = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
        self.f_prev = has_f.then_some(f);
        self.est = if r.u64()? != 0 {
            let mut a = [0.0; HealthEstimator::WORDS];
            for x in &mut a {
                *x = r.f64()?;
            }
            Some(HealthEstimator::from_array(
                vehicle,
                &self.alloc,
                self.config,
                &a,
            ))
        } else {
            None
        };
        Ok(())
    }
}

impl Controller {
    fn design_for(values: &Values, log: &Logger) -> Result<Design, String> {
        margins_from_code(values[I::DSM]).map_err(|e| format!("offline design: {e}"))?;
        let d = Design::new(&params_from(values)).map_err(|e| format!("offline design: {e}"))?;
        log_design(&d, log);
        if values[I::ROTORS_DECLARED] == 0 {
            if let Some(line) = undeclared_rotors(values) {
                // strict = 1: a vehicle described but not certified is refused
                if values[I::STRICT] == 1 {
                    return Err(format!("offline design: strict = 1 and {line}"));
                }
                log.warning(&line);
            }
        }
        if values[I::STRICT] == 1 {
            let rows: Vec<String> = uav_erg::design::certificate::not_covered(&d.guarantees)
                .map(|g| format!("{} ({})", g.constraint, g.margin))
                .collect();
            if !rows.is_empty() {
                return Err(format!(
                    "offline design: strict = 1 and the guarantee table has rows not covered: {}",
                    rows.join(", ")
                ));
            }
        }
        Ok(d)
    }
}

impl Model for Controller {
    const INFO: ModelInfo = ModelInfo {
        identifier: "uav_erg_controller",
        description: "Cascade multirotor controller with an Explicit Reference Governor (Tartaglione, Nicotra, Naldi, Garone): measured state and guidance reference in, thrust and body torque out, constraints on thrust, torque, attitude error, walls and spheres enforced",
        version: env!("CARGO_PKG_VERSION"),
        experiment: Experiment {
            start: 0.0,
            stop: 60.0,
            step: 0.001,
        },
    };
    const REALS: &'static [V] = R::TABLE;
    const INTEGERS: &'static [V] = I::TABLE;

    fn initialize(values: &mut Values, start_time: f64, log: &Logger) -> Result<Self, String> {
        let design = Self::design_for(values, log)?;
        let x0 = state_from(values).map_err(|e| format!("initial inputs: {e}"))?;
        let gov = Governor::new(&design, &x0, None).map_err(|e| format!("initial inputs: {e}"))?;
        let mut preview = gov;
        let out = preview.step(&design, &x0, &reference_from(values));
        write_outputs(values, &out);
        let mut rotors = Rotors::new(values, log)?;
        rotors.write(values);
        rotors.f_prev = None; // a preview: no command has been applied yet
        log.debug(
            EVENTS,
            &format!(
                "governor started at w = ({}, {}, {}), theta = {}",
                gov.w.x, gov.w.y, gov.w.z, gov.theta
            ),
        );
        let bw = design.params.erg.observer_bandwidth;
        Ok(Controller {
            obs: (bw > 0.0).then(|| DisturbanceObserver::new(bw)),
            design: Arc::new(design),
            gov,
            next: 0,
            t0: start_time,
            measured: false,
            key: params_key(values, R::TABLE, I::TABLE),
            rotors,
        })
    }

    fn do_step(&mut self, values: &mut Values, t: f64, h: f64, log: &Logger) -> Result<(), String> {
        let dt = self.design.params.erg.erg_step;
        let end = t + h;
        let tol = 1e-6 * dt;
        if self.t0 + self.next as f64 * dt >= end - tol {
            return Ok(());
        }
        if !self.measured
            && values[I::HOLD_UNTIL_MEASURED] == 1
            && STATE_INPUTS.iter().all(|&i| values[i] == 0.0)
        {
            while self.t0 + self.next as f64 * dt < end - tol {
                self.next += 1;
            }
            write_no_measurement(values, &self.gov);
            self.rotors.write(values);
            log.debug(
                EVENTS,
                &format!(
                    "t = {t}: no measurement yet (all-zero state): governor held, zero command"
                ),
            );
            return Ok(());
        }
        let x = state_from(values)?;
        self.measured = true;
        self.rotors
            .measure(values, &self.design.params.vehicle, &x, t);
        let r = reference_from(values);
        while self.t0 + self.next as f64 * dt < end - tol {
            let out = match &mut self.obs {
                None => self.gov.step(&self.design, &x, &r),
                Some(o) => {
                    o.update(&x.v, dt);
                    let out = self.gov.step_ff(&self.design, &x, &r, &o.estimate());
                    o.commanded(&self.design, out.thrust, &x);
                    out
                }
            };
            write_outputs(values, &out);
            self.next += 1;
        }
        self.rotors.write(values);
        Ok(())
    }

    fn save(&self, out: &mut Vec<u8>) {
        // the whole governor (the trajectory margins' last verified reference and the
        // verified jump's state too), then the clock
        for x in self.gov.to_words() {
            bytes::put_f64(out, x);
        }
        bytes::put_f64(out, self.t0);
        bytes::put_u64(out, self.next);
        bytes::put_u64(out, self.measured as u64);
        if let Some(o) = &self.obs {
            for x in o.to_array() {
                bytes::put_f64(out, x);
            }
        }
        self.rotors.save(out);
    }

    fn load(
        values: &Values,
        data: &[u8],
        current: Option<&Self>,
        log: &Logger,
    ) -> Result<Self, String> {
        let mut r = Reader::new(data);
        let mut words = [0.0; Governor::WORDS];
        for x in &mut words {
            *x = r.f64()?;
        }
        let gov = Governor::from_words(&words).map_err(|e| format!("FMU state: {e}"))?;
        let t0 = r.f64()?;
        let next = r.u64()?;
        let measured = r.u64()? != 0;
        let bw = values_bandwidth(values);
        let obs = if bw > 0.0 {
            let mut a = [0.0; DisturbanceObserver::WORDS];
            for x in &mut a {
                *x = r.f64()?;
            }
            Some(DisturbanceObserver::from_array(bw, &a))
        } else {
            None
        };
        let key = params_key(values, R::TABLE, I::TABLE);
        let design = match current {
            Some(c) if c.key == key => c.design.clone(),
            _ => Arc::new(Self::design_for(values, log)?),
        };
        let mut rotors = match current {
            Some(c) if c.key == key => c.rotors.clone(),
            _ => Rotors::new(values, log)?,
        };
        rotors.load(&mut r, &design.params.vehicle)?;
        r.finish()?;
        Ok(Controller {
            obs,
            design,
            gov,
            next,
            t0,
            measured,
            key,
            rotors,
        })
    }

    fn documentation() -> String {
        include_str!("../doc/controller.html").to_string()
    }
}
