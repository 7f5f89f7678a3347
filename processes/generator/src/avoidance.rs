//! Obstacle avoidance inputs (section 4.1.2, Eqs. 27-28).
//!
//! World frame, SI units. From the sphere-obstacle pairs of [`ObstacleSet::query`] (`delta_jk`
//! surface clearance, `d_jk` unit from shape to obstacle) and the potential `U` (m/s):
//! - Eq. 27: `p_dot_obs = (1/|P|) sum_{j in P} sum_k -U(delta_jk) d_jk` (m/s), pushing the
//!   payload away from obstacles.
//! - Eq. 28, corrected (paper-notes.md): `omega_obs_i = (1/|C_i|) sum_{j in C_i} sum_k
//!   l_j n_i x (-U(delta_jk) d_jk) = (1/|C_i|) sum U l_j (d_jk x n_i)`: the moment about `B_i`
//!   of the repulsion, so that `n_dot_i = omega_obs_i x n_i` (Eq. 6) turns cable `i` and its UAV
//!   AWAY from the obstacle. The printed `(-U d x n_i) l_j` has the opposite sign and turns it
//!   toward. `C_i` holds the cable's spheres and its UAV sphere; `l_j` is the distance from
//!   `B_i` to the sphere's centre (m). As printed, `U l_j` is taken as rad/s: the lever arm
//!   weights the spheres far from `B_i` (a UAV alone in range on a 2 m cable turns at
//!   `2 U / |C_i|` rad/s, i.e. moves at `rho_i` times that).
//!
//! - Beyond the paper, the UAVs keep apart from each other ([`ObstacleAvoidance::with_separation`]):
//!   every other UAV is an obstacle to a UAV's sphere, with its own potential `U_s` over the
//!   surface-to-surface separation `delta_ij`, so a pair closer than `U_s`'s `delta_max` adds
//!   `U_s(delta_ij) l_i (d_ij x n_i)` to `omega_obs_i` (`d_ij` unit from UAV `i` to UAV `j`) and
//!   the mirror term to `omega_obs_j`: both turn away from each other. The obstacle potential
//!   pushes a cable as far as its restoring term allows, which in a dense formation is into
//!   its neighbour's place (16 cables 22.5 deg apart: a UAV pushed 36 deg, through its
//!   neighbour).
//!
//! The derivative `omega_dot_obs` is not computed here (filtered differentiation elsewhere).
//! Only the nearest [`crate::obstacles::MAX_HITS_PER_SPHERE`] obstacles of each sphere count.

use crate::obstacles::{
    InputError, MAX_SYSTEM_SPHERES, ObstacleSet, QueryResults, QueryStats, SphereGroup,
    SystemShapes, SystemSpheres,
};
use crate::potential::Potential;
use acts_model::{MAX_CABLES, PerCable};
use nalgebra::{Matrix3, Vector3};

/// Smallest clearance (m) per part of the system among the obstacles within `delta_max`;
/// `f64::INFINITY` when nothing is in range (the clearance is then at least `delta_max`).
/// Negative on penetration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    pub payload: f64,
    /// Cable spheres of cable `i` (first `m` active).
    pub cable: PerCable<f64>,
    /// UAV sphere `i` (first `m` active).
    pub uav: PerCable<f64>,
    /// The smallest surface-to-surface separation between two UAV spheres within the
    /// separation potential's range (not an obstacle clearance: [`Self::min`] leaves it out).
    pub uav_separation: f64,
}

impl Default for Clearance {
    /// Nothing in range.
    fn default() -> Self {
        Self::FAR
    }
}

impl Clearance {
    const FAR: Self = Self {
        payload: f64::INFINITY,
        cable: [f64::INFINITY; MAX_CABLES],
        uav: [f64::INFINITY; MAX_CABLES],
        uav_separation: f64::INFINITY,
    };

    /// Smallest over the cables and UAVs (what Figs. 13b and 17b plot).
    pub fn cables_and_uavs(&self) -> f64 {
        self.cable
            .iter()
            .chain(self.uav.iter())
            .fold(f64::INFINITY, |a, &b| a.min(b))
    }

    /// Smallest over the whole system.
    pub fn min(&self) -> f64 {
        self.payload.min(self.cables_and_uavs())
    }
}

/// Obstacle inputs of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleInputs {
    /// Number of cables `m`.
    pub m: usize,
    /// Eq. 27 (m/s, world).
    pub p_dot_obs: Vector3<f64>,
    /// Eq. 28 corrected (rad/s, world), first `m` active, the rest zero.
    pub omega_obs: PerCable<Vector3<f64>>,
    pub clearance: Clearance,
    pub stats: QueryStats,
}

