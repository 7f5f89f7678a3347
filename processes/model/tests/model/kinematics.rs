//! Properties of the cable kinematics (Eqs. 1-14, 21) and finite-difference checks of the
//! forward kinematics (Eqs. 4-5, 9-12).

use crate::common;

use acts_model::{
    CableMotion, MAX_CABLES, PayloadMotion, anchor_positions, attachment_points, cable_directions,
    cables_matrix, forward_kinematics, j_k, j_r, rotation_exp, stack, stacked_g, wrench_matrix,
};
use common::{Cable, cables, config, rotation, vec3, vec6};
use nalgebra::{Matrix3, Vector3, Vector6};
use proptest::prelude::*;

/// Per-cable columns: attachment points, directions, angular velocities and accelerations.
struct Columns {
    pb: Vec<Vector3<f64>>,
    n: Vec<Vector3<f64>>,
    omega: Vec<Vector3<f64>>,
    omega_dot: Vec<Vector3<f64>>,
    rho: Vec<f64>,
}

fn split(c: &[Cable]) -> Columns {
    Columns {
        pb: c.iter().map(|c| c.pb).collect(),
        n: c.iter().map(|c| c.n).collect(),
        omega: c.iter().map(|c| c.omega).collect(),
        omega_dot: c.iter().map(|c| c.omega_dot).collect(),
        rho: c.iter().map(|c| c.rho).collect(),
    }
}

/// Payload and cables moving with constant (angular) accelerations around t = 0:
/// `p(t) = p + v t + a t^2/2`, `R(t) = exp(w t + w_dot t^2/2) R`, `n_i(t) = exp(..) n_i`.
/// At t = 0 their rates are exactly (v, w, a, w_dot) and (omega_i, omega_dot_i).
struct Trajectory<'a> {
    p: Vector3<f64>,
    r: Matrix3<f64>,
    twist: Vector6<f64>,
    accel: Vector6<f64>,
    cables: &'a [Cable],
}

