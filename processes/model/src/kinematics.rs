//! Cable kinematics (section 3.1): loop closure (Eqs. 1-2), cable rates (Eqs. 6-8),
//! Jacobians (Eqs. 13-14), wrench matrix (Eq. 21) and the forward kinematics of Remark 1 and
//! Prop. 1 (Eqs. 4-5, 9-12).
//!
//! World frame, SI units. `x_dot = [p_dot; omega]`, `x_ddot = [p_ddot; omega_dot]`, omega in
//! the world frame. `b_i = R P_b_i`; `n_i` unit from `B_i` to `A_i`; `rho_i` fixed length.
//!
//! Note on Eqs. 11-12: the printed accelerations omit the velocity-product term
//! `G_dot x_dot`, whose block `i` is `omega x (omega x b_i)` (the centripetal acceleration of
//! `B_i`, from `d/dt b_i = omega x b_i`). The exact decomposition of `chi_ddot` into
//! `R(N)` and `K(N)` is Eq. 11 `+ N N^T G_dot x_dot` and Eq. 12 `+ (I - N N^T) G_dot x_dot`;
//! [`forward_kinematics`] returns the exact terms (they vanish for `omega = 0`).

use crate::so3::skew;
use crate::{
    CableJacobian, CablesMatrix, MAX_STACKED, MIN_CABLE_LENGTH, ModelError, PerCable, WrenchMatrix,
    check_lengths, check_unit,
};
use nalgebra::{Matrix3, SVector, Vector3, Vector6};

const ZERO3: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// Attachment points in the world frame, `b_i = R P_b_i` (Eq. 1).
pub fn attachment_points(
    r: &Matrix3<f64>,
    pb: &[Vector3<f64>],
) -> Result<PerCable<Vector3<f64>>, ModelError> {
    check_lengths(pb.len(), &[])?;
    let mut b = [ZERO3; crate::MAX_CABLES];
    for (bi, pbi) in b.iter_mut().zip(pb) {
        *bi = r * pbi;
    }
    Ok(b)
}

/// Cable directions and lengths from the anchors (Eq. 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableGeometry {
    /// Number of active cables.
    pub m: usize,
    /// Unit directions `n_i` from `B_i` to `A_i`.
    pub n: PerCable<Vector3<f64>>,
    /// Lengths `rho_i = |a_i - p - b_i|` (m).
    pub rho: PerCable<f64>,
}

/// `n_i` and `rho_i` from the loop closure `rho_i n_i = a_i - p - R P_b_i` (Eq. 1).
pub fn cable_directions(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    pb: &[Vector3<f64>],
    a: &[Vector3<f64>],
) -> Result<CableGeometry, ModelError> {
    let m = pb.len();
    check_lengths(m, &[("a", a.len())])?;
    let mut out = CableGeometry {
        m,
        n: [ZERO3; crate::MAX_CABLES],
        rho: [0.0; crate::MAX_CABLES],
    };
    for i in 0..m {
        let l = a[i] - p - r * pb[i];
        let rho = l.norm();
        if rho.is_nan() || rho <= MIN_CABLE_LENGTH {
            return Err(ModelError::DegenerateCable { index: i });
        }
        out.n[i] = l / rho;
        out.rho[i] = rho;
    }
    Ok(out)
}

/// Anchor positions `a_i = p + R P_b_i + rho_i n_i` (Eq. 2).
pub fn anchor_positions(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    pb: &[Vector3<f64>],
    n: &[Vector3<f64>],
    rho: &[f64],
) -> Result<PerCable<Vector3<f64>>, ModelError> {
    let m = pb.len();
    check_lengths(m, &[("n", n.len()), ("rho", rho.len())])?;
    let mut a = [ZERO3; crate::MAX_CABLES];
    for i in 0..m {
        a[i] = p + r * pb[i] + n[i] * rho[i];
    }
    Ok(a)
}

/// Stacked `G = [I3, -[b_i]x]` (3m x 6): block `i` maps `x_dot` to the velocity of `B_i`.
pub fn stacked_g(b: &[Vector3<f64>]) -> Result<CableJacobian, ModelError> {
    check_lengths(b.len(), &[])?;
    let mut g = CableJacobian::zeros();
    for (i, bi) in b.iter().enumerate() {
        g.fixed_view_mut::<3, 3>(3 * i, 0)
            .copy_from(&Matrix3::identity());
        g.fixed_view_mut::<3, 3>(3 * i, 3).copy_from(&(-skew(bi)));
    }
    Ok(g)
}

/// `J_R = N N^T G` (Eq. 13), 3m x 6.
pub fn j_r(n: &[Vector3<f64>], b: &[Vector3<f64>]) -> Result<CableJacobian, ModelError> {
    projected_g(n, b, true)
}

