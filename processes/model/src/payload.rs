//! Payload rigid-body dynamics (Eqs. 16-20) with a general centre-of-mass offset.
//!
//! `B_P(x) x_ddot + C_P(x, x_dot) x_dot - g_P(x) = w`, with the twist `x_dot = [p_dot; omega]`
//! of the origin of F_P (omega in world) and `w = J_R^T N t` the cable wrench about that
//! origin, in the world frame (Eq. 16). `c = R c_P` is the offset from the origin of F_P to
//! the centre of mass, `I_W = R I_C R^T` the inertia about the CoM in world axes.
//!
//! Eq. 20 is garbled in the extracted text; `g_P` here is gravity acting at the CoM: force
//! `-m g e3` and moment `c x (-m g e3) = (-m g c_y, m g c_x, 0)` about the origin of F_P,
//! i.e. `g_P = [0, 0, -m g, -m g c_y, m g c_x, 0]` with `c` in WORLD axes.

use crate::so3::skew;
use crate::{GRAVITY, ParamError};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Mass properties of the payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadInertia {
    mass: f64,
    inertia_com: Matrix3<f64>,
    c_p: Vector3<f64>,
}

impl PayloadInertia {
    /// Validates and builds the mass properties: `mass` (kg) > 0, `inertia_com` (kg m^2, about
    /// the CoM, F_P axes) symmetric with positive principal moments obeying the triangle
    /// inequality, `c_p` (m, in F_P) finite.
    pub fn new(
        mass: f64,
        inertia_com: Matrix3<f64>,
        c_p: Vector3<f64>,
    ) -> Result<Self, ParamError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(ParamError::new("mass", mass));
        }
        validate_inertia("inertia_com", &inertia_com)?;
        for &c in c_p.iter() {
            if !c.is_finite() {
                return Err(ParamError::new("c_p", c));
            }
        }
        Ok(Self {
            mass,
            inertia_com,
            c_p,
        })
    }

    /// Solid box of side lengths `size` (m) with its CoM at the origin of F_P.
    pub fn solid_box(mass: f64, size: Vector3<f64>) -> Result<Self, ParamError> {
        for &s in size.iter() {
            if !(s.is_finite() && s > 0.0) {
                return Err(ParamError::new("size", s));
            }
        }
        let k = mass / 12.0;
        let (x2, y2, z2) = (size.x * size.x, size.y * size.y, size.z * size.z);
        let inertia =
            Matrix3::from_diagonal(&Vector3::new(k * (y2 + z2), k * (x2 + z2), k * (x2 + y2)));
        Self::new(mass, inertia, Vector3::zeros())
    }

    /// Mass `m_P` (kg).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Inertia about the CoM in F_P axes (`C I_C`, kg m^2).
    pub fn inertia_com(&self) -> &Matrix3<f64> {
        &self.inertia_com
    }

    /// CoM offset from the origin of F_P, in F_P (m).
    pub fn c_p(&self) -> &Vector3<f64> {
        &self.c_p
    }

    /// CoM offset in world axes, `c = R c_P`.
    pub fn c_world(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        r * self.c_p
    }

    /// `H_P = R I_C R^T + m [c]x [c]x^T` (Eq. 18).
    pub fn h_p(&self, r: &Matrix3<f64>) -> Matrix3<f64> {
        let cx = skew(&self.c_world(r));
        r * self.inertia_com * r.transpose() + cx * cx.transpose() * self.mass
    }

    /// Inertia matrix `B_P` (Eq. 17), symmetric positive definite.
    pub fn mass_matrix(&self, r: &Matrix3<f64>) -> Matrix6<f64> {
        let m = self.mass;
        let cx = skew(&self.c_world(r));
        let mut b = Matrix6::zeros();
        b.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        b.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(cx.transpose() * m));
        b.fixed_view_mut::<3, 3>(3, 0).copy_from(&(cx * m));
        b.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.h_p(r));
        b
    }

    /// Centrifugal and Coriolis term `C_P x_dot = [m w x (w x c); w x H_P w]` (Eq. 19).
    pub fn coriolis(&self, r: &Matrix3<f64>, twist: &Vector6<f64>) -> Vector6<f64> {
        let w = twist.fixed_rows::<3>(3).into_owned();
        let c = self.c_world(r);
        let top = w.cross(&w.cross(&c)) * self.mass;
        let bottom = w.cross(&(self.h_p(r) * w));
        Vector6::new(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z)
    }

    /// Gravity wrench `g_P` about the origin of F_P (Eq. 20, see the module note).
    pub fn gravity(&self, r: &Matrix3<f64>) -> Vector6<f64> {
        let f = Vector3::new(0.0, 0.0, -self.mass * GRAVITY);
        let mu = self.c_world(r).cross(&f);
        Vector6::new(f.x, f.y, f.z, mu.x, mu.y, mu.z)
    }

    /// Forward dynamics: `x_ddot = B_P^-1 (w - C_P x_dot + g_P)` for a cable wrench `w`
    /// (Eq. 16). `None` if `B_P` is not positive definite (non-finite input).
    pub fn acceleration(
        &self,
        r: &Matrix3<f64>,
        twist: &Vector6<f64>,
        wrench: &Vector6<f64>,
    ) -> Option<Vector6<f64>> {
        let rhs = wrench - self.coriolis(r, twist) + self.gravity(r);
        self.mass_matrix(r).cholesky().map(|c| c.solve(&rhs))
    }
}