impl Trajectory<'_> {
    fn anchors(&self, t: f64) -> Vec<Vector3<f64>> {
        let v = self.twist.fixed_rows::<3>(0).into_owned();
        let w = self.twist.fixed_rows::<3>(3).into_owned();
        let a = self.accel.fixed_rows::<3>(0).into_owned();
        let w_dot = self.accel.fixed_rows::<3>(3).into_owned();
        let p = self.p + v * t + a * (0.5 * t * t);
        let r = rotation_exp(&(w * t + w_dot * (0.5 * t * t))) * self.r;
        self.cables
            .iter()
            .map(|c| {
                let n = rotation_exp(&(c.omega * t + c.omega_dot * (0.5 * t * t))) * c.n;
                p + r * c.pb + n * c.rho
            })
            .collect()
    }
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn range_and_null_jacobians_sum_to_g(r in rotation(), c in cables()) {
        let Columns { pb, n, .. } = split(&c);
        let b = attachment_points(&r, &pb).unwrap();
        let b = &b[..c.len()];
        let sum = j_r(&n, b).unwrap() + j_k(&n, b).unwrap();
        prop_assert!((sum - stacked_g(b).unwrap()).norm() < 1e-12);
    }

    #[test]
    fn null_jacobian_is_orthogonal_to_cables(r in rotation(), c in cables()) {
        // N^T J_K = 0: null-space motions do not stretch any cable.
        let Columns { pb, n, .. } = split(&c);
        let b = attachment_points(&r, &pb).unwrap();
        let big_n = cables_matrix(&n).unwrap();
        let ntjk = big_n.transpose() * j_k(&n, &b[..c.len()]).unwrap();
        prop_assert!(ntjk.norm() < 1e-12);
        // ... and N^T J_R = N^T G (Remark 3: the CDPR Jacobian).
        let ntjr = big_n.transpose() * j_r(&n, &b[..c.len()]).unwrap();
        let ntg = big_n.transpose() * stacked_g(&b[..c.len()]).unwrap();
        prop_assert!((ntjr - ntg).norm() < 1e-12);
    }

    #[test]
    fn wrench_matrix_is_j_r_transpose_n(r in rotation(), c in cables()) {
        // Eq. 21.
        let Columns { pb, n, .. } = split(&c);
        let b = attachment_points(&r, &pb).unwrap();
        let b = &b[..c.len()];
        let w = wrench_matrix(&n, b).unwrap();
        let jrt_n = j_r(&n, b).unwrap().transpose() * cables_matrix(&n).unwrap();
        prop_assert!((w - jrt_n).norm() < 1e-12);
        // Inactive columns stay zero.
        prop_assert!(w.columns(c.len(), MAX_CABLES - c.len()).norm() == 0.0);
    }

    #[test]
    fn loop_closure_inverts_anchor_positions(p in vec3(5.0), r in rotation(), c in cables()) {
        let Columns { pb, n, rho, .. } = split(&c);
        let a = anchor_positions(&p, &r, &pb, &n, &rho).unwrap();
        let g = cable_directions(&p, &r, &pb, &a[..c.len()]).unwrap();
        for i in 0..c.len() {
            prop_assert!((g.n[i] - n[i]).norm() < 1e-12);
            prop_assert!((g.rho[i] - rho[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn forward_kinematics_matches_finite_differences(
        p in vec3(3.0), r in rotation(), twist in vec6(1.5), accel in vec6(2.0), c in cables()
    ) {
        let Columns { pb, n, omega, omega_dot, rho } = split(&c);
        let payload = PayloadMotion { p, r, twist, accel };
        let motion = CableMotion { n: &n, omega: &omega, omega_dot: &omega_dot, rho: &rho };
        let k = forward_kinematics(&payload, &pb, &motion).unwrap();
        let traj = Trajectory { p, r, twist, accel, cables: &c };
        let h = 1e-3;
        let (am, a0, ap) = (traj.anchors(-h), traj.anchors(0.0), traj.anchors(h));
        for i in 0..c.len() {
            prop_assert!((k.a[i] - a0[i]).norm() < 1e-12);
            let vel_fd = (ap[i] - am[i]) / (2.0 * h);
            let acc_fd = (ap[i] - a0[i] * 2.0 + am[i]) / (h * h);
            // Eqs. 4-5.
            prop_assert!((k.a_dot[i] - vel_fd).norm() < 1e-5 * (1.0 + vel_fd.norm()), "vel {i}");
            prop_assert!((k.a_ddot[i] - acc_fd).norm() < 1e-4 * (1.0 + acc_fd.norm()), "acc {i}");
            // Eqs. 9-12 are the projections of the measured motion on R(N) and K(N).
            let nnt = n[i] * n[i].transpose();
            let proj_k = Matrix3::identity() - nnt;
            prop_assert!((k.chi_r_dot[i] - nnt * vel_fd).norm() < 1e-5 * (1.0 + vel_fd.norm()));
            prop_assert!((k.chi_k_dot[i] - proj_k * vel_fd).norm() < 1e-5 * (1.0 + vel_fd.norm()));
            prop_assert!((k.chi_r_ddot[i] - nnt * acc_fd).norm() < 1e-4 * (1.0 + acc_fd.norm()));
            prop_assert!((k.chi_k_ddot[i] - proj_k * acc_fd).norm() < 1e-4 * (1.0 + acc_fd.norm()));
            // Eqs. 6-7 against finite differences of the cable direction.
            let nm = rotation_exp(&(omega[i] * -h + omega_dot[i] * (0.5 * h * h))) * n[i];
            let np = rotation_exp(&(omega[i] * h + omega_dot[i] * (0.5 * h * h))) * n[i];
            prop_assert!((k.n_dot[i] - (np - nm) / (2.0 * h)).norm() < 1e-5);
            prop_assert!((k.n_ddot[i] - (np - n[i] * 2.0 + nm) / (h * h)).norm() < 1e-4);
        }
    }

    #[test]
    fn decomposition_matches_the_matrix_forms(
        r in rotation(), twist in vec6(1.5), accel in vec6(2.0), c in cables()
    ) {
        // Eqs. 9-12 written with the stacked matrices J_R, J_K, N, N_dot.
        let Columns { pb, n, omega, omega_dot, rho } = split(&c);
        let m = c.len();
        let payload = PayloadMotion { p: Vector3::zeros(), r, twist, accel };
        let motion = CableMotion { n: &n, omega: &omega, omega_dot: &omega_dot, rho: &rho };
        let k = forward_kinematics(&payload, &pb, &motion).unwrap();
        let b = &k.b[..m];
        let (jr, jk) = (j_r(&n, b).unwrap(), j_k(&n, b).unwrap());
        let n_dot_rho: Vec<Vector3<f64>> = (0..m).map(|i| k.n_dot[i] * rho[i]).collect();
        let mut ndr = [Vector3::zeros(); MAX_CABLES];
        ndr[..m].copy_from_slice(&n_dot_rho);
        prop_assert!((stack(&k.chi_r_dot, m) - jr * twist).norm() < 1e-12);
        prop_assert!((stack(&k.chi_k_dot, m) - (jk * twist + stack(&ndr, m))).norm() < 1e-12);
        // Range part of the acceleration: printed Eq. 11 plus N N^T G_dot x_dot.
        let printed_11 = jr * accel - stack(&k.apparent, m);
        let mut vp_r = [Vector3::zeros(); MAX_CABLES];
        for (vp, (ni, prod)) in vp_r.iter_mut().zip(n.iter().zip(&k.velocity_product)) {
            *vp = ni * ni.dot(prod);
        }
        prop_assert!((stack(&k.chi_r_ddot, m) - (printed_11 + stack(&vp_r, m))).norm() < 1e-12);
        // Every range term is along its cable, every null term orthogonal to it.
        for (i, ni) in n.iter().enumerate() {
            prop_assert!(k.chi_r_dot[i].cross(ni).norm() < 1e-12);
            prop_assert!(k.chi_r_ddot[i].cross(ni).norm() < 1e-11);
            prop_assert!(k.chi_k_dot[i].dot(ni).abs() < 1e-12);
            prop_assert!(k.chi_k_ddot[i].dot(ni).abs() < 1e-11);
        }
    }
}

/// The printed Eq. 11 (without `N N^T G_dot x_dot`) is exact only without payload rotation.
#[test]
fn printed_eq_11_misses_the_centripetal_term_of_the_attachment_point() {
    let pb = [Vector3::new(0.3, 0.0, 0.0)];
    let n = [Vector3::new(1.0, 0.0, 0.0)];
    let (omega, omega_dot, rho) = ([Vector3::zeros()], [Vector3::zeros()], [1.0]);
    let motion = CableMotion {
        n: &n,
        omega: &omega,
        omega_dot: &omega_dot,
        rho: &rho,
    };
    // Payload spinning at 2 rad/s about z, cable radial and fixed in direction in the world
    // frame at this instant: B_i has centripetal acceleration -|w|^2 b = (-1.2, 0, 0).
    let payload = PayloadMotion {
        p: Vector3::zeros(),
        r: Matrix3::identity(),
        twist: Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 2.0),
        accel: Vector6::zeros(),
    };
    let k = forward_kinematics(&payload, &pb, &motion).unwrap();
    assert!((k.a_ddot[0] - Vector3::new(-1.2, 0.0, 0.0)).norm() < 1e-12);
    assert!((k.chi_r_ddot[0] - Vector3::new(-1.2, 0.0, 0.0)).norm() < 1e-12);
    let printed = j_r(&n, &k.b[..1]).unwrap() * payload.accel - stack(&k.apparent, 1);
    assert!(
        printed.norm() < 1e-12,
        "printed Eq. 11 gives zero: it misses the term"
    );
}
