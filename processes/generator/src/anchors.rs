//! Anchor references `chi_ref`, `chi_dot_ref`, `chi_ddot_ref` (section 4.2, Remark 1, Prop. 1).
//!
//! World frame, SI units. Inputs: the payload reference `x_ref = (p, R)`,
//! `x_dot_ref = [p_dot; omega]`, `x_ddot_ref = [p_ddot; omega_dot]` (omega in the world
//! frame), the reference cables `N_ref` with their angular velocities `omega_i` and
//! accelerations `omega_dot_i` (blocks of `W_ref`, `W_dot_ref`, from [`crate::internal`]),
//! the attachment points `P_b_i` (F_P) and the lengths `rho_i`. Outputs, per cable:
//! `a_i = p + R P_b_i + rho_i n_i` (Eq. 2), `a_dot_i` (Eqs. 4, 9-10) and `a_ddot_i`
//! (Eqs. 5, 11-12) by [`acts_model::forward_kinematics`], which includes the velocity-product
//! term `omega x (omega x b_i)` that the printed Eqs. 11-12 miss.

use crate::internal::CableReferences;
use acts_model::{
    CableMotion, MAX_CABLES, MIN_CABLE_LENGTH, ModelError, PayloadMotion, PerCable,
    forward_kinematics,
};
use acts_shm_types::Reference;
use nalgebra::Vector3;
use std::fmt;

const ZERO3: Vector3<f64> = Vector3::new(0.0, 0.0, 0.0);

/// Anchor (UAV) references with the decomposition of Prop. 1; `m` active entries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorReferences {
    /// Number of active cables.
    pub m: usize,
    /// `a_i` (block `i` of `chi_ref`), m.
    pub chi: PerCable<Vector3<f64>>,
    /// `a_dot_i`, m/s.
    pub chi_dot: PerCable<Vector3<f64>>,
    /// `a_ddot_i`, m/s^2.
    pub chi_ddot: PerCable<Vector3<f64>>,
    /// `n_ref,i`.
    pub n: PerCable<Vector3<f64>>,
    /// `n_dot_ref,i = omega_i x n_i` (Eq. 6).
    pub n_dot: PerCable<Vector3<f64>>,
    /// `n_ddot_ref,i` (Eq. 7).
    pub n_ddot: PerCable<Vector3<f64>>,
    /// `b_i = R P_b_i`.
    pub b: PerCable<Vector3<f64>>,
    /// Range-space velocity, Eq. 9.
    pub chi_r_dot: PerCable<Vector3<f64>>,
    /// Null-space velocity, Eq. 10.
    pub chi_k_dot: PerCable<Vector3<f64>>,
    /// Range-space acceleration, Eq. 11 with `N N^T omega x (omega x b_i)`.
    pub chi_r_ddot: PerCable<Vector3<f64>>,
    /// Null-space acceleration, Eq. 12 with `(I - N N^T) omega x (omega x b_i)`.
    pub chi_k_ddot: PerCable<Vector3<f64>>,
}

impl Default for AnchorReferences {
    fn default() -> Self {
        let z = [ZERO3; MAX_CABLES];
        Self {
            m: 0,
            chi: z,
            chi_dot: z,
            chi_ddot: z,
            n: z,
            n_dot: z,
            n_ddot: z,
            b: z,
            chi_r_dot: z,
            chi_k_dot: z,
            chi_r_ddot: z,
            chi_k_ddot: z,
        }
    }
}

impl AnchorReferences {
    /// Writes `count`, the anchors, their rates and `N_ref` into a reference sample; the
    /// entries past `m` are zeroed. The payload and diagnostic fields are left alone.
    pub fn write_to(&self, out: &mut Reference) {
        let m = self.m.min(MAX_CABLES).min(out.anchor.len());
        out.count = m as u32;
        for i in 0..out.anchor.len() {
            let active = i < m;
            let pick = |v: &PerCable<Vector3<f64>>| {
                if active { v[i].into() } else { [0.0; 3] }
            };
            out.anchor[i] = pick(&self.chi);
            out.anchor_velocity[i] = pick(&self.chi_dot);
            out.anchor_acceleration[i] = pick(&self.chi_ddot);
            out.cable_direction[i] = pick(&self.n);
        }
    }
}

/// Invalid input of [`anchor_references`]; the output is unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnchorError {
    /// Counts or unit directions rejected by the model.
    Model(ModelError),
    /// A cable length that is not positive and finite.
    BadLength {
        /// Cable index.
        index: usize,
        /// The length.
        rho: f64,
    },
    /// A NaN or infinite result (from a non-finite payload input or cable rate).
    NonFinite {
        /// Cable index.
        index: usize,
    },
}

impl fmt::Display for AnchorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Model(e) => write!(f, "anchor references: {e}"),
            Self::BadLength { index, rho } => {
                write!(f, "anchor references: cable {index} has length {rho}")
            }
            Self::NonFinite { index } => {
                write!(f, "anchor references: non-finite anchor {index}")
            }
        }
    }
}

