//! Quadrotor model (Eqs. 23-24), for tests and for the controller's own checks. The physics
//! plant must not use it (it is the independent check of the controller).
//!
//! Body frame north-west-up at the CoM (= anchor, Assumption 1), thrust `tau` along body +z.
//! `m a_ddot = -m g e3 + tau R e3 - n t` (Eq. 23), `R = W_R_Q`, the cable pulls the UAV with
//! `-t n`. `J Q_omega_dot = -Q_omega x J Q_omega + zeta` (Eq. 24), body rates and torque.

use crate::payload::validate_inertia;
use crate::{GRAVITY, ParamError};
use nalgebra::{Matrix3, Vector3};

/// Mass and inertia of one quadrotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorModel {
    mass: f64,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
}

impl QuadrotorModel {
    /// Validates `mass` (kg) > 0 and `inertia` (kg m^2, body frame, rigid-body valid).
    pub fn new(mass: f64, inertia: Matrix3<f64>) -> Result<Self, ParamError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(ParamError::new("mass", mass));
        }
        validate_inertia("inertia", &inertia)?;
        let inertia_inv = inertia
            .try_inverse()
            .ok_or(ParamError::new("inertia", inertia.determinant()))?;
        Ok(Self {
            mass,
            inertia,
            inertia_inv,
        })
    }

    /// Mass (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia in the body frame (kg m^2).
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.inertia
    }

    /// Translational acceleration `a_ddot` (Eq. 23) for thrust `tau` (N), attitude `r`,
    /// cable direction `n` (payload to UAV) and tension `t` (N).
    pub fn translational_acceleration(
        &self,
        r: &Matrix3<f64>,
        tau: f64,
        n: &Vector3<f64>,
        t: f64,
    ) -> Vector3<f64> {
        (r * Vector3::z() * tau - n * t) / self.mass - Vector3::z() * GRAVITY
    }

    /// Body angular acceleration `Q_omega_dot` (Eq. 24) for body rates `omega` and torque `zeta`.
    pub fn angular_acceleration(&self, omega: &Vector3<f64>, zeta: &Vector3<f64>) -> Vector3<f64> {
        self.inertia_inv * (zeta - omega.cross(&(self.inertia * omega)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uav() -> QuadrotorModel {
        QuadrotorModel::new(
            0.7368,
            Matrix3::from_diagonal(&Vector3::new(0.005095, 0.005217, 0.009955)),
        )
        .unwrap()
    }

    #[test]
    fn hover_thrust_balances_weight_and_vertical_cable_pull() {
        let q = uav();
        let n = Vector3::new(0.0, 0.0, 1.0);
        let t = 2.0;
        let acc = q.translational_acceleration(&Matrix3::identity(), 0.7368 * 9.81 + t, &n, t);
        assert!(acc.norm() < 1e-14);
        // Without thrust the UAV falls faster than g, pulled down by the cable.
        let acc = q.translational_acceleration(&Matrix3::identity(), 0.0, &n, t);
        assert!((acc.z - (-9.81 - t / 0.7368)).abs() < 1e-12);
    }

    #[test]
    fn spin_about_principal_axis_is_steady_and_off_axis_precesses() {
        let q = uav();
        let acc = q.angular_acceleration(&Vector3::new(0.0, 0.0, 5.0), &Vector3::zeros());
        assert!(acc.norm() < 1e-12);
        // Spin about x and z: Euler's equation gives Jy wy_dot = (Jz - Jx) wz wx.
        let w = Vector3::new(2.0, 0.0, 3.0);
        let acc = q.angular_acceleration(&w, &Vector3::zeros());
        let expected_y = (0.009955 - 0.005095) * 3.0 * 2.0 / 0.005217;
        assert!((acc.y - expected_y).abs() < 1e-9 && acc.x.abs() < 1e-12 && acc.z.abs() < 1e-12);
        // Torque-free motion keeps the kinetic energy: omega . J omega_dot = 0.
        let w = Vector3::new(1.3, -0.7, 2.2);
        let acc = q.angular_acceleration(&w, &Vector3::zeros());
        assert!(w.dot(&(q.inertia() * acc)).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert_eq!(
            QuadrotorModel::new(0.0, Matrix3::identity())
                .unwrap_err()
                .field,
            "mass"
        );
        assert_eq!(
            QuadrotorModel::new(1.0, -Matrix3::identity())
                .unwrap_err()
                .field,
            "inertia"
        );
    }
}