/// Eqs. 27-28 with their obstacle queries; owns its scratch buffers (allocated once in `new`).
#[derive(Debug, Clone)]
pub struct ObstacleAvoidance {
    obstacles: ObstacleSet,
    shapes: SystemShapes,
    potential: Potential,
    spheres: SystemSpheres,
    hits: QueryResults,
    /// `U_s` between UAVs; `None`: the paper's obstacles only.
    separation: Option<Potential>,
}

impl ObstacleAvoidance {
    pub fn new(obstacles: ObstacleSet, shapes: SystemShapes, potential: Potential) -> Self {
        Self {
            obstacles,
            shapes,
            potential,
            spheres: SystemSpheres::new(),
            hits: QueryResults::new(MAX_SYSTEM_SPHERES),
            separation: None,
        }
    }

    /// Keeps the UAVs apart from each other with the potential `u_s` (module doc).
    pub fn with_separation(mut self, u_s: Potential) -> Self {
        self.separation = Some(u_s);
        self
    }

    pub fn obstacles(&self) -> &ObstacleSet {
        &self.obstacles
    }

    pub fn shapes(&self) -> &SystemShapes {
        &self.shapes
    }

    pub fn potential(&self) -> &Potential {
        &self.potential
    }

    /// Spheres of the last [`Self::compute`] (for display and checks).
    pub fn spheres(&self) -> &SystemSpheres {
        &self.spheres
    }

    /// Sphere-obstacle pairs of the last [`Self::compute`], indexed like [`Self::spheres`].
    pub fn hits(&self) -> &QueryResults {
        &self.hits
    }

    /// `p_dot_obs`, `omega_obs_1..m` and the clearances for the payload pose `(p, R)`,
    /// attachment points `P_b_i` (F_P), unit cable directions `n_i` (world) and lengths
    /// `rho_i` (m). No allocation.
    pub fn compute(
        &mut self,
        p: &Vector3<f64>,
        r: &Matrix3<f64>,
        pb: &[Vector3<f64>],
        n: &[Vector3<f64>],
        rho: &[f64],
    ) -> Result<ObstacleInputs, InputError> {
        self.shapes.place(p, r, pb, n, rho, &mut self.spheres)?;
        let stats = self.obstacles.query(
            self.spheres.as_slice(),
            self.potential.delta_max(),
            &mut self.hits,
        )?;
        let m = pb.len();
        let mut p_dot_obs = Vector3::zeros();
        let mut omega_obs = [Vector3::zeros(); MAX_CABLES];
        let mut clearance = Clearance::FAR;
        for (s, hits) in self.spheres.as_slice().iter().zip(self.hits.iter()) {
            let Some(nearest) = hits.nearest() else {
                continue;
            };
            // Sum over the obstacles of the repulsion -U d on this sphere.
            let mut push = Vector3::zeros();
            for h in hits.as_slice() {
                push -= h.d * self.potential.value(h.delta);
            }
            match s.group {
                SphereGroup::Payload => {
                    p_dot_obs += push; // Eq. 27
                    clearance.payload = clearance.payload.min(nearest.delta);
                }
                SphereGroup::Cable(i) | SphereGroup::Uav(i) => {
                    omega_obs[i] += n[i].cross(&push) * s.l; // Eq. 28, corrected
                    let c = match s.group {
                        SphereGroup::Uav(_) => &mut clearance.uav[i],
                        _ => &mut clearance.cable[i],
                    };
                    *c = c.min(nearest.delta);
                }
            }
        }
        if let Some(u_s) = &self.separation {
            self.separate(u_s, n, &mut omega_obs, &mut clearance.uav_separation);
        }
        p_dot_obs /= self.shapes.payload_count() as f64;
        let per_cable = 1.0 / self.shapes.cable_count() as f64;
        for w in &mut omega_obs[..m] {
            *w *= per_cable;
        }
        Ok(ObstacleInputs {
            m,
            p_dot_obs,
            omega_obs,
            clearance,
            stats,
        })
    }
}

