//! Physical and numerical parameters of the plant (section 5 of the paper), validated at
//! construction. SI units; vectors in the body frame they belong to (payload frame F_P for the
//! attachment points P_b_i, UAV body frame, north-west-up, for the anchor offset).

use nalgebra::{UnitQuaternion, Vector3};

use acts_model::Obstacle;
use acts_shm_types::MAX_UAVS;

pub use crate::cable::CableParams;
use crate::check::{check_nonneg, check_pos, check_vec_finite, check_vec_pos};
use crate::error::PlantError;
use crate::sensor::SensorParams;
use crate::state::InitialState;

/// Standard gravity used by the paper (m/s^2).
pub const G: f64 = 9.81;

/// Tolerance on the initial anchor distance above the cable length (m).
pub const INITIAL_STRETCH_TOLERANCE: f64 = 1e-3;

/// Rigid box payload with uniform density (section 5: 1.5 kg box).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadParams {
    /// Mass (kg).
    pub mass: f64,
    /// Full edge lengths along the payload axes x, y, z (m).
    pub size: Vector3<f64>,
}

impl Default for PayloadParams {
    fn default() -> Self {
        Self {
            mass: 1.5,
            size: Vector3::new(0.6, 0.6, 0.2),
        }
    }
}

impl PayloadParams {
    /// Principal inertia of the uniform box about its centre of mass (kg m^2):
    /// I_x = m (b^2 + c^2) / 12 and cyclic.
    pub fn principal_inertia(&self) -> Vector3<f64> {
        let s2 = self.size.component_mul(&self.size);
        let k = self.mass / 12.0;
        Vector3::new(k * (s2.y + s2.z), k * (s2.x + s2.z), k * (s2.x + s2.y))
    }

    /// Half extents of the box (m).
    pub fn half_extents(&self) -> Vector3<f64> {
        self.size * 0.5
    }
}

/// Quadrotor rigid body and actuator limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavParams {
    /// Mass (kg), section 5: 0.7368 kg.
    pub mass: f64,
    /// TRUE principal inertia in the body frame (kg m^2), section 5: diag(0.005095, 0.005217,
    /// 0.009955). The controller uses a slightly different one on purpose.
    pub inertia: Vector3<f64>,
    /// Cable anchor A_i in the body frame relative to the centre of mass (m). Not at the CoM,
    /// as in the paper's SimScape model (Fig. 9a): the cable also applies a torque on the UAV.
    pub anchor_offset: Vector3<f64>,
    /// Radius of the sphere that stands for the UAV in clearance queries and, when obstacles are
    /// physical, in contacts (m).
    pub radius: f64,
    /// Upper clamp of the collective thrust (N). Default 20 N: ~2.8x the UAV's weight (7.23 N),
    /// ~2.2x the nominal hover thrust with a 1.5 kg payload on 8 cables at 40 deg (~9.1 N),
    /// the thrust-to-weight of a typical 0.7 kg quadrotor.
    pub thrust_max: f64,
    /// Per-axis clamp of the body torque |zeta_k| <= torque_max_k (N m). Default (0.5, 0.5, 0.1):
    /// ~3 N of differential thrust on a 0.17 m arm for roll/pitch, rotor drag for yaw.
    pub torque_max: Vector3<f64>,
}

impl Default for UavParams {
    fn default() -> Self {
        Self {
            mass: 0.7368,
            inertia: Vector3::new(0.005095, 0.005217, 0.009955),
            anchor_offset: Vector3::new(0.0, 0.0, -0.05),
            radius: 0.25,
            thrust_max: 20.0,
            torque_max: Vector3::new(0.5, 0.5, 0.1),
        }
    }
}