impl std::error::Error for AnchorError {}

impl From<ModelError> for AnchorError {
    fn from(e: ModelError) -> Self {
        Self::Model(e)
    }
}

/// Fills `out` with `chi_ref`, `chi_dot_ref`, `chi_ddot_ref` (Eqs. 2, 4-5, 9-12, exact) for
/// the payload reference and the assigned cables. No allocation.
pub fn anchor_references(
    payload: &PayloadMotion,
    pb: &[Vector3<f64>],
    cables: &CableMotion<'_>,
    out: &mut AnchorReferences,
) -> Result<(), AnchorError> {
    for (index, &rho) in cables.rho.iter().enumerate() {
        if !(rho.is_finite() && rho > MIN_CABLE_LENGTH) {
            return Err(AnchorError::BadLength { index, rho });
        }
    }
    let k = forward_kinematics(payload, pb, cables)?;
    for i in 0..k.m {
        let finite = [k.a[i], k.a_dot[i], k.a_ddot[i]]
            .iter()
            .all(|v| v.iter().all(|c| c.is_finite()));
        if !finite {
            return Err(AnchorError::NonFinite { index: i });
        }
    }
    let mut n = [ZERO3; MAX_CABLES];
    n[..k.m].copy_from_slice(cables.n);
    *out = AnchorReferences {
        m: k.m,
        chi: k.a,
        chi_dot: k.a_dot,
        chi_ddot: k.a_ddot,
        n,
        n_dot: k.n_dot,
        n_ddot: k.n_ddot,
        b: k.b,
        chi_r_dot: k.chi_r_dot,
        chi_k_dot: k.chi_k_dot,
        chi_r_ddot: k.chi_r_ddot,
        chi_k_ddot: k.chi_k_ddot,
    };
    Ok(())
}

