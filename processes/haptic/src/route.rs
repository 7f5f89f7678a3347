//! `Route`: the way a person who knows the scene would take the payload to its goal, and
//! where on it the formation has to be squeezed (the "shrink" and "open" buttons of 5.1).
//!
//! World frame, z up, metres, radians. The formation is two convex bodies at the payload
//! position, both turned by the payload's attitude along the route:
//! - the payload box, kept `margin` from every obstacle;
//! - the hull of the cable attachment points and the UAVs' cable anchors, kept
//!   `uav_margin + uav_radius` (the UAVs are spheres at its corners). `uav_margin` is below
//!   the clearance mark: the hull offsets every cable alike, while the avoidance turns each
//!   cable away from what it nears, and keeps the mark.
//!
//! A squeeze offset `delta` is added to every cable's elevation (delta > 0: narrower and
//! higher, "shrink"; delta < 0: wider and lower, "open"), within the elevation limits. The
//! hull is conservative: whatever lies between the cables is in the way, so a pole or a
//! column has to stay outside the UAV ring; it cannot pass between two cables and out again,
//! the payload being in between.
//!
//! Planning, per leg: an 8-connected grid of `cell` in the horizontal plane, the height
//! interpolated along the leg. A cell is passable when some offset clears it, and a step costs
//! its length times `1 + SQUEEZE_COST * |delta|` with the smallest offset that clears it: the
//! route squeezes through a gap rather than take a detour much longer than the gap. A* (the
//! `pathfinding` crate), then string pulling: a straight segment replaces a run of cells when
//! none of its samples needs more squeeze than the run did. Built once at start-up (it
//! allocates); the operator only reads it.

use acts_generator::obstacles::{ConvexBody, ObstacleSet};
use nalgebra::{Matrix3, Vector3};
use pathfinding::prelude::astar;
use std::fmt;

/// Extra cost of a metre flown squeezed, per radian of squeeze.
pub const SQUEEZE_COST: f64 = 1.0;

/// The formation as the planner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct FormationModel {
    /// Attachment points P_b_i (m, payload frame).
    pub attachments: Vec<Vector3<f64>>,
    /// Cable lengths (m), elevations and azimuths (rad, payload frame), one per cable.
    pub lengths: Vec<f64>,
    pub elevations: Vec<f64>,
    pub azimuths: Vec<f64>,
    /// Cable anchor relative to the UAV's centre of mass (m; the UAV level).
    pub anchor_offset: Vector3<f64>,
    /// Half extents of the payload box (m).
    pub half_extents: Vector3<f64>,
    /// Radius of a UAV's sphere (m).
    pub uav_radius: f64,
    /// Elevation limits (rad): no cable is squeezed beyond them.
    pub elevation_min: f64,
    pub elevation_max: f64,
    /// The payload's attitude along the route (translation holds it).
    pub rotation: Matrix3<f64>,
}

impl FormationModel {
    /// Cable anchor `i` relative to the payload's centre with every elevation offset by
    /// `delta` (rad).
    pub fn anchor(&self, i: usize, delta: f64) -> Vector3<f64> {
        let (e, a) = (self.elevations[i] + delta, self.azimuths[i]);
        let n = Vector3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
        self.rotation * (self.attachments[i] + n * self.lengths[i])
    }

    /// The mean elevation offset (rad) of what is seen: the payload at `position` turned by
    /// `rotation`, the UAVs' centres at `uavs` (one per cable).
    pub fn seen_offset(
        &self,
        position: &Vector3<f64>,
        rotation: &Matrix3<f64>,
        uavs: &[Vector3<f64>],
    ) -> f64 {
        let m = self.attachments.len().min(uavs.len());
        if m == 0 {
            return 0.0;
        }
        let mut sum = 0.0;
        for i in 0..m {
            let d = uavs[i] + self.anchor_offset - (position + rotation * self.attachments[i]);
            let l = d.norm();
            let e = if l > 0.0 {
                (d.z / l).clamp(-1.0, 1.0).asin()
            } else {
                self.elevations[i]
            };
            sum += e - self.elevations[i];
        }
        sum / m as f64
    }