/// Rigid-body inertia check: finite, symmetric, principal moments positive and satisfying
/// the triangle inequality `I1 + I2 >= I3`.
pub(crate) fn validate_inertia(field: &'static str, j: &Matrix3<f64>) -> Result<(), ParamError> {
    for &x in j.iter() {
        if !x.is_finite() {
            return Err(ParamError::new(field, x));
        }
    }
    let asym = (j - j.transpose()).abs().max();
    if asym > 1e-9 * j.abs().max().max(1e-300) {
        return Err(ParamError::new(field, asym));
    }
    let eig = j.symmetric_eigenvalues();
    for k in 0..3 {
        if eig[k].is_nan() || eig[k] <= 0.0 {
            return Err(ParamError::new(field, eig[k]));
        }
        let others = eig[(k + 1) % 3] + eig[(k + 2) % 3];
        if others < eig[k] * (1.0 - 1e-9) {
            return Err(ParamError::new(field, eig[k]));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation_from_rpy;

    #[test]
    fn gravity_for_centred_com_is_pure_weight() {
        let p = PayloadInertia::solid_box(1.5, Vector3::new(0.4, 0.3, 0.2)).unwrap();
        let r = rotation_from_rpy(&Vector3::new(0.3, -0.2, 1.0));
        let g = p.gravity(&r);
        assert!((g - Vector6::new(0.0, 0.0, -1.5 * 9.81, 0.0, 0.0, 0.0)).norm() < 1e-14);
    }

    #[test]
    fn gravity_with_offset_com_matches_eq_20_entries() {
        // c_P = (0.1, -0.05, 0.2) at R = I: g_P = [0, 0, -m g, -m g c_y, m g c_x, 0].
        let m = 2.0;
        let c = Vector3::new(0.1, -0.05, 0.2);
        let p = PayloadInertia::new(m, Matrix3::identity() * 0.05, c).unwrap();
        let g = p.gravity(&Matrix3::identity());
        let mg = m * 9.81;
        let expected = Vector6::new(0.0, 0.0, -mg, -mg * c.y, mg * c.x, 0.0);
        assert!((g - expected).norm() < 1e-14);
        // A CoM on the +x side makes gravity pitch the payload nose-down: moment along +y
        // (rotation about +y moves +x toward -z).
        assert!(g[4] > 0.0);
    }

    #[test]
    fn static_hang_needs_weight_and_moment() {
        // Free payload under its own weight falls at g with no spin (c = 0).
        let p = PayloadInertia::solid_box(1.5, Vector3::new(0.4, 0.3, 0.2)).unwrap();
        let acc = p
            .acceleration(&Matrix3::identity(), &Vector6::zeros(), &Vector6::zeros())
            .unwrap();
        assert!((acc - Vector6::new(0.0, 0.0, -9.81, 0.0, 0.0, 0.0)).norm() < 1e-12);
        // Supporting it with +m g e3 gives zero acceleration.
        let w = Vector6::new(0.0, 0.0, 1.5 * 9.81, 0.0, 0.0, 0.0);
        let acc = p
            .acceleration(&Matrix3::identity(), &Vector6::zeros(), &w)
            .unwrap();
        assert!(acc.norm() < 1e-12);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let e = PayloadInertia::new(-1.0, Matrix3::identity(), Vector3::zeros()).unwrap_err();
        assert_eq!(e.field, "mass");
        assert_eq!(e.value, -1.0);
        // Principal moments (1, 1, 3) violate the triangle inequality.
        let bad = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
        assert_eq!(
            PayloadInertia::new(1.0, bad, Vector3::zeros())
                .unwrap_err()
                .field,
            "inertia_com"
        );
        let mut asym = Matrix3::identity();
        asym[(0, 1)] = 0.1;
        assert!(PayloadInertia::new(1.0, asym, Vector3::zeros()).is_err());
        assert_eq!(
            PayloadInertia::new(1.0, Matrix3::identity(), Vector3::new(f64::NAN, 0.0, 0.0))
                .unwrap_err()
                .field,
            "c_p"
        );
    }
}