/// [`anchor_references`] for the output of [`crate::internal::InternalMotions::step`]:
/// `pb` and `rho` have its `m` entries.
pub fn anchor_references_from(
    payload: &PayloadMotion,
    pb: &[Vector3<f64>],
    rho: &[f64],
    cables: &CableReferences,
    out: &mut AnchorReferences,
) -> Result<(), AnchorError> {
    let m = cables.m.min(MAX_CABLES);
    let motion = CableMotion {
        n: &cables.n[..m],
        omega: &cables.omega[..m],
        omega_dot: &cables.omega_dot[..m],
        rho,
    };
    anchor_references(payload, pb, &motion, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::internal::testkit::*;
    use crate::internal::{InternalInputs, InternalMotions, InternalParams};
    use acts_model::rotation_exp;

    struct Tick {
        pm: PayloadMotion,
        anchors: AnchorReferences,
    }

    /// 4 s of the moving, rotating payload with reshaping, obstacle-free cables started off
    /// N_des (so the tracking of Eq. 30 is active), anchors every 1 ms.
    fn simulate(ticks: usize) -> Vec<Tick> {
        let dt = 1e-3;
        let pb = attachments();
        let rho = [RHO; M];
        let mut g = InternalMotions::new(
            InternalParams::default(),
            &azimuths(),
            &elevations(),
            &moving_payload(0.0).r,
        )
        .unwrap();
        let start: Vec<Vector3<f64>> = g
            .n_ref()
            .iter()
            .enumerate()
            .map(|(i, n)| rotation_exp(&Vector3::new(0.1, -0.15, 0.05 * i as f64)) * n)
            .collect();
        g.reset(&start).unwrap();
        let obs = [ZERO3; M];
        (0..ticks)
            .map(|k| {
                let t = k as f64 * dt;
                let pm = moving_payload(t);
                let cables = *g
                    .step(&InternalInputs {
                        payload: &pm,
                        elevation: &breathing(t),
                        omega_obs: &obs,
                    })
                    .unwrap();
                let mut anchors = AnchorReferences::default();
                anchor_references_from(&pm, &pb, &rho, &cables, &mut anchors).unwrap();
                Tick { pm, anchors }
            })
            .collect()
    }

    #[test]
    fn loop_closure_of_eq_1_at_every_tick() {
        let pb = attachments();
        let run = simulate(4000);
        let mut worst: f64 = 0.0;
        let mut travel: f64 = 0.0;
        for tick in &run {
            let a = &tick.anchors;
            assert_eq!(a.m, M);
            for i in 0..M {
                // rho_i n_i = a_i - p - R P_b_i (Eq. 1).
                let l = a.chi[i] - tick.pm.p - tick.pm.r * pb[i];
                worst = worst
                    .max((l - a.n[i] * RHO).norm())
                    .max((l.norm() - RHO).abs());
                travel = travel.max((a.chi[i] - run[0].anchors.chi[i]).norm());
            }
        }
        assert!(worst < 1e-9, "loop closure error {worst}");
        assert!(travel > 0.5, "anchors barely moved: {travel}");
    }

    #[test]
    fn rates_match_finite_differences_of_chi() {
        let dt = 1e-3;
        let run = simulate(4000);
        let (mut e_vel, mut e_acc, mut max_vel, mut max_acc) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 1..run.len() - 1 {
            let (prev, cur, next) = (&run[k - 1].anchors, &run[k].anchors, &run[k + 1].anchors);
            for i in 0..M {
                let fd_vel = (next.chi[i] - prev.chi[i]) / (2.0 * dt);
                let fd_acc = (next.chi[i] - cur.chi[i] * 2.0 + prev.chi[i]) / (dt * dt);
                e_vel = e_vel.max((fd_vel - cur.chi_dot[i]).norm());
                e_acc = e_acc.max((fd_acc - cur.chi_ddot[i]).norm());
                max_vel = max_vel.max(cur.chi_dot[i].norm());
                max_acc = max_acc.max(cur.chi_ddot[i].norm());
            }
        }
        assert!(max_vel > 0.5 && max_acc > 0.5, "{max_vel} {max_acc}");
        assert!(e_vel < 1.5e-6, "velocity vs FD: {e_vel}");
        assert!(e_acc < 2e-5, "acceleration vs FD: {e_acc}");
    }

    #[test]
    fn inextensible_cables_and_prop_1_split() {
        // Along each cable the anchor moves with B_i (rho_dot = 0) and accelerates relative to
        // it by the centripetal -rho |n_dot|^2 (Remark 2); Eqs. 9-12 add up to chi_dot, chi_ddot.
        let run = simulate(1500);
        for tick in run.iter().step_by(100) {
            let (a, pm) = (&tick.anchors, &tick.pm);
            let p_dot = pm.twist.fixed_rows::<3>(0).into_owned();
            let w = pm.twist.fixed_rows::<3>(3).into_owned();
            let p_ddot = pm.accel.fixed_rows::<3>(0).into_owned();
            let w_dot = pm.accel.fixed_rows::<3>(3).into_owned();
            for i in 0..M {
                let b = a.b[i];
                let v_b = p_dot + w.cross(&b);
                let acc_b = p_ddot + w_dot.cross(&b) + w.cross(&w.cross(&b));
                let n = a.n[i];
                assert!(n.dot(&(a.chi_dot[i] - v_b)).abs() < 1e-12);
                let centripetal = -RHO * a.n_dot[i].norm_squared();
                assert!((n.dot(&(a.chi_ddot[i] - acc_b)) - centripetal).abs() < 1e-12);
                assert!((a.chi_r_dot[i] + a.chi_k_dot[i] - a.chi_dot[i]).norm() < 1e-12);
                assert!((a.chi_r_ddot[i] + a.chi_k_ddot[i] - a.chi_ddot[i]).norm() < 1e-12);
                // chi_r is along n, chi_k orthogonal to it.
                assert!(a.chi_r_dot[i].cross(&n).norm() < 1e-12);
                assert!(a.chi_k_dot[i].dot(&n).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn writes_the_reference_sample() {
        let run = simulate(2);
        let a = &run[1].anchors;
        let mut out = Reference::default();
        out.anchor[12] = [9.0; 3];
        a.write_to(&mut out);
        assert_eq!(out.count, 8);
        for i in 0..M {
            assert_eq!(out.anchor[i], <[f64; 3]>::from(a.chi[i]));
            assert_eq!(out.anchor_acceleration[i], <[f64; 3]>::from(a.chi_ddot[i]));
            assert_eq!(out.cable_direction[i], <[f64; 3]>::from(a.n[i]));
        }
        assert_eq!(out.anchor[12], [0.0; 3]);
    }

    #[test]
    fn bad_inputs_leave_the_output_unchanged() {
        let run = simulate(1);
        let pm = run[0].pm;
        let before = run[0].anchors;
        let mut out = before;
        let n = [Vector3::z(); 2];
        let w = [ZERO3; 2];
        let pb = [ZERO3; 2];
        let bad_rho = CableMotion {
            n: &n,
            omega: &w,
            omega_dot: &w,
            rho: &[1.0, -2.0],
        };
        assert_eq!(
            anchor_references(&pm, &pb, &bad_rho, &mut out),
            Err(AnchorError::BadLength {
                index: 1,
                rho: -2.0
            })
        );
        let short = CableMotion {
            n: &n[..1],
            omega: &w,
            omega_dot: &w,
            rho: &[1.0, 1.0],
        };
        assert!(matches!(
            anchor_references(&pm, &pb, &short, &mut out),
            Err(AnchorError::Model(ModelError::LengthMismatch {
                what: "n",
                ..
            }))
        ));
        let mut nan_pm = pm;
        nan_pm.accel[4] = f64::NAN;
        let ok = CableMotion {
            n: &n,
            omega: &w,
            omega_dot: &w,
            rho: &[1.0, 1.0],
        };
        assert_eq!(
            anchor_references(&nan_pm, &pb, &ok, &mut out),
            Err(AnchorError::NonFinite { index: 0 })
        );
        assert_eq!(out, before);
    }
}