/// `J_K = (I - N N^T) G` (Eq. 14), 3m x 6.
pub fn j_k(n: &[Vector3<f64>], b: &[Vector3<f64>]) -> Result<CableJacobian, ModelError> {
    projected_g(n, b, false)
}

fn projected_g(
    n: &[Vector3<f64>],
    b: &[Vector3<f64>],
    range: bool,
) -> Result<CableJacobian, ModelError> {
    check_lengths(n.len(), &[("b", b.len())])?;
    check_unit(n)?;
    let mut j = CableJacobian::zeros();
    for (i, (ni, bi)) in n.iter().zip(b).enumerate() {
        let nnt = ni * ni.transpose();
        let proj = if range {
            nnt
        } else {
            Matrix3::identity() - nnt
        };
        j.fixed_view_mut::<3, 3>(3 * i, 0).copy_from(&proj);
        j.fixed_view_mut::<3, 3>(3 * i, 3)
            .copy_from(&(-proj * skew(bi)));
    }
    Ok(j)
}

/// Block-diagonal cables configuration matrix `N` (Eq. 3), 3m x m.
pub fn cables_matrix(n: &[Vector3<f64>]) -> Result<CablesMatrix, ModelError> {
    check_lengths(n.len(), &[])?;
    let mut big_n = CablesMatrix::zeros();
    for (i, ni) in n.iter().enumerate() {
        big_n.fixed_view_mut::<3, 1>(3 * i, i).copy_from(ni);
    }
    Ok(big_n)
}

/// Wrench matrix `J_R^T N` (Eq. 21): column `i` is `[n_i; b_i x n_i]`, so that the cable
/// wrench on the payload about `p` is `W t`.
pub fn wrench_matrix(n: &[Vector3<f64>], b: &[Vector3<f64>]) -> Result<WrenchMatrix, ModelError> {
    check_lengths(n.len(), &[("b", b.len())])?;
    let mut w = WrenchMatrix::zeros();
    for (i, (ni, bi)) in n.iter().zip(b).enumerate() {
        w.fixed_view_mut::<3, 1>(0, i).copy_from(ni);
        w.fixed_view_mut::<3, 1>(3, i).copy_from(&bi.cross(ni));
    }
    Ok(w)
}

/// Stacks `m` per-cable vectors into `chi = [a_1; ...; a_m]` (3m active rows).
pub fn stack(v: &PerCable<Vector3<f64>>, m: usize) -> SVector<f64, MAX_STACKED> {
    let mut s = SVector::<f64, MAX_STACKED>::zeros();
    for (i, vi) in v.iter().take(m.min(crate::MAX_CABLES)).enumerate() {
        s.fixed_rows_mut::<3>(3 * i).copy_from(vi);
    }
    s
}

/// The part of the cable angular velocity orthogonal to `n`: `n x n_dot` (Eq. 6 inverted).
pub fn cable_angular_velocity(n: &Vector3<f64>, n_dot: &Vector3<f64>) -> Vector3<f64> {
    n.cross(n_dot)
}

/// Advances a unit vector with angular velocity `omega` over `dt` by the exact rotation of
/// angle `|omega| dt` about `omega`, then renormalises. `None` if `n` is zero or non-finite.
pub fn integrate_unit_vector(
    n: &Vector3<f64>,
    omega: &Vector3<f64>,
    dt: f64,
) -> Option<Vector3<f64>> {
    let phi = omega * dt;
    let angle = phi.norm();
    let rotated = if angle > 0.0 {
        let k = phi / angle;
        let (s, c) = angle.sin_cos();
        // Rodrigues.
        n * c + k.cross(n) * s + k * (k.dot(n) * (1.0 - c))
    } else {
        *n
    };
    let norm = rotated.norm();
    if norm > 0.0 && norm.is_finite() {
        Some(rotated / norm)
    } else {
        None
    }
}

/// Payload pose, twist and acceleration (world frame, omega and omega_dot in world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadMotion {
    /// Position `p` of the origin of F_P (m).
    pub p: Vector3<f64>,
    /// Orientation `R = W_R_P`.
    pub r: Matrix3<f64>,
    /// Twist `x_dot = [p_dot; omega]`.
    pub twist: Vector6<f64>,
    /// Acceleration `x_ddot = [p_ddot; omega_dot]`.
    pub accel: Vector6<f64>,
}

/// Cable configuration and its assigned rates (Remark 1): `N`, `W`, `W_dot`, `rho`.
#[derive(Debug, Clone, Copy)]
pub struct CableMotion<'a> {
    /// Unit directions `n_i`.
    pub n: &'a [Vector3<f64>],
    /// Cable angular velocities `omega_i` (world), blocks of `W` (Eq. 8).
    pub omega: &'a [Vector3<f64>],
    /// Cable angular accelerations `omega_dot_i` (world), blocks of `W_dot` (Eq. 8).
    pub omega_dot: &'a [Vector3<f64>],
    /// Cable lengths `rho_i` (m).
    pub rho: &'a [f64],
}

