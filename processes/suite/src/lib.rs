//! Generated scenes for the scenario suite (`scripts/evaluate.sh --suite`): seeded random
//! scenes in families, each a whole session config that can be run, replayed and viewed alone.
//!
//! Route frame: the payload starts at [`START`] and flies `d` metres along the heading `psi`;
//! `u` runs along the route, `v` to its left, z up, metres. Obstacles are placed in (u, v) and
//! turned into the world by `psi`.
//!
//! Every scene draws (ChaCha8 seeded by its seed): m in {6, 8, 12, 16} cables, payload mass
//! U[1, 2.5] kg, cable length U[1.5, 3] m (a formation from `acts-formation make` at 40 deg),
//! the heading and route length, then its family's obstacles, sized from the formation's own
//! reach: open (nominal elevations) and squeezed to the elevation limits. A draw is drawn
//! again (at most [`MAX_DRAWS`] times) when its start or goal puts the open formation within
//! the clearance mark of an obstacle, or when the operator's planner finds no route through
//! it: the suite judges the system on scenes that can be flown, not on impossible ones.
//!
//! Marks (the issue's): goal reached, clearance >= 0.3 m, tensions within [0.1, 10] N, no
//! collision.

use acts_config::{Config, HapticDriver, Obstacle, OperatorMode};
use acts_generator::obstacles::ObstacleSet;
use acts_haptic::route::{self, FormationModel};
use nalgebra::{Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Where every scene starts (m).
pub const START: [f64; 3] = [0.0, 0.0, 4.0];
/// Draws tried per scene before giving up.
pub const MAX_DRAWS: u64 = 64;
/// The clearance mark (m).
pub const CLEARANCE_M: f64 = 0.3;
/// Cable counts drawn.
pub const CABLES: [usize; 4] = [6, 8, 12, 16];

/// A family of scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Thin poles on a jittered staggered grid, wider apart than the squeezed formation.
    Forest,
    /// A wall across the route with a gap narrower than the open formation.
    Gap,
    /// The same with a sill below the payload and a lintel over the squeezed UAVs.
    Window,
    /// A slab over the route, too low for the open formation, high enough for it opened.
    Ceiling,
    /// Two walls along the route, closer than the open formation is wide.
    Corridor,
    /// A rotation in place among columns between the cables (section 5.1.2 in kind).
    Columns,
    /// A few poles, boxes and balls scattered about the route.
    Mixed,
}