/// Time stepping and solver settings.
///
/// rapier 0.36 runs, per rapier step, `solver_iterations` TGS substeps, each with
/// `pgs_iterations` biased Gauss-Seidel sweeps and `stabilization_iterations` unbiased ones.
/// The defaults make every rope a stiff, critically damped axial spring (see
/// `rope_natural_frequency`) whose load sharing converges to the elastic statics solution:
/// with rapier's default (rigid ropes plus one relax sweep) the tensions of a redundant
/// (m > 6) configuration depend on the solver's history, and the stored velocities differ
/// from the position increments by up to several mm/s at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverParams {
    /// Plant step (s); inputs hold over a step (zero-order hold). Default 1 ms.
    pub dt: f64,
    /// rapier steps per plant step (each of dt / substeps). Default 1.
    pub substeps: usize,
    /// rapier `num_solver_iterations` (TGS substeps per rapier step). Default 4.
    pub solver_iterations: usize,
    /// rapier `num_internal_pgs_iterations` (biased sweeps per TGS substep). Default 4.
    pub pgs_iterations: usize,
    /// rapier `num_internal_stabilization_iterations` (unbiased sweeps per TGS substep).
    /// Default 0: no velocity "hidden state", so velocities are the position increments and
    /// the soft ropes behave as springs.
    pub stabilization_iterations: usize,
    /// Gravity magnitude g (m/s^2), along -z. Default 9.81.
    pub gravity: f64,
    /// Natural frequency of the rope constraints (Hz, rapier `SpringCoefficients`). rapier's
    /// soft constraint gives each rope the axial stiffness m_eff (2 pi f)^2, m_eff being the
    /// rope's effective mass. Default 100 Hz: ~3 um of stretch per N with the UAVs held,
    /// ~1e-5 relative; the cable is inextensible for the controller.
    pub rope_natural_frequency: f64,
    /// Damping ratio of the rope constraints. Default 1 (critically damped axial vibration).
    pub rope_damping_ratio: f64,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            substeps: 1,
            solver_iterations: 4,
            pgs_iterations: 4,
            stabilization_iterations: 0,
            gravity: G,
            rope_natural_frequency: 100.0,
            rope_damping_ratio: 1.0,
        }
    }
}

/// Everything the plant needs besides the initial state.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantParams {
    /// Payload box.
    pub payload: PayloadParams,
    /// Quadrotors (all alike).
    pub uav: UavParams,
    /// One entry per cable / UAV; m = `cables.len()`, 1..=16.
    pub cables: Vec<CableParams>,
    /// Time stepping.
    pub solver: SolverParams,
    /// Sensor noise.
    pub sensor: SensorParams,
    /// Obstacles for clearance (and contact, see `physical_obstacles`).
    pub obstacles: Vec<Obstacle>,
    /// Add the obstacles as fixed colliders, and a box / sphere collider to the payload / each
    /// UAV, so that contacts are physical. Cables never collide (rapier ropes are constraints).
    pub physical_obstacles: bool,
}

impl Default for PlantParams {
    /// 8 cables of 1 m attached on a 0.3 m circle on the payload's top face (z = +0.1 m).
    fn default() -> Self {
        Self {
            payload: PayloadParams::default(),
            uav: UavParams::default(),
            cables: CableParams::ring(8, 0.3, 0.1, 1.0),
            solver: SolverParams::default(),
            sensor: SensorParams::default(),
            obstacles: Vec::new(),
            physical_obstacles: true,
        }
    }
}

fn check_count(
    field: &str,
    v: usize,
    lo: usize,
    hi: usize,
    req: &'static str,
) -> Result<(), PlantError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(PlantError::param(field, v, req))
    }
}

impl PayloadParams {
    /// Checks mass and size.
    pub fn validate(&self) -> Result<(), PlantError> {
        check_pos("payload.mass", self.mass)?;
        check_vec_pos("payload.size", &self.size)
    }
}

impl UavParams {
    /// Checks mass, inertia (positive, triangle inequality), offsets and limits.
    pub fn validate(&self) -> Result<(), PlantError> {
        check_pos("uav.mass", self.mass)?;
        check_vec_pos("uav.inertia", &self.inertia)?;
        let j = self.inertia;
        if j.x + j.y < j.z || j.y + j.z < j.x || j.z + j.x < j.y {
            return Err(PlantError::param(
                "uav.inertia",
                (j.x, j.y, j.z),
                "principal moments satisfying the triangle inequality",
            ));
        }
        check_vec_finite("uav.anchor_offset", &self.anchor_offset)?;
        check_nonneg("uav.radius", self.radius)?;
        check_pos("uav.thrust_max", self.thrust_max)?;
        check_vec_pos("uav.torque_max", &self.torque_max)
    }
}

