//! Properties of the payload dynamics (Eqs. 16-20): B_P symmetric positive definite, g_P is
//! gravity at the CoM, and Eq. 16 agrees with Newton-Euler written about the CoM.

use crate::common;

use acts_model::{GRAVITY, PayloadInertia, rotation_from_rpy};
use common::{config, rotation, vec3, vec6};
use nalgebra::{Matrix3, Vector3, Vector6};
use proptest::prelude::*;

/// A physical inertia: a box of random sides, rotated, with a random CoM offset.
fn inertia() -> impl Strategy<Value = PayloadInertia> {
    (
        0.2..5.0f64,
        prop::array::uniform3(0.05..1.0f64),
        common::rpy(),
        vec3(0.3),
    )
        .prop_map(|(m, s, v, c)| {
            let boxed = PayloadInertia::solid_box(m, Vector3::from(s)).unwrap();
            let q = rotation_from_rpy(&v);
            PayloadInertia::new(m, q * boxed.inertia_com() * q.transpose(), c).unwrap()
        })
}

proptest! {
    #![proptest_config(config(512))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(p in inertia(), r in rotation()) {
        let b = p.mass_matrix(&r);
        prop_assert!((b - b.transpose()).norm() < 1e-12 * b.norm());
        let eig = b.symmetric_eigenvalues();
        prop_assert!(eig.min() > 0.0, "eigenvalues {eig:?}");
        prop_assert!(b.cholesky().is_some());
    }

    #[test]
    fn gravity_is_weight_at_the_com(p in inertia(), r in rotation()) {
        let mg = p.mass() * GRAVITY;
        let f = Vector3::new(0.0, 0.0, -mg);
        let c = r * p.c_p();
        let g = p.gravity(&r);
        let expected = Vector6::new(0.0, 0.0, -mg, (c.cross(&f)).x, (c.cross(&f)).y, 0.0);
        prop_assert!((g - expected).norm() < 1e-12);
        // With the CoM at the origin only the weight remains.
        let centred = PayloadInertia::new(p.mass(), *p.inertia_com(), Vector3::zeros()).unwrap();
        prop_assert!((centred.gravity(&r) - Vector6::new(0.0, 0.0, -mg, 0.0, 0.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn eq_16_agrees_with_newton_euler_about_the_com(
        p in inertia(), r in rotation(), twist in vec6(3.0), w in vec6(20.0)
    ) {
        let acc = p.acceleration(&r, &twist, &w).unwrap();
        let (f, mu) = (w.fixed_rows::<3>(0).into_owned(), w.fixed_rows::<3>(3).into_owned());
        let omega = twist.fixed_rows::<3>(3).into_owned();
        let p_ddot = acc.fixed_rows::<3>(0).into_owned();
        let omega_dot = acc.fixed_rows::<3>(3).into_owned();
        let c = r * p.c_p();
        let m = p.mass();
        // CoM acceleration and Newton: m a_c = f - m g e3.
        let a_c = p_ddot + omega_dot.cross(&c) + omega.cross(&omega.cross(&c));
        let newton = a_c * m - (f - Vector3::z() * (m * GRAVITY));
        prop_assert!(newton.norm() < 1e-9 * (1.0 + f.norm()));
        // Euler about the CoM: I_W w_dot + w x I_W w = mu - c x f (moment moved to the CoM).
        let i_w = r * p.inertia_com() * r.transpose();
        let euler = i_w * omega_dot + omega.cross(&(i_w * omega)) - (mu - c.cross(&f));
        prop_assert!(euler.norm() < 1e-9 * (1.0 + mu.norm() + f.norm()));
    }
}

#[test]
fn h_p_adds_the_parallel_axis_term() {
    // Point-like payload (tiny inertia) at c = (0, 0, -0.5): H_P about the origin of F_P is
    // m |c|^2 about x and y, ~0 about z (Eq. 18 with Steiner).
    let tiny = Matrix3::identity() * 1e-9;
    let p = PayloadInertia::new(2.0, tiny, Vector3::new(0.0, 0.0, -0.5)).unwrap();
    let h = p.h_p(&Matrix3::identity());
    let expected = Matrix3::from_diagonal(&Vector3::new(0.5, 0.5, 0.0)) + tiny;
    assert!((h - expected).norm() < 1e-12);
}