impl ObstacleAvoidance {
    /// The UAVs' repulsion of each other (module doc), added to `omega_obs` before Eq. 28's
    /// average over `C_i`; `closest` gets the smallest separation in range.
    fn separate(
        &self,
        u_s: &Potential,
        n: &[Vector3<f64>],
        omega_obs: &mut PerCable<Vector3<f64>>,
        closest: &mut f64,
    ) {
        let mut uav = [None; MAX_CABLES];
        for s in self.spheres.as_slice() {
            if let SphereGroup::Uav(i) = s.group {
                uav[i] = Some(s);
            }
        }
        for i in 0..n.len() {
            let Some(a) = uav[i] else { continue };
            for j in i + 1..n.len() {
                let Some(b) = uav[j] else { continue };
                let ab = b.center - a.center;
                let dist = ab.norm();
                let delta = dist - a.radius - b.radius;
                if delta.is_nan() || delta >= u_s.delta_max() {
                    continue;
                }
                *closest = closest.min(delta);
                // Two UAVs at one point have no direction apart; the obstacles and the
                // restoring term separate them, and then this does.
                let Some(d) = ab.try_normalize(1e-9) else {
                    continue;
                };
                let u = u_s.value(delta);
                omega_obs[i] += n[i].cross(&(-d * u)) * a.l; // away from j
                omega_obs[j] += n[j].cross(&(d * u)) * b.l; // away from i
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::Obstacle;
    use crate::potential::PotentialParams;
    use acts_model::{angle_rates, direction_from_angles, integrate_unit_vector};

    const M: usize = 8;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    /// The default system (config/hover.toml): 8 cables of 2 m at 40 deg elevation, azimuths
    /// 0, 45, ..., 315 deg, attachments on a 0.28 m circle at z = +0.1 in F_P.
    struct System {
        p: Vector3<f64>,
        r: Matrix3<f64>,
        pb: Vec<Vector3<f64>>,
        n: Vec<Vector3<f64>>,
        rho: Vec<f64>,
    }

    impl System {
        fn hover(p: Vector3<f64>) -> Self {
            let az = |i: usize| (45.0 * i as f64).to_radians();
            Self {
                p,
                r: Matrix3::identity(),
                pb: (0..M)
                    .map(|i| v(0.28 * az(i).cos(), 0.28 * az(i).sin(), 0.1))
                    .collect(),
                n: (0..M)
                    .map(|i| direction_from_angles(40f64.to_radians(), az(i)))
                    .collect(),
                rho: vec![2.0; M],
            }
        }

        fn b(&self, i: usize) -> Vector3<f64> {
            self.p + self.r * self.pb[i]
        }

        fn anchor(&self, i: usize) -> Vector3<f64> {
            self.b(i) + self.n[i] * self.rho[i]
        }

        fn run(&self, av: &mut ObstacleAvoidance) -> ObstacleInputs {
            av.compute(&self.p, &self.r, &self.pb, &self.n, &self.rho)
                .unwrap()
        }
    }

    fn avoidance(obstacles: &[Obstacle]) -> ObstacleAvoidance {
        ObstacleAvoidance::new(
            ObstacleSet::new(obstacles).unwrap(),
            SystemShapes::default(),
            Potential::default(),
        )
    }

    /// A large box whose face nearest the origin is the plane `x . normal = offset`.
    fn wall(normal: Vector3<f64>, offset: f64) -> Obstacle {
        let t = 0.5;
        Obstacle::Cuboid {
            center: normal * (offset + t),
            half_extents: v(
                if normal.x != 0.0 { t } else { 20.0 },
                if normal.y != 0.0 { t } else { 20.0 },
                if normal.z != 0.0 { t } else { 20.0 },
            ),
            yaw: 0.0,
        }
    }

    #[test]
    fn nothing_in_range_gives_exactly_zero() {
        let sys = System::hover(v(0.0, 0.0, 4.0));
        // An empty world and a world whose obstacles are all beyond delta_max.
        for obstacles in [
            vec![],
            vec![
                Obstacle::Sphere {
                    center: v(10.0, 0.0, 4.0),
                    radius: 1.0,
                },
                wall(v(0.0, 0.0, 1.0), 7.0),
            ],
        ] {
            let mut av = avoidance(&obstacles);
            let out = sys.run(&mut av);
            assert_eq!(out.p_dot_obs, Vector3::zeros());
            assert!(out.omega_obs.iter().all(|w| *w == Vector3::zeros()));
            assert_eq!(out.clearance.min(), f64::INFINITY);
            assert_eq!(out.stats.in_range, 0);
        }
    }

    #[test]
    fn payload_above_a_floor_is_pushed_straight_up_by_u() {
        // Floor top at z = 0; payload spheres (r 0.235) centred at z = 0.835: clearance 0.6.
        let sys = System::hover(v(0.3, -0.2, 0.835));
        let mut av = avoidance(&[wall(v(0.0, 0.0, -1.0), 0.0)]);
        let out = sys.run(&mut av);
        let u = Potential::default().value(0.6);
        assert!(u > 0.0);
        // All four payload spheres see U(0.6) from below: the average is U(0.6) e3.
        assert!(
            (out.p_dot_obs - v(0.0, 0.0, u)).norm() < 1e-12,
            "{}",
            out.p_dot_obs
        );
        assert!((out.clearance.payload - 0.6).abs() < 1e-12);
        // The cables rise away from the floor, out of range.
        assert!(out.omega_obs.iter().all(|w| *w == Vector3::zeros()));
        // A small explicit step along p_dot_obs increases the clearance.
        let higher = System::hover(sys.p + out.p_dot_obs * 0.1);
        let after = higher.run(&mut av);
        assert!(after.clearance.payload > out.clearance.payload);
    }

    #[test]
    fn payload_in_a_floor_gets_the_saturated_push_up() {
        // Payload spheres 0.05 into the floor: U = u_max.
        let sys = System::hover(v(0.0, 0.0, 0.185));
        let mut av = avoidance(&[wall(v(0.0, 0.0, -1.0), 0.0)]);
        let out = sys.run(&mut av);
        assert!((out.clearance.payload + 0.05).abs() < 1e-12);
        let u_max = PotentialParams::default().u_max;
        assert!((out.p_dot_obs - v(0.0, 0.0, u_max)).norm() < 1e-12);
    }

    #[test]
    fn cable_near_a_wall_turns_away_and_gains_clearance() {
        // Wall face at x = 2.45: UAV 0 (azimuth 0) is at x = 0.28 + 2 cos 40 = 1.812 with its
        // 0.25 m sphere, clearance 0.388 m. UAVs 1 and 7 are at 0.92 m, the others out of range.
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let normal_in = v(1.0, 0.0, 0.0); // from the system toward the wall
        let mut av = avoidance(&[wall(normal_in, 2.45)]);
        let out = sys.run(&mut av);
        let w0 = out.omega_obs[0];
        assert!(w0.norm() > 0.0);
        let n_dot = w0.cross(&sys.n[0]);
        assert!(
            n_dot.dot(&normal_in) < 0.0,
            "n_dot {n_dot} moves toward the wall"
        );
        // The wall is vertical: the cable's turn lowers its horizontal reach (elevation up).
        let (eta_dot, alpha_dot) = angle_rates(&sys.n[0], &n_dot).unwrap();
        assert!(
            eta_dot > 0.0 && alpha_dot.abs() < 1e-12,
            "{eta_dot} {alpha_dot}"
        );
        // Cables pointing away from the wall (azimuths 135..225 deg) feel nothing.
        for i in 3..=5 {
            assert_eq!(out.omega_obs[i], Vector3::zeros(), "cable {i}");
        }
        // A small explicit step of every cable increases the clearance of UAV 0 and cable 0.
        let before = out.clearance;
        let mut next = System::hover(sys.p);
        for i in 0..M {
            next.n[i] = integrate_unit_vector(&sys.n[i], &out.omega_obs[i], 0.01).unwrap();
        }
        let after = next.run(&mut av).clearance;
        assert!(
            after.uav[0] > before.uav[0],
            "{} -> {}",
            before.uav[0],
            after.uav[0]
        );
        assert!(after.cable[0] >= before.cable[0]);
    }

    /// The separation potential of the band the docs measure (surface 0.1 .. 0.4 m).
    fn separation() -> Potential {
        Potential::new(PotentialParams {
            delta_min: 0.1,
            delta_max: 0.4,
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn two_uavs_pushed_together_turn_away_from_each_other() {
        // Cable 1 turned in azimuth toward cable 0 (from 45 to 20 deg): the UAV spheres are
        // 0.24 m apart at the surface, within the separation's range; no obstacle.
        let mut sys = System::hover(v(0.0, 0.0, 4.0));
        sys.n[1] = direction_from_angles(40f64.to_radians(), 20f64.to_radians());
        let gap = |s: &System| (s.anchor(1) - s.anchor(0)).norm() - 0.5;
        let g0 = gap(&sys);
        assert!(0.1 < g0 && g0 < 0.4, "{g0}");
        // The paper's avoidance alone leaves them be.
        let plain = sys.run(&mut avoidance(&[]));
        assert!(plain.omega_obs.iter().all(|w| *w == Vector3::zeros()));
        assert_eq!(plain.clearance.uav_separation, f64::INFINITY);

        let mut av = avoidance(&[]).with_separation(separation());
        let out = sys.run(&mut av);
        assert!((out.clearance.uav_separation - g0).abs() < 1e-12);
        // It is not an obstacle clearance.
        assert_eq!(out.clearance.min(), f64::INFINITY);
        // Cable 1's azimuth turns back up, cable 0's down: apart.
        let rate = |i: usize| {
            let n_dot = out.omega_obs[i].cross(&sys.n[i]);
            angle_rates(&sys.n[i], &n_dot).unwrap()
        };
        assert!(
            rate(1).1 > 0.0 && rate(0).1 < 0.0,
            "{:?} {:?}",
            rate(0),
            rate(1)
        );
        // Only the pair in range: the rest feel nothing.
        for i in 2..M {
            assert_eq!(out.omega_obs[i], Vector3::zeros(), "cable {i}");
        }
        // A small explicit step of both widens the gap.
        let mut next = System::hover(sys.p);
        for i in 0..2 {
            next.n[i] = integrate_unit_vector(&sys.n[i], &out.omega_obs[i], 0.01).unwrap();
        }
        assert!(gap(&next) > g0, "{} -> {}", g0, gap(&next));
        // The default formation's neighbours (0.89 m apart at the surface) are out of range.
        let far = System::hover(sys.p).run(&mut av);
        assert!(far.omega_obs.iter().all(|w| *w == Vector3::zeros()));
    }

    #[test]
    fn printed_eq_28_would_turn_the_cable_toward_the_wall() {
        // Guard against reintroducing the misprint: the printed (-U d x n) l is the negative
        // of the corrected omega, so its n_dot moves the UAV into the wall.
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let mut av = avoidance(&[wall(v(1.0, 0.0, 0.0), 2.45)]);
        let out = sys.run(&mut av);
        let printed = -out.omega_obs[0];
        assert!(printed.cross(&sys.n[0]).x > 0.0);
    }

    #[test]
    fn uav_near_a_column_on_its_right_turns_its_azimuth_away() {
        // UAV 0 flies along +x (azimuth 0); seen from the payload its right is -y. A vertical
        // column 0.65 m to its right: its azimuth must increase (toward +y). The column is on
        // the left of UAV 7 (azimuth -45 deg), whose azimuth must decrease.
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let a0 = sys.anchor(0);
        let col = Obstacle::Capsule {
            a: v(a0.x, a0.y - 0.65, 0.0),
            b: v(a0.x, a0.y - 0.65, 10.0),
            radius: 0.02,
        };
        let out = sys.run(&mut avoidance(std::slice::from_ref(&col)));
        // UAV sphere clearance: 0.65 - 0.02 - 0.25.
        assert!((out.clearance.uav[0] - 0.38).abs() < 1e-12);
        let n_dot = out.omega_obs[0].cross(&sys.n[0]);
        let (eta_dot, alpha_dot) = angle_rates(&sys.n[0], &n_dot).unwrap();
        assert!(alpha_dot > 0.0, "azimuth rate {alpha_dot}");
        // The column is vertical: mostly an azimuth turn (the inner cable spheres see it
        // slightly outward, which raises the cable a little).
        assert!(eta_dot.abs() < 0.2 * alpha_dot, "elevation rate {eta_dot}");
        let n_dot7 = out.omega_obs[7].cross(&sys.n[7]);
        let (_, alpha_dot7) = angle_rates(&sys.n[7], &n_dot7).unwrap();
        assert!(alpha_dot7 < 0.0, "azimuth rate of UAV 7 {alpha_dot7}");
        // A small explicit step moves UAV 0 away from the column.
        let mut next = System::hover(sys.p);
        next.n[0] = integrate_unit_vector(&sys.n[0], &out.omega_obs[0], 0.01).unwrap();
        let after = next.run(&mut avoidance(&[col]));
        assert!(after.clearance.uav[0] > out.clearance.uav[0]);
    }

    #[test]
    fn eq_28_matches_a_hand_computation_for_a_ball_obstacle() {
        // A ball above UAV 0: delta and d of every sphere of C_0 from plain geometry.
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let (center, radius) = (sys.anchor(0) + v(0.1, 0.0, 0.8), 0.15);
        let out = sys.run(&mut avoidance(&[Obstacle::Sphere { center, radius }]));
        let u = Potential::default();
        let (b, n) = (sys.b(0), sys.n[0]);
        let mut expected = Vector3::zeros();
        let mut count = 0;
        for j in 1..=6 {
            let (l, r) = if j <= 5 {
                (2.0 * j as f64 / 6.0, 0.05)
            } else {
                (2.0, 0.25)
            };
            let c = b + n * l;
            let delta = (center - c).norm() - r - radius;
            let d = (center - c).normalize();
            if delta < 1.0 {
                count += 1;
                expected += d.cross(&n) * (u.value(delta) * l);
            }
        }
        expected /= 6.0;
        assert!(count >= 2, "only {count} spheres in range");
        assert!(
            (out.omega_obs[0] - expected).norm() < 1e-12,
            "{} vs {expected}",
            out.omega_obs[0]
        );
        // Above the UAV: the cable is lowered.
        assert!(out.omega_obs[0].cross(&n).z < 0.0);
    }

    #[test]
    fn symmetric_obstacles_on_both_sides_cancel() {
        let sys = System::hover(v(0.0, 0.0, 4.0));
        // Balls level with the payload's spheres, 0.43 m from the nearest ones.
        let ball = |x: f64| Obstacle::Sphere {
            center: v(x, 0.0, 4.0),
            radius: 0.2,
        };
        let one = sys.run(&mut avoidance(&[ball(1.0)]));
        assert!((one.clearance.payload - (0.85f64.hypot(0.15) - 0.435)).abs() < 1e-12);
        assert!(one.p_dot_obs.x < -0.01, "{}", one.p_dot_obs);
        assert!(one.p_dot_obs.y.abs() < 1e-12 && one.p_dot_obs.z.abs() < 1e-12);
        let both = sys.run(&mut avoidance(&[ball(1.0), ball(-1.0)]));
        assert!(both.p_dot_obs.norm() < 1e-12, "{}", both.p_dot_obs);
        // Mirror x -> -x maps cable 0 onto cable 4 and omega (a pseudovector) to -M omega.
        let mirror = Matrix3::from_diagonal(&v(-1.0, 1.0, 1.0));
        let w0 = both.omega_obs[0];
        assert!(w0.norm() > 0.0);
        assert!((both.omega_obs[4] + mirror * w0).norm() < 1e-12);
    }

    #[test]
    fn clearance_reports_each_group_from_the_same_queries() {
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let a2 = sys.anchor(2); // azimuth 90 deg, at +y
        let obstacles = [
            // 0.3 m above UAV 2's sphere.
            Obstacle::Sphere {
                center: a2 + v(0.0, 0.0, 0.25 + 0.3 + 0.5),
                radius: 0.5,
            },
            // 0.6 m below the payload spheres.
            wall(v(0.0, 0.0, -1.0), -(4.0 - 0.235 - 0.6)),
        ];
        let out = sys.run(&mut avoidance(&obstacles));
        assert!((out.clearance.uav[2] - 0.3).abs() < 1e-12);
        assert!((out.clearance.payload - 0.6).abs() < 1e-12);
        assert!(out.clearance.cable[2] > 0.3);
        assert_eq!(out.clearance.uav[0], f64::INFINITY);
        assert!((out.clearance.cables_and_uavs() - 0.3).abs() < 1e-12);
        assert!((out.clearance.min() - 0.3).abs() < 1e-12);
        // The obstacle above UAV 2 lowers it (n_dot has a negative z component).
        assert!(out.omega_obs[2].cross(&sys.n[2]).z < 0.0);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mut av = avoidance(&[]);
        let sys = System::hover(v(0.0, 0.0, 4.0));
        let nan = v(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            av.compute(&nan, &sys.r, &sys.pb, &sys.n, &sys.rho),
            Err(InputError::NonFinite { .. })
        ));
        assert!(matches!(
            av.compute(&sys.p, &sys.r, &sys.pb, &sys.n, &sys.rho[..3]),
            Err(InputError::LengthMismatch { what: "rho", .. })
        ));
        let mut rho = sys.rho.clone();
        rho[1] = 0.0;
        assert!(matches!(
            av.compute(&sys.p, &sys.r, &sys.pb, &sys.n, &rho),
            Err(InputError::BadCableLength { index: 1, .. })
        ));
        let many = vec![Vector3::zeros(); MAX_CABLES + 1];
        assert!(matches!(
            av.compute(&sys.p, &sys.r, &many, &many, &[1.0; MAX_CABLES + 1]),
            Err(InputError::TooManyCables { .. })
        ));
    }
}