impl SolverParams {
    /// Checks dt, counts and gravity.
    pub fn validate(&self) -> Result<(), PlantError> {
        check_pos("solver.dt", self.dt)?;
        if self.dt > 0.1 {
            return Err(PlantError::param("solver.dt", self.dt, "<= 0.1 s"));
        }
        check_count("solver.substeps", self.substeps, 1, 1000, "in 1..=1000")?;
        check_count(
            "solver.solver_iterations",
            self.solver_iterations,
            1,
            1000,
            "in 1..=1000",
        )?;
        check_count(
            "solver.pgs_iterations",
            self.pgs_iterations,
            1,
            1000,
            "in 1..=1000",
        )?;
        check_count(
            "solver.stabilization_iterations",
            self.stabilization_iterations,
            0,
            1000,
            "in 0..=1000",
        )?;
        check_nonneg("solver.gravity", self.gravity)?;
        check_pos("solver.rope_natural_frequency", self.rope_natural_frequency)?;
        check_nonneg("solver.rope_damping_ratio", self.rope_damping_ratio)
    }
}

impl PlantParams {
    /// Number of cables / UAVs m.
    pub fn m(&self) -> usize {
        self.cables.len()
    }

    /// Validates every field; the error names the field and the value.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.payload.validate()?;
        self.uav.validate()?;
        check_count("cables.len", self.cables.len(), 1, MAX_UAVS, "in 1..=16")?;
        for (i, c) in self.cables.iter().enumerate() {
            check_vec_finite(&format!("cables[{i}].attachment"), &c.attachment)?;
            check_pos(&format!("cables[{i}].length"), c.length)?;
        }
        self.solver.validate()?;
        self.sensor.validate()?;
        Obstacle::validate_all(&self.obstacles)?;
        Ok(())
    }
}

impl InitialState {
    /// Payload at rest at `payload_position` with rotation `payload_orientation`; each cable i
    /// taut at its full length along the direction of elevation `elevation` (rad, above the
    /// payload's xy plane) and azimuth equal to the azimuth of its attachment point in F_P plus
    /// `(-1)^i * twist` (rad), rotated with the payload; UAVs at rest and level (identity
    /// orientation), their centre of mass placed so that the anchor A_i is at B_i + rho_i n_i
    /// (Eq. 1). With `twist = 0` and attachments on a ring every cable is radial and no cable
    /// can exert a yaw moment (the wrench matrix has rank 5); an alternating twist restores
    /// rank 6. A geometric start, not a trimmed hover (the UAVs are level and carry no thrust).
    pub fn symmetric(
        params: &PlantParams,
        payload_position: Vector3<f64>,
        payload_orientation: UnitQuaternion<f64>,
        elevation: f64,
        twist: f64,
    ) -> Self {
        let mut s = Self {
            payload_position,
            payload_orientation,
            ..Self::default()
        };
        for (i, c) in params.cables.iter().enumerate().take(MAX_UAVS) {
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let az = c.attachment.y.atan2(c.attachment.x) + sign * twist;
            let n_p = Vector3::new(
                elevation.cos() * az.cos(),
                elevation.cos() * az.sin(),
                elevation.sin(),
            );
            let b = payload_position + payload_orientation * c.attachment;
            let a = b + payload_orientation * n_p * c.length;
            s.uav[i].position = a - params.uav.anchor_offset;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_inertia_of_default_payload() {
        // 1.5/12 * (0.36 + 0.04) = 0.05, 1.5/12 * 0.72 = 0.09
        let j = PayloadParams::default().principal_inertia();
        assert!((j.x - 0.05).abs() < 1e-15);
        assert!((j.y - 0.05).abs() < 1e-15);
        assert!((j.z - 0.09).abs() < 1e-15);
    }

    #[test]
    fn defaults_are_valid() {
        PlantParams::default().validate().unwrap();
    }
}