/// Anchor positions, velocities and accelerations, with the decomposition of Prop. 1.
/// Every array holds `m` active entries (block `i` of the stacked `3m` vectors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorKinematics {
    /// Number of active cables.
    pub m: usize,
    /// Attachment points `b_i = R P_b_i`.
    pub b: PerCable<Vector3<f64>>,
    /// `n_dot_i = omega_i x n_i` (Eq. 6).
    pub n_dot: PerCable<Vector3<f64>>,
    /// `n_ddot_i = omega_dot_i x n_i + omega_i x n_dot_i` (Eq. 7).
    pub n_ddot: PerCable<Vector3<f64>>,
    /// Anchors `a_i` (`chi`, Eq. 2).
    pub a: PerCable<Vector3<f64>>,
    /// Anchor velocities (`chi_dot`, Eq. 4).
    pub a_dot: PerCable<Vector3<f64>>,
    /// Anchor accelerations (`chi_ddot`, Eq. 5).
    pub a_ddot: PerCable<Vector3<f64>>,
    /// `chi_R_dot = J_R x_dot` (Eq. 9), along the cables.
    pub chi_r_dot: PerCable<Vector3<f64>>,
    /// `chi_K_dot = J_K x_dot + N_dot rho` (Eq. 10), orthogonal to the cables.
    pub chi_k_dot: PerCable<Vector3<f64>>,
    /// `chi_R_ddot = J_R x_ddot - N N_dot^T N_dot rho + N N^T G_dot x_dot` (Eq. 11, exact).
    pub chi_r_ddot: PerCable<Vector3<f64>>,
    /// `chi_K_ddot = J_K x_ddot + N_ddot rho + N N_dot^T N_dot rho + (I - N N^T) G_dot x_dot`
    /// (Eq. 12, exact).
    pub chi_k_ddot: PerCable<Vector3<f64>>,
    /// Apparent acceleration `n_i |n_dot_i|^2 rho_i` (block of `N N_dot^T N_dot rho`, Remark 2).
    pub apparent: PerCable<Vector3<f64>>,
    /// Velocity-product term `omega x (omega x b_i)` (block of `G_dot x_dot`), missing in
    /// the printed Eqs. 11-12.
    pub velocity_product: PerCable<Vector3<f64>>,
}