impl Family {
    pub const ALL: [Family; 7] = [
        Family::Forest,
        Family::Gap,
        Family::Window,
        Family::Ceiling,
        Family::Corridor,
        Family::Columns,
        Family::Mixed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Family::Forest => "forest",
            Family::Gap => "gap",
            Family::Window => "window",
            Family::Ceiling => "ceiling",
            Family::Corridor => "corridor",
            Family::Columns => "columns",
            Family::Mixed => "mixed",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The family of scene `k` of a suite: they take turns.
pub fn family_of(k: u64) -> Family {
    Family::ALL[(k % Family::ALL.len() as u64) as usize]
}

/// The file name of a scene (without `.toml`): `<family>-<seed>`.
pub fn scene_name(family: Family, seed: u64) -> String {
    format!("{family}-{seed}")
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SuiteError {
    #[error("{family}-{seed}: no flyable draw in {MAX_DRAWS} tries (last: {last})")]
    NoScene {
        family: Family,
        seed: u64,
        last: String,
    },
}

/// How far the formation reaches (m), open and squeezed to its limits.
#[derive(Debug, Clone, Copy)]
struct Reach {
    /// Horizontal radius of the UAV spheres' outer edge: open, squeezed.
    open: f64,
    shrunk: f64,
    /// Height of the UAV spheres' top over the payload's centre: opened to the limit, open,
    /// squeezed.
    top_opened: f64,
    top_open: f64,
    top_shrunk: f64,
}

fn reach(f: &FormationModel) -> Reach {
    let lo = f.elevations.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = f
        .elevations
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    let (up, down) = (f.elevation_max - hi, f.elevation_min - lo);
    let m = f.attachments.len();
    let radius = |d: f64| {
        (0..m)
            .map(|i| f.anchor(i, d).xy().norm())
            .fold(0.0, f64::max)
            + f.uav_radius
    };
    let top = |d: f64| {
        (0..m)
            .map(|i| f.anchor(i, d).z - f.anchor_offset.z)
            .fold(f64::NEG_INFINITY, f64::max)
            + f.uav_radius
    };
    Reach {
        open: radius(0.0),
        shrunk: radius(up),
        top_opened: top(down),
        top_open: top(0.0),
        top_shrunk: top(up),
    }
}

/// A scene's draw before its obstacles.
struct Draw {
    cfg: Config,
    reach: Reach,
    psi: f64,
    length: f64,
}

impl Draw {
    /// World point of route coordinates (u, v, z).
    fn at(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        let (s, c) = self.psi.sin_cos();
        [START[0] + c * u - s * v, START[1] + s * u + c * v, z]
    }

    /// A box with its centre at (u, v, z), half extents along (u, v, z).
    fn cuboid(&self, u: f64, v: f64, z: f64, half: [f64; 3]) -> Obstacle {
        Obstacle::Cuboid {
            center: self.at(u, v, z),
            half_extents: half,
            yaw_deg: self.psi.to_degrees(),
        }
    }

    /// A vertical pole from the floor to `top`.
    fn pole(&self, u: f64, v: f64, top: f64, radius: f64) -> Obstacle {
        Obstacle::Capsule {
            a: self.at(u, v, 0.0),
            b: self.at(u, v, top),
            radius,
        }
    }

    /// Where the route's obstacles may begin and must end (u, m): the open formation fits
    /// at the start and the goal with a metre to spare.
    fn free_ends(&self) -> (f64, f64) {
        let e = self.reach.open + CLEARANCE_M + 1.0;
        (e, self.length - e)
    }
}

fn u(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// The scene `seed` of `family`, validated.
pub fn scene(family: Family, seed: u64) -> Result<Config, SuiteError> {
    let mut last = String::new();
    for draw in 0..MAX_DRAWS {
        let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003).wrapping_add(draw));
        match attempt(family, seed, &mut rng) {
            Ok(c) => return Ok(c),
            Err(e) => last = e,
        }
    }
    Err(SuiteError::NoScene { family, seed, last })
}

fn attempt(family: Family, seed: u64, rng: &mut ChaCha8Rng) -> Result<Config, String> {
    let mut cfg = Config {
        scenario: scene_name(family, seed),
        seed,
        ..Default::default()
    };
    cfg.initial.position = START;
    cfg.system.payload.mass = u(rng, 1.0, 2.5);
    let m = CABLES[rng.random_range(0..CABLES.len())];
    let length = u(rng, 1.5, 3.0);
    let (made, _) =
        acts_formation::make(&cfg, m, length, 40.0).map_err(|e| format!("formation: {e}"))?;
    made.apply_to(&mut cfg);
    let reach = reach(&acts_haptic::setup::formation_model(&cfg));
    let mut d = Draw {
        cfg,
        reach,
        psi: u(rng, 0.0, std::f64::consts::TAU),
        length: u(rng, 12.0, 18.0),
    };
    let obstacles = match family {
        Family::Forest => forest(&d, rng),
        Family::Gap => wall(&d, rng, false),
        Family::Window => wall(&d, rng, true),
        Family::Ceiling => ceiling(&d, rng)?,
        Family::Corridor => corridor(&d, rng),
        Family::Columns => columns(&mut d, rng),
        Family::Mixed => mixed(&d, rng),
    };
    let goal = d.at(d.length, 0.0, START[2]);
    let c = &mut d.cfg;
    c.obstacles = obstacles;
    c.haptic.driver = HapticDriver::Sim;
    c.marks.min_clearance_m = Some(CLEARANCE_M);
    c.marks.tensions_within_limits = true;
    c.marks.no_collisions = true;
    c.marks.goal_reached = true;
    // Ends once the goal is reached and the operator has restored the formation.
    c.goal.end_after_s = Some(10.0);
    let op = &mut c.haptic.operator;
    if family == Family::Columns {
        let yaw = c.goal.rpy_deg.map_or(0.0, |r| r[2]);
        op.mode = OperatorMode::Rotation;
        op.waypoints = vec![[0.0, 0.0, yaw]];
        c.duration_s = 60.0;
    } else {
        op.mode = OperatorMode::Translation;
        op.waypoints = vec![goal];
        c.goal.position = Some(goal);
        c.goal.half_extents = [0.5; 3];
        // Cruise 0.4 m/s; the route winds and the operator squeezes on the way.
        c.duration_s = (d.length / 0.4 * 3.0 + 30.0).round();
    }
    c.validate().map_err(|e| format!("config: {e}"))?;
    flyable(c)?;
    Ok(d.cfg)
}

/// The start (and goal) leave the open formation clear of every obstacle by the clearance
/// mark, as the plant demands at start-up; a translation has a planned route.
fn flyable(c: &Config) -> Result<(), String> {
    let set = ObstacleSet::from_config(&c.obstacles).map_err(|e| format!("obstacles: {e}"))?;
    let f = acts_haptic::setup::formation_model(c);
    let start = Vector3::from(START);
    let mut at = vec![(start, f.rotation)];
    if let Some(g) = c.goal.position {
        at.push((Vector3::from(g), f.rotation));
    }
    if let Some(r) = c.goal.rpy_deg {
        let r = r.map(f64::to_radians);
        at.push((
            start,
            *Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix(),
        ));
    }
    for (p, rot) in &at {
        let fr = FormationModel {
            rotation: *rot,
            ..f.clone()
        };
        if let Some(why) = too_close(&set, &fr, p) {
            return Err(why);
        }
    }
    if c.haptic.operator.mode == OperatorMode::Translation {
        let goals: Vec<Vector3<f64>> = c
            .haptic
            .operator
            .waypoints
            .iter()
            .map(|w| Vector3::from(*w))
            .collect();
        route::plan(
            &start,
            &goals,
            &set,
            &f,
            &acts_haptic::setup::route_params(c),
        )
        .map_err(|e| format!("route: {e}"))?;
    }
    Ok(())
}

/// What of the open formation at `p` lies within the clearance mark of an obstacle, if any:
/// the payload's corners, ten points along each cable and the UAV spheres.
fn too_close(set: &ObstacleSet, f: &FormationModel, p: &Vector3<f64>) -> Option<String> {
    let near = |x: &Vector3<f64>, r: f64| {
        (0..set.len()).any(|k| {
            set.sphere_distance(k, x, r)
                .is_some_and(|(d, _)| d < CLEARANCE_M)
        })
    };
    let h = f.half_extents;
    for s in 0..8 {
        let sign = |b: usize| if s & (1 << b) == 0 { -1.0 } else { 1.0 };
        let c = p + f.rotation * Vector3::new(sign(0) * h.x, sign(1) * h.y, sign(2) * h.z);
        if near(&c, 0.0) {
            return Some("payload near an obstacle at start or goal".into());
        }
    }
    for i in 0..f.attachments.len() {
        let b = p + f.rotation * f.attachments[i];
        let a = p + f.anchor(i, 0.0);
        if (0..=10).any(|k| near(&(b + (a - b) * (k as f64 / 10.0)), 0.0))
            || near(&(a - f.anchor_offset), f.uav_radius)
        {
            return Some(format!("cable {i} near an obstacle at start or goal"));
        }
    }
    None
}

/// Poles on a staggered grid across the middle of the route.
fn forest(d: &Draw, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let r = u(rng, 0.1, 0.2);
    // Between two poles the squeezed formation fits with 0.4-1.9 m to spare.
    let fit = 2.0 * (d.reach.shrunk + 0.2);
    let spacing = u(rng, fit + 0.4, fit + 1.9) + 2.0 * r;
    let (u0, u1) = d.free_ends();
    let top = START[2] + d.reach.top_shrunk + 2.0;
    let mut out = Vec::new();
    let mut row = 0;
    let mut x = u0 + r;
    while x < u1 - r {
        let shift = if row % 2 == 1 { 0.5 * spacing } else { 0.0 };
        let mut y = -9.0 + shift;
        while y < 9.0 {
            let jitter = 0.12 * spacing;
            out.push(d.pole(
                x + u(rng, -jitter, jitter),
                y + u(rng, -jitter, jitter),
                top,
                r,
            ));
            y += spacing;
        }
        x += 0.87 * spacing;
        row += 1;
    }
    out
}

/// A wall across the route with a gap; `window`: a sill below and a lintel above it too.
fn wall(d: &Draw, rng: &mut ChaCha8Rng, window: bool) -> Vec<Obstacle> {
    let (u0, u1) = d.free_ends();
    let t = u(rng, 0.3, 1.5);
    let at = u(rng, u0 + t, u1 - t);
    // Narrower than the open formation, wider than the squeezed one.
    let width = u(rng, 2.0 * d.reach.shrunk + 0.8, 2.0 * d.reach.open + 0.2);
    let centre = u(rng, -1.0, 1.0);
    let top = START[2] + d.reach.top_shrunk + 2.0;
    let side = 8.0;
    let mut out = vec![
        d.cuboid(
            at,
            centre + 0.5 * width + side,
            0.5 * top,
            [0.5 * t, side, 0.5 * top],
        ),
        d.cuboid(
            at,
            centre - 0.5 * width - side,
            0.5 * top,
            [0.5 * t, side, 0.5 * top],
        ),
    ];
    if window {
        let sill = START[2] - u(rng, 0.6, 1.2);
        let lintel = START[2] + d.reach.top_shrunk + u(rng, 0.5, 1.0);
        out.push(d.cuboid(at, centre, 0.5 * sill, [0.5 * t, 0.5 * width, 0.5 * sill]));
        out.push(d.cuboid(
            at,
            centre,
            0.5 * (lintel + top),
            [0.5 * t, 0.5 * width, 0.5 * (top - lintel)],
        ));
    }
    out
}

/// A slab over the route: its underside below the open formation's UAVs, above them opened.
fn ceiling(d: &Draw, rng: &mut ChaCha8Rng) -> Result<Vec<Obstacle>, String> {
    let r = d.reach;
    let (lo, hi) = (r.top_opened + 0.35, r.top_open - 0.05);
    if lo >= hi {
        return Err("ceiling: the formation opens too little to pass under anything".into());
    }
    let under = START[2] + u(rng, lo, hi);
    let (u0, u1) = d.free_ends();
    let len = u(rng, 2.0, 5.0).min(u1 - u0);
    let at = u(rng, u0, u1 - len);
    Ok(vec![d.cuboid(
        at + 0.5 * len,
        0.0,
        under + 0.5,
        [0.5 * len, 8.0, 0.5],
    )])
}

/// Two walls along the route, closer than the open formation is wide.
fn corridor(d: &Draw, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let (u0, u1) = d.free_ends();
    let half = 0.5 * u(rng, 2.0 * d.reach.shrunk + 0.8, 2.0 * d.reach.open + 0.2);
    let (a, b) = (u(rng, u0, u0 + 2.0), u(rng, u1 - 2.0, u1));
    let top = START[2] + d.reach.top_shrunk + 2.0;
    let len = 0.5 * (b - a);
    [1.0, -1.0]
        .into_iter()
        .map(|s| {
            d.cuboid(
                a + len,
                s * (half + 0.25),
                0.5 * top,
                [len, 0.25, 0.5 * top],
            )
        })
        .collect()
}

/// Columns around the formation, between its cables; the goal a yaw of 30-60 deg.
fn columns(d: &mut Draw, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let f = &d.cfg.system.formation;
    let mut az: Vec<f64> = (0..f.count()).map(|i| f.azimuth_of(i)).collect();
    az.sort_by(f64::total_cmp);
    let n = az.len();
    let r = 0.25;
    // Outside the squeezed ring with the mark to spare, near the open one.
    let rho = u(
        rng,
        d.reach.shrunk + CLEARANCE_M + r + 0.2,
        d.reach.open + r + 0.6,
    );
    let count = rng.random_range(3..=4);
    let first = rng.random_range(0..n);
    let top = START[2] + d.reach.top_shrunk + 2.0;
    let out = (0..count)
        .map(|k| {
            let i = (first + k * n / count) % n;
            let next = if i + 1 < n {
                az[i + 1]
            } else {
                az[0] + std::f64::consts::TAU
            };
            let a = 0.5 * (az[i] + next);
            let (x, y) = (START[0] + rho * a.cos(), START[1] + rho * a.sin());
            Obstacle::Capsule {
                a: [x, y, 0.0],
                b: [x, y, top],
                radius: r,
            }
        })
        .collect();
    let yaw = u(rng, 30.0, 60.0) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    d.cfg.goal.rpy_deg = Some([0.0, 0.0, yaw]);
    d.cfg.goal.orientation_tolerance_deg = 1.0;
    d.psi = 0.0;
    out
}

/// Three to six poles, boxes and balls about the route.
fn mixed(d: &Draw, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let (u0, u1) = d.free_ends();
    let top = START[2] + d.reach.top_shrunk + 2.0;
    (0..rng.random_range(3..=6))
        .map(|_| {
            let (x, y) = (u(rng, u0, u1), u(rng, -4.0, 4.0));
            match rng.random_range(0..4) {
                0 => d.pole(x, y, top, u(rng, 0.1, 0.3)),
                // A block from the floor to above everything.
                1 => d.cuboid(
                    x,
                    y,
                    0.5 * top,
                    [u(rng, 0.3, 1.2), u(rng, 0.3, 1.2), 0.5 * top],
                ),
                // A low block under the route.
                2 => {
                    let h = START[2] - u(rng, 1.0, 2.0);
                    d.cuboid(x, y, 0.5 * h, [u(rng, 0.5, 1.5), u(rng, 0.5, 1.5), 0.5 * h])
                }
                _ => Obstacle::Sphere {
                    center: d.at(x, y, START[2] + u(rng, -1.5, 3.0)),
                    radius: u(rng, 0.3, 1.0),
                },
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_deterministic_and_every_family_has_them() {
        for (k, f) in Family::ALL.into_iter().enumerate() {
            let a = scene(f, k as u64).unwrap_or_else(|e| panic!("{e}"));
            let b = scene(f, k as u64).unwrap();
            assert_eq!(toml::to_string(&a).unwrap(), toml::to_string(&b).unwrap());
            assert_eq!(a.scenario, scene_name(f, k as u64));
            assert!(!a.obstacles.is_empty(), "{f}");
            assert!(CABLES.contains(&a.uavs()));
            assert!((1.0..=2.5).contains(&a.system.payload.mass));
            assert!((1.5..=3.0).contains(&a.system.formation.cable_length[0]));
            assert!(a.marks.goal_reached && a.marks.tensions_within_limits);
        }
        assert_eq!(family_of(8), Family::Gap);
        assert_eq!(Family::from_name("ceiling"), Some(Family::Ceiling));
    }

    /// The families do what they say to the open formation: each scene's obstacles are in
    /// its way (the route needs a squeeze or a detour), so the suite tests the squeezing.
    #[test]
    fn the_open_formation_does_not_fly_the_straight_line() {
        for (k, f) in Family::ALL.into_iter().enumerate() {
            if f == Family::Columns || f == Family::Mixed {
                continue;
            }
            for seed in [k as u64, 100 + k as u64] {
                let c = scene(f, seed).unwrap();
                let set = ObstacleSet::from_config(&c.obstacles).unwrap();
                let fm = acts_haptic::setup::formation_model(&c);
                let goal = Vector3::from(c.goal.position.unwrap());
                let r = route::plan(
                    &Vector3::from(START),
                    &[goal],
                    &set,
                    &fm,
                    &acts_haptic::setup::route_params(&c),
                )
                .unwrap();
                let straight = r.waypoints.len() == 1 && r.sections.is_empty();
                assert!(!straight, "{}: nothing in the way", c.scenario);
            }
        }
    }
}