    /// How far (rad) every elevation can be offset alike, down and up, before one cable
    /// reaches a limit: the range of the operator's squeeze.
    pub fn squeeze_range(&self) -> (f64, f64) {
        acts_generator::formation::squeeze_range(
            &self.elevations,
            self.elevation_min,
            self.elevation_max,
        )
    }

    /// Squeeze offsets to try, smallest first: 0, then +-`step`, +-2 `step`, ... and the
    /// limits themselves, none taking a cable beyond them.
    fn offsets(&self, step: f64) -> Vec<f64> {
        let (down, up) = self.squeeze_range();
        let mut out = vec![0.0];
        let mut k = 1.0;
        while k * step < up.max(down) + step {
            for d in [(k * step).min(up), -(k * step).min(down)] {
                if d != 0.0 && !out.iter().any(|o: &f64| (o - d).abs() < 1e-9) {
                    out.push(d);
                }
            }
            k += 1.0;
        }
        out
    }
}

/// Planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteParams {
    /// Grid cell (m).
    pub cell: f64,
    /// Clearance of the payload from every obstacle (m): the scene's clearance mark.
    pub margin: f64,
    /// Clearance of the UAVs' spheres (m), with every cable squeezed alike.
    pub uav_margin: f64,
    /// Squeeze offsets are tried in steps of this (rad).
    pub squeeze_step: f64,
    /// Room around the leg's end points (m), beyond the formation's own reach.
    pub padding: f64,
    /// Most grid cells per leg; a larger leg is planned on coarser cells.
    pub max_cells: usize,
}

impl Default for RouteParams {
    fn default() -> Self {
        Self {
            cell: 0.25,
            margin: 0.3,
            uav_margin: 0.2,
            squeeze_step: 5f64.to_radians(),
            padding: 4.0,
            max_cells: 250_000,
        }
    }
}

/// A stretch of the route that needs the formation squeezed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section {
    /// Arc length along the route where it begins and ends (m).
    pub from: f64,
    pub to: f64,
    /// The squeeze it needs (rad; > 0 shrink, < 0 open): the largest along it.
    pub offset: f64,
}

/// A planned route: waypoints after `start`, and the stretches to fly squeezed.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    pub start: Vector3<f64>,
    pub waypoints: Vec<Vector3<f64>>,
    /// Per waypoint, the index of the goal (as given to [`plan`]) its leg leads to.
    pub legs: Vec<usize>,
    pub sections: Vec<Section>,
}

impl Route {
    /// Arc length (m) at the start of each leg, and the total at the end.
    pub fn leg_starts(&self) -> Vec<f64> {
        let mut out = vec![0.0];
        let mut prev = self.start;
        for w in &self.waypoints {
            out.push(out.last().unwrap() + (w - prev).norm());
            prev = *w;
        }
        out
    }

    pub fn length(&self) -> f64 {
        *self.leg_starts().last().unwrap()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum RouteError {
    /// No passable way from `from` to `to`, even squeezed as far as the limits allow.
    NoRoute {
        from: Vector3<f64>,
        to: Vector3<f64>,
    },
    /// The formation's hull could not be built (cables of no extent).
    Degenerate,
    /// The obstacles to plan around could not be built.
    Map(String),
}

impl fmt::Display for RouteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoRoute { from, to } => write!(
                f,
                "no route from [{:.2}, {:.2}, {:.2}] to [{:.2}, {:.2}, {:.2}] that the \
                 formation fits through, even squeezed to its elevation limits",
                from.x, from.y, from.z, to.x, to.y, to.z
            ),
            Self::Degenerate => write!(f, "the formation spans no volume"),
            Self::Map(e) => write!(f, "the operator's map: {e}"),
        }
    }
}

impl std::error::Error for RouteError {}

/// The formation's bodies at each squeeze offset.
struct Bodies<'a> {
    obstacles: &'a ObstacleSet,
    offsets: Vec<f64>,
    payload: ConvexBody,
    hulls: Vec<ConvexBody>,
    margin: f64,
    uav_margin: f64,
}