/// Forward kinematics of Remark 1 and Prop. 1: anchors, their velocities and accelerations
/// from the payload motion and the assigned cable configuration and rates.
pub fn forward_kinematics(
    payload: &PayloadMotion,
    pb: &[Vector3<f64>],
    cables: &CableMotion<'_>,
) -> Result<AnchorKinematics, ModelError> {
    let m = pb.len();
    check_lengths(
        m,
        &[
            ("n", cables.n.len()),
            ("omega", cables.omega.len()),
            ("omega_dot", cables.omega_dot.len()),
            ("rho", cables.rho.len()),
        ],
    )?;
    check_unit(cables.n)?;
    let z = [ZERO3; crate::MAX_CABLES];
    let mut k = AnchorKinematics {
        m,
        b: z,
        n_dot: z,
        n_ddot: z,
        a: z,
        a_dot: z,
        a_ddot: z,
        chi_r_dot: z,
        chi_k_dot: z,
        chi_r_ddot: z,
        chi_k_ddot: z,
        apparent: z,
        velocity_product: z,
    };
    let p_dot = payload.twist.fixed_rows::<3>(0).into_owned();
    let omega = payload.twist.fixed_rows::<3>(3).into_owned();
    let p_ddot = payload.accel.fixed_rows::<3>(0).into_owned();
    let omega_dot = payload.accel.fixed_rows::<3>(3).into_owned();
    for (i, pbi) in pb.iter().enumerate() {
        let n = cables.n[i];
        let rho = cables.rho[i];
        let b = payload.r * pbi;
        let n_dot = cables.omega[i].cross(&n); // Eq. 6
        let n_ddot = cables.omega_dot[i].cross(&n) + cables.omega[i].cross(&n_dot); // Eq. 7
        // Velocity and acceleration of B_i: G x_dot, G x_ddot + G_dot x_dot.
        let xi_dot = p_dot + omega.cross(&b);
        let g_xddot = p_ddot + omega_dot.cross(&b);
        let vel_prod = omega.cross(&omega.cross(&b));
        let proj_r = n * n.transpose();
        let proj_k = Matrix3::identity() - proj_r;
        let apparent = n * (n_dot.norm_squared() * rho);

        k.b[i] = b;
        k.n_dot[i] = n_dot;
        k.n_ddot[i] = n_ddot;
        k.a[i] = payload.p + b + n * rho; // Eq. 2
        k.chi_r_dot[i] = proj_r * xi_dot; // Eq. 9
        k.chi_k_dot[i] = proj_k * xi_dot + n_dot * rho; // Eq. 10
        k.chi_r_ddot[i] = proj_r * g_xddot - apparent + proj_r * vel_prod; // Eq. 11 (+ G_dot)
        k.chi_k_ddot[i] = proj_k * g_xddot + n_ddot * rho + apparent + proj_k * vel_prod; // Eq. 12 (+ G_dot)
        k.a_dot[i] = k.chi_r_dot[i] + k.chi_k_dot[i]; // Eq. 4
        k.a_ddot[i] = k.chi_r_ddot[i] + k.chi_k_ddot[i]; // Eq. 5
        k.apparent[i] = apparent;
        k.velocity_product[i] = vel_prod;
    }
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MAX_CABLES;

    #[test]
    fn integrator_quarter_turn() {
        let n = integrate_unit_vector(
            &Vector3::x(),
            &Vector3::new(0.0, 0.0, 0.5 * std::f64::consts::PI),
            1.0,
        )
        .unwrap();
        assert!((n - Vector3::y()).norm() < 1e-15);
        assert!(integrate_unit_vector(&Vector3::zeros(), &Vector3::x(), 0.1).is_none());
    }

    #[test]
    fn integrator_matches_constant_rate_for_many_steps() {
        // 1000 steps of 1 ms with omega = 2 rad/s about y rotate x by 2 rad about y.
        let omega = Vector3::new(0.0, 2.0, 0.0);
        let mut n = Vector3::x();
        for _ in 0..1000 {
            n = integrate_unit_vector(&n, &omega, 1e-3).unwrap();
        }
        let expected = Vector3::new(2f64.cos(), 0.0, -(2f64.sin()));
        assert!((n - expected).norm() < 1e-12);
        assert!((n.norm() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn loop_closure_round_trip() {
        let p = Vector3::new(0.5, -1.0, 2.0);
        let r = crate::rotation_from_rpy(&Vector3::new(0.1, -0.2, 0.7));
        let pb = [Vector3::new(0.2, 0.1, 0.05), Vector3::new(-0.2, 0.1, 0.05)];
        let n = [
            crate::direction_from_angles(0.7, 0.3),
            crate::direction_from_angles(0.6, 2.8),
        ];
        let rho = [1.0, 1.5];
        let a = anchor_positions(&p, &r, &pb, &n, &rho).unwrap();
        let g = cable_directions(&p, &r, &pb, &a[..2]).unwrap();
        assert_eq!(g.m, 2);
        for i in 0..2 {
            assert!((g.n[i] - n[i]).norm() < 1e-14);
            assert!((g.rho[i] - rho[i]).abs() < 1e-14);
        }
        assert_eq!(g.rho[2], 0.0);
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let v = [Vector3::x(); MAX_CABLES + 1];
        assert_eq!(
            stacked_g(&v),
            Err(ModelError::TooManyCables { m: MAX_CABLES + 1 })
        );
        assert!(matches!(
            wrench_matrix(&v[..3], &v[..2]),
            Err(ModelError::LengthMismatch {
                what: "b",
                expected: 3,
                found: 2
            })
        ));
        let p = Vector3::zeros();
        let r = Matrix3::identity();
        assert_eq!(
            cable_directions(&p, &r, &[Vector3::x()], &[Vector3::x()]),
            Err(ModelError::DegenerateCable { index: 0 })
        );
        assert!(matches!(
            j_r(&[Vector3::new(0.0, 0.0, 2.0)], &[Vector3::x()]),
            Err(ModelError::NotUnitDirection { index: 0, .. })
        ));
    }

    #[test]
    fn hanging_payload_wrench() {
        // Four vertical cables at the corners of a square: the wrench matrix maps equal
        // tensions t to a pure vertical force 4t and zero moment.
        let b: Vec<Vector3<f64>> = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
            .iter()
            .map(|&(x, y)| Vector3::new(0.2 * x, 0.1 * y, 0.0))
            .collect();
        let n = [Vector3::z(); 4];
        let w = wrench_matrix(&n, &b).unwrap();
        let mut t = nalgebra::SVector::<f64, MAX_CABLES>::zeros();
        t.fixed_rows_mut::<4>(0).fill(2.5);
        let wrench = w * t;
        assert!((wrench - Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0)).norm() < 1e-14);
        // Pulling only the +x corners tilts the payload: moment about -y (b x n = (0.2,..) x z).
        t.fixed_rows_mut::<4>(0)
            .copy_from(&nalgebra::Vector4::new(1.0, 0.0, 0.0, 1.0));
        let wrench = w * t;
        assert!((wrench[4] - (-0.4)).abs() < 1e-14);
    }
}