impl<'a> Bodies<'a> {
    fn new(
        obstacles: &'a ObstacleSet,
        f: &FormationModel,
        p: &RouteParams,
    ) -> Result<Self, RouteError> {
        let mut offsets = f.offsets(p.squeeze_step);
        offsets.truncate(64); // one bit each in `clearing`
        let hulls = offsets
            .iter()
            .map(|&d| {
                let pts: Vec<Vector3<f64>> = (0..f.attachments.len())
                    .flat_map(|i| [f.rotation * f.attachments[i], f.anchor(i, d)])
                    .collect();
                ConvexBody::hull(&pts).ok_or(RouteError::Degenerate)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            obstacles,
            payload: ConvexBody::cuboid(&f.half_extents, &f.rotation),
            hulls,
            offsets,
            margin: p.margin,
            uav_margin: p.uav_margin + f.uav_radius,
        })
    }

    /// Index of the smallest offset that clears `at`, if any.
    fn level(&self, at: &Vector3<f64>) -> Option<usize> {
        let mask = self.clearing(at);
        (mask != 0).then(|| mask.trailing_zeros() as usize)
    }

    /// The offsets that clear `at`, bit k for offset k (none if the payload does not clear).
    fn clearing(&self, at: &Vector3<f64>) -> u64 {
        if self.obstacles.clearance(&self.payload, at, self.margin) < self.margin {
            return 0;
        }
        let mut mask = 0;
        for (k, h) in self.hulls.iter().enumerate() {
            if self.obstacles.clearance(h, at, self.uav_margin) >= self.uav_margin {
                mask |= 1 << k;
            }
        }
        mask
    }

    /// Cost factor of a metre at `level`.
    fn factor(&self, level: usize) -> f64 {
        1.0 + SQUEEZE_COST * self.offsets[level].abs()
    }
}

/// Fixed-point cost unit of the search (0.1 mm).
const COST_UNIT: f64 = 1e4;
const UNKNOWN: u8 = u8::MAX;
const BLOCKED: u8 = u8::MAX - 1;

/// One leg's grid: cells around the leg, the levels found so far.
struct Grid<'b, 'a> {
    bodies: &'b Bodies<'a>,
    origin: Vector3<f64>,
    cell: f64,
    nx: i32,
    ny: i32,
    from: Vector3<f64>,
    to: Vector3<f64>,
    levels: Vec<u8>,
}

impl Grid<'_, '_> {
    fn point(&self, (i, j): (i32, i32)) -> Vector3<f64> {
        let mut p = self.origin + Vector3::new(i as f64 * self.cell, j as f64 * self.cell, 0.0);
        p.z = self.height(&p);
        p
    }

    /// The leg's height where `p` projects onto it.
    fn height(&self, p: &Vector3<f64>) -> f64 {
        let (a, b) = (self.from.xy(), self.to.xy());
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 {
            ((p.xy() - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.from.z + (self.to.z - self.from.z) * t
    }

    fn node(&self, p: &Vector3<f64>) -> (i32, i32) {
        let q = (p - self.origin) / self.cell;
        (q.x.round() as i32, q.y.round() as i32)
    }

    fn inside(&self, (i, j): (i32, i32)) -> bool {
        i >= 0 && j >= 0 && i < self.nx && j < self.ny
    }

    /// The level of a cell (memoized); the end cells are passable whatever their level.
    fn level(&mut self, n: (i32, i32)) -> Option<usize> {
        if !self.inside(n) {
            return None;
        }
        let k = (n.1 * self.nx + n.0) as usize;
        if self.levels[k] == UNKNOWN {
            let p = self.point(n);
            self.levels[k] = match self.bodies.level(&p) {
                Some(l) => l as u8,
                None if n == self.node(&self.from) || n == self.node(&self.to) => {
                    (self.bodies.offsets.len() - 1) as u8
                }
                None => BLOCKED,
            };
        }
        (self.levels[k] != BLOCKED).then_some(self.levels[k] as usize)
    }

    /// Cost factor along the straight segment `a`-`b` (the largest of its samples), or
    /// `None` if a sample is blocked.
    fn segment_factor(&mut self, a: &Vector3<f64>, b: &Vector3<f64>) -> Option<f64> {
        let n = (((b - a).xy().norm() / (0.5 * self.cell)).ceil() as usize).max(1);
        let mut worst: f64 = 1.0;
        for s in 0..=n {
            let p = a + (b - a) * (s as f64 / n as f64);
            let l = self.level(self.node(&p))?;
            worst = worst.max(self.bodies.factor(l));
        }
        Some(worst)
    }
}

/// Plans a route from `start` through `goals` in order (payload positions, m).
pub fn plan(
    start: &Vector3<f64>,
    goals: &[Vector3<f64>],
    obstacles: &ObstacleSet,
    formation: &FormationModel,
    params: &RouteParams,
) -> Result<Route, RouteError> {
    let bodies = Bodies::new(obstacles, formation, params)?;
    let reach = (0..formation.attachments.len())
        .map(|i| formation.anchor(i, 0.0).xy().norm())
        .fold(formation.half_extents.norm(), f64::max)
        + formation.uav_radius
        + params.margin;
    let mut waypoints = Vec::new();
    let mut legs = Vec::new();
    let mut from = *start;
    for (k, to) in goals.iter().enumerate() {
        // A detour wider than the padding: look again over a grid three times as wide.
        let leg = plan_leg(&from, to, &bodies, reach, params.padding, params).or_else(|_| {
            plan_leg(
                &from,
                to,
                &bodies,
                reach,
                WIDE_PADDING * params.padding,
                params,
            )
        })?;
        legs.extend(std::iter::repeat_n(k, leg.len()));
        waypoints.extend(leg);
        from = *to;
    }
    let route = Route {
        start: *start,
        waypoints,
        legs,
        sections: Vec::new(),
    };
    let sections = sections(&route, &bodies, params.cell * 0.5);
    Ok(Route { sections, ..route })
}

/// How much wider than `padding` the second look for a leg's route is.
const WIDE_PADDING: f64 = 3.0;

/// The waypoints of one leg, ending at `to` exactly, over a grid `padding` (m) beyond the
/// formation's reach around the leg.
fn plan_leg(
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    bodies: &Bodies,
    reach: f64,
    padding: f64,
    p: &RouteParams,
) -> Result<Vec<Vector3<f64>>, RouteError> {
    let pad = reach + padding;
    let lo = from.xy().inf(&to.xy()).add_scalar(-pad);
    let hi = from.xy().sup(&to.xy()).add_scalar(pad);
    let size = hi - lo;
    let mut cell = p.cell;
    while (size.x / cell).ceil() * (size.y / cell).ceil() > p.max_cells as f64 {
        cell *= 1.5;
    }
    // The grid is anchored at the leg's start, so that it lies on a node.
    let shift = ((from.xy() - lo) / cell).map(f64::ceil) * cell;
    let origin = Vector3::new(from.x - shift.x, from.y - shift.y, 0.0);
    let nx = ((hi.x - origin.x) / cell).ceil() as i32 + 1;
    let ny = ((hi.y - origin.y) / cell).ceil() as i32 + 1;
    let mut g = Grid {
        bodies,
        origin,
        cell,
        nx,
        ny,
        from: *from,
        to: *to,
        levels: vec![UNKNOWN; (nx * ny) as usize],
    };
    let (s, t) = (g.node(from), g.node(to));
    let no_route = || RouteError::NoRoute {
        from: *from,
        to: *to,
    };
    g.level(s).ok_or_else(no_route)?;
    let g = std::cell::RefCell::new(g);
    let steps = [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 1),
        (1, -1),
        (-1, 1),
        (-1, -1),
    ];
    let (path, _) = astar(
        &s,
        |&n| {
            let mut g = g.borrow_mut();
            let here = g.level(n).map_or(1.0, |l| g.bodies.factor(l));
            steps
                .iter()
                .filter_map(|&(di, dj)| {
                    let m = (n.0 + di, n.1 + dj);
                    let l = g.level(m)?;
                    let len = ((di * di + dj * dj) as f64).sqrt() * cell;
                    // Each half of the step at its own cell's cost.
                    let f = 0.5 * (here + g.bodies.factor(l));
                    Some((m, (len * f * COST_UNIT) as u64))
                })
                .collect::<Vec<_>>()
        },
        |&n| {
            let d = (((n.0 - t.0) as f64).powi(2) + ((n.1 - t.1) as f64).powi(2)).sqrt();
            (d * cell * COST_UNIT).floor() as u64
        },
        |&n| n == t,
    )
    .ok_or_else(no_route)?;
    let mut g = g.into_inner();
    let pts: Vec<Vector3<f64>> = path
        .iter()
        .enumerate()
        .map(|(k, &n)| match k {
            0 => *from,
            k if k == path.len() - 1 => *to,
            _ => g.point(n),
        })
        .collect();
    // The largest cost factor of the run up to each cell.
    let factors: Vec<f64> = path
        .iter()
        .map(|&n| g.level(n).map_or(1.0, |l| g.bodies.factor(l)))
        .collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < pts.len() - 1 {
        let mut j = pts.len() - 1;
        while j > i + 1 {
            let run = factors[i..=j].iter().cloned().fold(1.0, f64::max);
            if g.segment_factor(&pts[i], &pts[j])
                .is_some_and(|f| f <= run + 1e-9)
            {
                break;
            }
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    Ok(out)
}

/// The stretches of `route` that need a squeeze, sampled every `step` (m). Each stretch gets
/// one offset that clears all of it where one does (the smallest such): the formation cannot
/// shrink at a ceiling's edge and open under it a moment later.
fn sections(route: &Route, bodies: &Bodies, step: f64) -> Vec<Section> {
    // Arc length and the offsets that clear it (bit k: offset k), for every sample.
    let mut samples = Vec::new();
    let mut s0 = 0.0;
    let mut prev = route.start;
    for w in &route.waypoints {
        let len = (w - prev).norm();
        let n = ((len / step).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            samples.push((s0 + len * t, bodies.clearing(&(prev + (w - prev) * t))));
        }
        s0 += len;
        prev = *w;
    }
    let mut out: Vec<Section> = Vec::new();
    // The stretch being grown: where it began and ended, the offsets that clear all of it.
    let mut open: Option<(f64, f64, u64)> = None;
    let close = |o: Option<(f64, f64, u64)>, out: &mut Vec<Section>| {
        if let Some((from, to, common)) = o {
            let k = common.trailing_zeros() as usize;
            out.push(Section {
                from,
                to,
                offset: bodies.offsets[k],
            });
        }
    };
    for &(s, mask) in &samples {
        if mask & 1 == 1 || mask == 0 {
            // Open formation fits (or nothing fits: an end point the planner let through).
            close(open.take(), &mut out);
            continue;
        }
        open = match open {
            Some((from, _, common)) if common & mask != 0 => Some((from, s, common & mask)),
            o => {
                close(o, &mut out);
                Some((s, s, mask))
            }
        };
    }
    close(open, &mut out);
    out
}

/// The shipped 8-cable formation: 2 m cables at 38/42 deg, attachments 0.28 m out.
#[cfg(test)]
pub(crate) fn test_formation() -> FormationModel {
    let attachments = (0..8)
        .map(|i| {
            let off: f64 = if i % 2 == 0 { 35.0 } else { -35.0 };
            let th = (45.0 * i as f64 + off).to_radians();
            Vector3::new(0.28 * th.cos(), 0.28 * th.sin(), 0.1)
        })
        .collect();
    FormationModel {
        attachments,
        lengths: vec![2.0; 8],
        elevations: (0..8)
            .map(|i| if i % 2 == 0 { 38f64 } else { 42.0 }.to_radians())
            .collect(),
        azimuths: (0..8).map(|i| (45.0 * i as f64).to_radians()).collect(),
        anchor_offset: Vector3::new(0.0, 0.0, -0.05),
        half_extents: Vector3::new(0.3, 0.3, 0.1),
        uav_radius: 0.25,
        elevation_min: 25f64.to_radians(),
        elevation_max: 70f64.to_radians(),
        rotation: Matrix3::identity(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acts_generator::obstacles::Obstacle;

    fn formation() -> FormationModel {
        test_formation()
    }

    fn set(o: &[Obstacle]) -> ObstacleSet {
        ObstacleSet::new(o).unwrap()
    }

    fn cuboid(c: [f64; 3], h: [f64; 3]) -> Obstacle {
        Obstacle::Cuboid {
            center: Vector3::from(c),
            half_extents: Vector3::from(h),
            yaw: 0.0,
        }
    }

    fn pole(x: f64, y: f64, r: f64) -> Obstacle {
        Obstacle::Capsule {
            a: Vector3::new(x, y, 0.0),
            b: Vector3::new(x, y, 8.0),
            radius: r,
        }
    }

    /// Every sample of the route clears the payload and, at the section's squeeze, the UAVs.
    fn assert_clear(r: &Route, o: &ObstacleSet, f: &FormationModel) {
        let p = RouteParams::default();
        let b = Bodies::new(o, f, &p).unwrap();
        let mut prev = r.start;
        for w in &r.waypoints {
            for k in 0..=50 {
                let x = prev + (w - prev) * (k as f64 / 50.0);
                let l = b.level(&x).unwrap_or_else(|| panic!("blocked at {x}"));
                let d = b.obstacles.clearance(&b.hulls[l], &x, 1.0);
                assert!(b.obstacles.clearance(&b.payload, &x, 1.0) >= p.margin);
                assert!(d >= p.uav_margin + f.uav_radius, "{d} m at {x}");
            }
            prev = *w;
        }
    }

    #[test]
    fn a_clear_leg_is_the_straight_line() {
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(10.0, 3.0, 4.0));
        let o = set(&[cuboid([5.0, 10.0, 4.0], [1.0, 1.0, 4.0])]);
        let r = plan(&a, &[b], &o, &formation(), &RouteParams::default()).unwrap();
        assert_eq!(r.waypoints, vec![b]);
        assert!(r.sections.is_empty(), "{:?}", r.sections);
    }

    #[test]
    fn a_wall_with_an_open_end_is_flown_around_and_the_formation_kept() {
        // A wall across the line from y = -1 to y = 12: the way round its near end is short.
        let o = set(&[cuboid([5.0, 5.5, 4.0], [0.5, 6.5, 4.0])]);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(10.0, 0.0, 4.0));
        let f = formation();
        let r = plan(&a, &[b], &o, &f, &RouteParams::default()).unwrap();
        assert!(r.waypoints.len() >= 2, "{:?}", r.waypoints);
        // It passes below the wall's end, the open formation clear of it.
        let lowest = r.waypoints.iter().map(|w| w.y).fold(0.0, f64::min);
        assert!(lowest < -1.0 - 1.8, "{:?}", r.waypoints);
        // Past its corner at most a slight squeeze: the detour keeps the formation open.
        assert!(
            r.sections
                .iter()
                .all(|s| s.offset.abs() <= 5f64.to_radians() + 1e-9),
            "{:?}",
            r.sections
        );
        assert_clear(&r, &o, &f);
        assert_eq!(*r.waypoints.last().unwrap(), b);
    }

    #[test]
    fn a_gap_in_a_long_wall_is_flown_through_shrunk() {
        // The passage scene: a wall 10 m long each side with a 3.1 m gap on the line. The open
        // formation (1.8 m out) does not fit, squeezed toward 70 deg (0.96 m out) it does.
        let o = set(&[
            cuboid([5.5, 6.55, 4.0], [1.0, 5.0, 4.0]),
            cuboid([5.5, -6.55, 4.0], [1.0, 5.0, 4.0]),
        ]);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(12.0, 0.0, 4.0));
        let f = formation();
        let r = plan(&a, &[b], &o, &f, &RouteParams::default()).unwrap();
        assert_eq!(r.waypoints, vec![b]);
        assert_eq!(r.sections.len(), 1, "{:?}", r.sections);
        let s = r.sections[0];
        // Shrunk, over the wall and the 1.8 m the open formation reaches beyond its faces.
        assert!(s.offset > 15f64.to_radians(), "{s:?}");
        assert!(s.from < 4.5 - 1.0 && s.to > 6.5 + 1.0, "{s:?}");
        assert_clear(&r, &o, &f);
    }

    #[test]
    fn a_low_ceiling_is_flown_under_opened() {
        // A slab over the route, 1.6 m above the payload: the UAVs (1.4 m above it at 40 deg,
        // plus their radius and the margin) fit under it only lowered.
        let o = set(&[cuboid([6.0, 0.0, 6.6], [1.5, 6.0, 1.0])]);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(12.0, 0.0, 4.0));
        let f = formation();
        let r = plan(&a, &[b], &o, &f, &RouteParams::default()).unwrap();
        assert_eq!(r.waypoints, vec![b]);
        assert_eq!(r.sections.len(), 1, "{:?}", r.sections);
        assert!(r.sections[0].offset < 0.0, "{:?}", r.sections);
        assert_clear(&r, &o, &f);
    }

    #[test]
    fn a_pole_forest_is_crossed_between_the_poles() {
        // Poles 4 m apart on a grid across the line: the straight line runs into a pole row,
        // the way between the rows fits the shrunk formation.
        let mut poles = Vec::new();
        for i in 0..3 {
            for j in -3..=3 {
                poles.push(pole(4.0 + 4.0 * i as f64, 4.0 * j as f64, 0.15));
            }
        }
        let o = set(&poles);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(16.0, 0.0, 4.0));
        let f = formation();
        let r = plan(&a, &[b], &o, &f, &RouteParams::default()).unwrap();
        assert!(r.waypoints.len() > 1, "{:?}", r.waypoints);
        assert_clear(&r, &o, &f);
    }

    #[test]
    fn a_gap_beyond_the_first_look_is_found_by_the_wider_one() {
        // A long wall whose only gap (y = 9..15 m) lies beyond the first grid's reach of the
        // straight leg; the second look, three times as wide, finds it.
        let o = set(&[
            cuboid([5.0, -10.5, 4.0], [0.5, 19.5, 10.0]),
            cuboid([5.0, 22.5, 4.0], [0.5, 7.5, 10.0]),
        ]);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(10.0, 0.0, 4.0));
        let f = formation();
        let r = plan(&a, &[b], &o, &f, &RouteParams::default()).unwrap();
        let highest = r.waypoints.iter().map(|w| w.y).fold(0.0, f64::max);
        assert!(highest > 9.0 && highest < 15.0, "{:?}", r.waypoints);
        assert_eq!(r.legs, vec![0; r.waypoints.len()]);
        assert_clear(&r, &o, &f);
    }

    #[test]
    fn a_closed_wall_has_no_route() {
        let o = set(&[cuboid([5.0, 0.0, 4.0], [0.5, 30.0, 10.0])]);
        let (a, b) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(10.0, 0.0, 4.0));
        let e = plan(&a, &[b], &o, &formation(), &RouteParams::default()).unwrap_err();
        assert!(matches!(e, RouteError::NoRoute { .. }), "{e}");
        assert!(e.to_string().contains("[10.00, 0.00, 4.00]"), "{e}");
    }

    #[test]
    fn the_seen_offset_is_the_elevation_change() {
        let f = formation();
        let p = Vector3::new(1.0, 2.0, 4.0);
        for d in [0.0, 0.2, -0.1] {
            let uavs: Vec<Vector3<f64>> = (0..8)
                .map(|i| p + f.anchor(i, d) - f.anchor_offset)
                .collect();
            let seen = f.seen_offset(&p, &Matrix3::identity(), &uavs);
            assert!((seen - d).abs() < 1e-9, "{seen} vs {d}");
        }
    }
}
