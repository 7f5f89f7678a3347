//! `VirtualOperator`: a model of the person of section 5 holding a 3-DoF device.
//!
//! What it has is what a person has: its hand position and velocity (the device tip, device
//! frame, m and m/s), the force it feels (N, device frame) and the payload pose it sees (world
//! position in m, roll-pitch-yaw in rad). It returns the force its hand applies to the tip,
//! f_HD of Eq. 45 (N, device frame), and the buttons it holds.
//!
//! - Eyes: a delay line of `reaction_time` on the seen pose; the payload rate is a finite
//!   difference of the delayed pose over `velocity_window`.
//! - Intention: head for the current waypoint (payload positions in translation mode,
//!   roll-pitch-yaw in rotation mode) at `cruise_rate`, slowing as `approach_gain` * distance;
//!   the tip target is the inverse of the mapping (the person has learned Eq. 46).
//! - Hand: the target is band-limited by a critically damped 2nd-order filter at
//!   `bandwidth_hz` (~2 Hz voluntary motion) and the hand is a PD spring on the tip toward it,
//!   so a rendered force pushes the hand away by f / `hand_stiffness`.
//! - Buttons, as the person in 5.1.1/5.1.2 did: when the payload stops following the push
//!   (rate toward the goal < `follow_fraction` of the command while pushing) for `block_time`
//!   (>= the reaction time) after the link's round trip from the push's start (a push cannot
//!   show sooner; the station shows the round trip, [`SeenPayload::round_trip_s`]), it holds
//!   "shrink" (+0.1 rad/s) for at least `min_shrink_time` and
//!   until it sees the payload move again; once the payload has moved on by `moved_on` (m or
//!   rad) from where it got free, or it has not been blocked for `clear_time`, or a waypoint is
//!   reached, it holds "open" for as long as it shrank; at an intermediate waypoint it holds still meanwhile (it restores the
//!   formation before the next leg, as the person of 5.1.2 opened it before the roll and pitch).
//! - With a planned route ([`VirtualOperator::with_route`], translation): it flies the route's
//!   waypoints and knows the stretches that need a squeeze. It presses "open" ahead of a
//!   stretch that needs the formation lower (it sees a ceiling coming; it waits at the edge if
//!   not yet low enough). Blocked, or seeing a cable dragged half-way to its neighbour's place
//!   (a pole inside the formation, which the DIB does not feel), it squeezes toward what the
//!   stretch ahead needs and holds the button until the elevation it sees gets there; past
//!   the stretch it restores the formation. Stretches closer than a restore and a new squeeze
//!   take count as one. Blocks the plan does not explain fall back to the rules above.
//! - Stuck ([`VirtualOperator::with_replanner`]): making less than `STUCK_PROGRESS_M` of way
//!   along the route for `stuck_time`, it backs off along the way it came, marks the spot
//!   where its front UAV was impassable (a pole in its map as wide as the formation there),
//!   holds still while another route is planned, restores the formation and flies the new
//!   route. With no other way it stops and lets go.
//!
//! Pure and deterministic; the delay line is allocated at construction, `step` does not allocate.

use crate::attitude::wrap_angle;
use crate::mapping::{BUTTON_OPEN, BUTTON_SHRINK, MappingParams, Mode};
use crate::param::{ParamError, non_negative, positive};
use crate::replan::Replanner;
use crate::route::{FormationModel, Route, Section};
pub use crate::seen::SeenPayload;
use acts_generator::obstacles::{Obstacle, ObstacleSet};
use nalgebra::{Rotation3, Vector3};
use std::f64::consts::TAU;

/// What the operator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorPhase {
    /// Steering toward the current waypoint.
    Steering,
    /// Holding "shrink" because the payload is blocked.
    Shrinking,
    /// Holding "open" after the obstacle.
    Opening,
    /// Stuck: moving back the way it came.
    BackingOff,
    /// Holding still while another route is planned.
    Replanning,
    /// Last waypoint reached, formation restored: hand at rest at the centre.
    Done,
}

/// The operator's output for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorAction {
    /// f_HD: force of the hand on the tip (N, device frame).
    pub hand_force: Vector3<f64>,
    /// Buttons held.
    pub buttons: u32,
    /// Set once, at the first sight after [`VirtualOperator::resume`]: where the hand holds
    /// the tip. A person keeps holding the device while its process restarts, so the tip is
    /// where the push along the leg puts it, not back at the centre.
    pub tip_held_at: Option<Vector3<f64>>,
}

/// Parameters of the operator model.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatorParams {
    /// Cycle period (s).
    pub dt: f64,
    /// Channel the waypoints are in (must match the mapper's mode).
    pub mode: Mode,
    /// The mapping the operator has learned (Eq. 46).
    pub mapping: MappingParams,
    /// Largest tip displacement it uses per device axis (m).
    pub reach: Vector3<f64>,
    /// Payload positions (m) or roll-pitch-yaw (rad), in order.
    pub waypoints: Vec<Vector3<f64>>,
    /// A waypoint is reached within this distance (m or rad).
    pub tolerance: f64,
    /// Commanded rate when far from the waypoint (m/s or rad/s).
    pub cruise_rate: f64,
    /// Rate = min(cruise, approach_gain * distance) (1/s).
    pub approach_gain: f64,
    /// Delay on what it sees (s).
    pub reaction_time: f64,
    /// Window of its rate estimate (s).
    pub velocity_window: f64,
    /// Bandwidth of its voluntary motion (Hz).
    pub bandwidth_hz: f64,
    /// Hand PD spring on the tip: N/m and N s/m.
    pub hand_stiffness: f64,
    pub hand_damping: f64,
    /// It is pushing when its command toward the goal is >= push_fraction * cruise_rate.
    pub push_fraction: f64,
    /// The payload follows when its rate toward the goal is >= follow_fraction * command.
    pub follow_fraction: f64,
    /// Not following for this long (s, >= reaction_time) means blocked.
    pub block_time: f64,
    /// Shortest shrink once started (s): it keeps squeezing this long even if freed earlier.
    pub min_shrink_time: f64,
    /// Longest total shrink (s; 0.1 rad/s times this is the elevation budget).
    pub max_shrink_time: f64,
    /// Moved on by this much (m or rad) from where it got free: the obstacle is behind.
    pub moved_on: f64,
    /// Or not blocked for this long (s).
    pub clear_time: f64,
    /// If set, "blocked" also needs a felt force opposing the push of at least this (N).
    pub resistance: Option<f64>,
    /// With a replanner: less than `STUCK_PROGRESS_M` of way along the route for this long
    /// (s) means stuck.
    pub stuck_time: f64,
}

impl Default for OperatorParams {
    fn default() -> Self {
        Self::translation(Vec::new())
    }
}

impl OperatorParams {
    /// Translation task (5.1.1): 0.4 m/s cruise, 0.25 m tolerance, moves on after 10 m or
    /// 30 s unblocked (the paper's person shrank at ~20 s and opened at ~55 s).
    pub fn translation(waypoints: Vec<Vector3<f64>>) -> Self {
        Self {
            dt: 1e-3,
            mode: Mode::Translation,
            mapping: MappingParams::default(),
            reach: Vector3::new(0.064, 0.048, 0.028),
            waypoints,
            tolerance: 0.25,
            cruise_rate: 0.4,
            approach_gain: 0.5,
            reaction_time: 0.25,
            velocity_window: 0.2,
            bandwidth_hz: 2.0,
            hand_stiffness: 300.0,
            hand_damping: 10.0,
            push_fraction: 0.3,
            follow_fraction: 0.3,
            block_time: 1.0,
            min_shrink_time: 0.0,
            max_shrink_time: 8.0,
            moved_on: 10.0,
            clear_time: 30.0,
            resistance: None,
            stuck_time: 15.0,
        }
    }

    /// Rotation task (5.1.2): 0.1 rad/s cruise, 0.02 rad tolerance, moves on after 0.5 rad or
    /// 15 s unblocked (the paper's person shrank at ~5 s and opened at ~20 s).
    pub fn rotation(waypoints: Vec<Vector3<f64>>) -> Self {
        Self {
            mode: Mode::Rotation,
            mapping: MappingParams {
                initial_mode: Mode::Rotation,
                ..MappingParams::default()
            },
            tolerance: 0.02,
            cruise_rate: 0.1,
            moved_on: 0.5,
            clear_time: 15.0,
            ..Self::translation(waypoints)
        }
    }

    pub fn validate(&self) -> Result<(), ParamError> {
        self.mapping.validate()?;
        positive("operator.dt", self.dt)?;
        for i in 0..3 {
            positive("operator.reach", self.reach[i])?;
        }
        for w in &self.waypoints {
            for x in w.iter() {
                if !x.is_finite() {
                    return Err(ParamError::new("operator.waypoints", *x, "must be finite"));
                }
            }
        }
        positive("operator.tolerance", self.tolerance)?;
        positive("operator.cruise_rate", self.cruise_rate)?;
        positive("operator.approach_gain", self.approach_gain)?;
        non_negative("operator.reaction_time", self.reaction_time)?;
        if self.velocity_window < self.dt || !self.velocity_window.is_finite() {
            return Err(ParamError::new(
                "operator.velocity_window",
                self.velocity_window,
                "must be finite and >= dt",
            ));
        }
        positive("operator.bandwidth_hz", self.bandwidth_hz)?;
        if self.bandwidth_hz * self.dt > 0.05 {
            return Err(ParamError::new(
                "operator.bandwidth_hz",
                self.bandwidth_hz,
                "must be < 0.05 / dt for the hand filter to be resolved",
            ));
        }
        positive("operator.hand_stiffness", self.hand_stiffness)?;
        non_negative("operator.hand_damping", self.hand_damping)?;
        for (f, v) in [
            ("operator.push_fraction", self.push_fraction),
            ("operator.follow_fraction", self.follow_fraction),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err(ParamError::new(f, v, "must be in (0, 1)"));
            }
        }
        if !(self.block_time.is_finite() && self.block_time >= self.reaction_time) {
            return Err(ParamError::new(
                "operator.block_time",
                self.block_time,
                "must be finite and >= reaction_time",
            ));
        }
        positive("operator.max_shrink_time", self.max_shrink_time)?;
        if !(self.min_shrink_time >= 0.0 && self.min_shrink_time <= self.max_shrink_time) {
            return Err(ParamError::new(
                "operator.min_shrink_time",
                self.min_shrink_time,
                "must be in [0, max_shrink_time]",
            ));
        }
        positive("operator.moved_on", self.moved_on)?;
        positive("operator.clear_time", self.clear_time)?;
        if !(self.stuck_time.is_finite() && self.stuck_time >= self.block_time) {
            return Err(ParamError::new(
                "operator.stuck_time",
                self.stuck_time,
                "must be finite and >= block_time",
            ));
        }
        if let Some(r) = self.resistance {
            non_negative("operator.resistance", r)?;
        }
        Ok(())
    }
}

/// The person model. See the module doc.
#[derive(Debug)]
pub struct VirtualOperator {
    p: OperatorParams,
    /// Ring of seen coordinates (position or rpy), newest at `head`.
    ring: Vec<Vector3<f64>>,
    head: usize,
    delay_steps: usize,
    window_steps: usize,
    seen_any: bool,
    last_seen: SeenPayload,
    waypoint: usize,
    phase: OperatorPhase,
    /// Band-limited hand set-point and its rate (device frame).
    set: Vector3<f64>,
    set_dot: Vector3<f64>,
    blocked_for: f64,
    unblocked_for: f64,
    shrunk: f64,
    opened: f64,
    total_shrink: f64,
    total_open: f64,
    free_at: Vector3<f64>,
    seen_rate: Vector3<f64>,
    /// Holding still while it opens the formation at a waypoint.
    pause: bool,
    /// Joining a task under way: where the route started (see [`VirtualOperator::resume`]).
    resume_from: Option<Vector3<f64>>,
    /// What it sees of the scene, to choose the button (see [`VirtualOperator::with_scene`]).
    scene: Option<Scene>,
    /// The button it squeezes with in this episode (the other restores).
    squeeze: u32,
    /// Its plan of the route (see [`VirtualOperator::with_route`]).
    plan: Option<Plan>,
    /// The squeeze (rad) this episode aims for, and the stretch it is for, when the plan
    /// says.
    aim: Option<f64>,
    episode: Option<Section>,
    /// Plans another route when it is stuck (see [`VirtualOperator::with_replanner`]).
    replanner: Option<Replanner>,
    /// Way made along the route: where it last made `STUCK_PROGRESS_M`, and for how long
    /// it has not since (s).
    progress_mark: f64,
    stalled_for: f64,
    /// Its own clock (s), when it started the push under way, and the round trip the
    /// station shows (s).
    clock: f64,
    push_since: Option<f64>,
    round_trip: f64,
    /// Backing off: the point it backs off to, the time left for it (s) and the spot it
    /// marks impassable once there, with its radius (m).
    back_to: Vector3<f64>,
    back_time: f64,
    stuck_spot: Vector3<f64>,
    stuck_radius: f64,
    /// Routes planned since the first.
    replans: usize,
}

/// A route planned through the scene, and the formation as the person knows it.
#[derive(Debug, Clone)]
struct Plan {
    route: Route,
    /// Arc length at the start of each leg (m).
    leg_starts: Vec<f64>,
    formation: FormationModel,
    /// Per cable, how far (rad) its azimuth may bend before it looks dragged: half-way to
    /// its nearest neighbour's place.
    bend_limit: Vec<f64>,
}

/// Where the payload is on the planned route, and what the route needs there.
#[derive(Debug, Clone, Copy)]
struct Guide {
    /// The stretch that needs a squeeze next: the one it is on or the first ahead.
    next: Option<Section>,
    /// Arc length of the seen payload (m).
    s: f64,
    /// The formation's elevation offset it sees (rad).
    seen: f64,
    /// A cable it sees bent half-way to its neighbour's place: the formation is being
    /// dragged around something inside it (a pole between the cables).
    bent: bool,
}

/// A squeeze is reached within this (rad).
const AIM_TOLERANCE: f64 = 0.02;
/// How far past a squeezed stretch it restores the formation (m).
const PAST_SECTION_M: f64 = 0.5;
/// Margin of the look-ahead beyond the distance covered while the buttons act (m).
const LOOK_AHEAD_M: f64 = 1.0;
/// Less way than this along the route (m) in `stuck_time` is stuck.
const STUCK_PROGRESS_M: f64 = 0.5;
/// Most routes it plans after the first: then it stops trying.
const MAX_REPLANS: usize = 8;
/// Half its height (m): it stands through any leg's height.
const STUCK_POLE_HALF_HEIGHT: f64 = 50.0;

/// The obstacles and the UAVs' count and radius, as the person sees them.
#[derive(Debug, Clone)]
struct Scene {
    obstacles: ObstacleSet,
    uavs: usize,
    radius: f64,
}

/// Distance from `c` to the segment `a`-`b`.
fn segment_distance(c: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let s = if l2 > 0.0 {
        ((c - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (c - (a + ab * s)).norm()
}

impl VirtualOperator {
    pub fn new(p: OperatorParams) -> Result<Self, ParamError> {
        p.validate()?;
        let delay_steps = (p.reaction_time / p.dt).round() as usize;
        let window_steps = ((p.velocity_window / p.dt).round() as usize).max(1);
        let n = delay_steps + window_steps + 1;
        let phase = if p.waypoints.is_empty() {
            OperatorPhase::Done
        } else {
            OperatorPhase::Steering
        };
        Ok(Self {
            p,
            ring: vec![Vector3::zeros(); n],
            head: 0,
            delay_steps,
            window_steps,
            seen_any: false,
            last_seen: SeenPayload::default(),
            waypoint: 0,
            phase,
            set: Vector3::zeros(),
            set_dot: Vector3::zeros(),
            blocked_for: 0.0,
            unblocked_for: 0.0,
            shrunk: 0.0,
            opened: 0.0,
            total_shrink: 0.0,
            total_open: 0.0,
            free_at: Vector3::zeros(),
            scene: None,
            squeeze: BUTTON_SHRINK,
            seen_rate: Vector3::zeros(),
            pause: false,
            resume_from: None,
            plan: None,
            aim: None,
            episode: None,
            replanner: None,
            progress_mark: 0.0,
            stalled_for: 0.0,
            clock: 0.0,
            push_since: None,
            round_trip: 0.0,
            back_to: Vector3::zeros(),
            back_time: 0.0,
            stuck_spot: Vector3::zeros(),
            stuck_radius: 0.0,
            replans: 0,
        })
    }

    /// Gives it a route planned through the scene ([`crate::route::plan`]) from where the
    /// payload starts: it flies the route's waypoints instead of its own, opens the formation
    /// ahead of a stretch that needs it lower (a ceiling it sees coming), squeezes a blocked
    /// formation as far as the stretch ahead needs, and restores it once past. Translation
    /// only; `formation` lets it judge the elevation it sees.
    pub fn with_route(mut self, route: Route, formation: FormationModel) -> Self {
        if self.p.mode == Mode::Translation && !route.waypoints.is_empty() {
            let a = &formation.azimuths;
            let bend_limit = (0..a.len())
                .map(|i| {
                    let gap = (0..a.len())
                        .filter(|&j| j != i)
                        .map(|j| wrap_angle(a[j] - a[i]).abs())
                        .fold(std::f64::consts::PI, f64::min);
                    0.5 * gap
                })
                .collect();
            self.plan = Some(Plan {
                leg_starts: Vec::new(),
                route: route.clone(),
                formation,
                bend_limit,
            });
            self.install(route);
            self.phase = OperatorPhase::Steering;
        }
        self
    }

    /// Lets it plan another way when it is stuck on its route (needs [`Self::with_route`]).
    pub fn with_replanner(mut self, r: Replanner) -> Self {
        if self.plan.is_some() {
            self.replanner = Some(r);
        }
        self
    }

    /// Routes it has planned since the first.
    pub fn replans(&self) -> usize {
        self.replans
    }

    /// Takes `route` as its plan, flown from its first waypoint.
    fn install(&mut self, mut route: Route) {
        route.sections = self.merged(&route.sections);
        self.p.waypoints = route.waypoints.clone();
        self.waypoint = 0;
        self.progress_mark = 0.0;
        self.stalled_for = 0.0;
        if let Some(plan) = self.plan.as_mut() {
            plan.leg_starts = route.leg_starts();
            plan.route = route;
        }
    }

    /// The point at arc length `s` (m) along the planned route.
    fn route_point(&self, s: f64) -> Option<Vector3<f64>> {
        let plan = self.plan.as_ref()?;
        let mut prev = plan.route.start;
        for (k, w) in plan.route.waypoints.iter().enumerate() {
            let (s0, s1) = (plan.leg_starts[k], plan.leg_starts[k + 1]);
            if s <= s1 || k + 1 == plan.route.waypoints.len() {
                let t = if s1 > s0 {
                    ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                return Some(prev + (w - prev) * t);
            }
            prev = *w;
        }
        Some(plan.route.start)
    }

    /// Stuck at arc length `s` heading along `u`: backs off. The spot to mark impassable is
    /// a pole at the formation's front UAV, as wide as the formation is there (the way was
    /// closed for all of it, not for one point); it backs off along the route until the open
    /// formation clears that pole ([`Replanner::clear_reach`]).
    fn back_off(&mut self, u: &Vector3<f64>, s: f64) {
        let (Some(plan), Some(r)) = (self.plan.as_ref(), self.replanner.as_ref()) else {
            return;
        };
        let v = &self.last_seen;
        let m = plan.formation.attachments.len().min(v.uav.len());
        let front = v.uav[..m]
            .iter()
            .map(|x| (x - v.position).dot(u))
            .fold(0.0, f64::max)
            + plan.formation.uav_radius;
        let back = r.clear_reach().max(1.0);
        let Some(to) = self.route_point(s - back) else {
            return;
        };
        tracing::info!(
            "the virtual operator is stuck at [{:.2}, {:.2}, {:.2}] (no way made for {:.0} s): \
             it backs off {back:.1} m and plans another way",
            v.position.x,
            v.position.y,
            v.position.z,
            self.stalled_for
        );
        self.stuck_spot = v.position + u * front;
        self.stuck_radius = front;
        self.back_to = to;
        self.back_time = 2.0 * back / self.p.cruise_rate + 5.0;
        self.stalled_for = 0.0;
        self.phase = OperatorPhase::BackingOff;
    }

    /// Backed off: marks the stuck spot and asks for a route from `now`.
    fn ask_for_route(&mut self, now: &Vector3<f64>) {
        let (Some(plan), Some(r)) = (self.plan.as_ref(), self.replanner.as_mut()) else {
            return;
        };
        let legs = &plan.route.legs;
        let first_goal = legs
            .get(self.waypoint)
            .or(legs.last())
            .copied()
            .unwrap_or(0);
        let c = self.stuck_spot;
        r.learn(Obstacle::Capsule {
            a: Vector3::new(c.x, c.y, c.z - STUCK_POLE_HALF_HEIGHT),
            b: Vector3::new(c.x, c.y, c.z + STUCK_POLE_HALF_HEIGHT),
            radius: self.stuck_radius.max(0.05),
        });
        r.request(*now, first_goal);
        self.phase = OperatorPhase::Replanning;
    }

    /// Replanning: takes the new route when it is there, restoring the formation first.
    fn take_route(&mut self) {
        let Some(answer) = self.replanner.as_mut().and_then(Replanner::poll) else {
            return;
        };
        match answer {
            Ok(route) => {
                self.replans += 1;
                tracing::info!(
                    "the virtual operator plans another way: {} waypoint(s) over {:.1} m",
                    route.waypoints.len(),
                    route.length()
                );
                self.install(route);
                self.aim = None;
                self.episode = None;
                if self.shrunk > 0.0 {
                    self.phase = OperatorPhase::Opening;
                    self.opened = 0.0;
                    self.pause = true;
                } else {
                    self.phase = OperatorPhase::Steering;
                }
            }
            Err(e) => {
                tracing::warn!("the virtual operator finds no other way ({e}): it stops");
                self.phase = OperatorPhase::Done;
            }
        }
    }

    /// Squeezed stretches of one sign closer together than it takes to restore the formation
    /// and squeeze it again, as one: it stays squeezed through a forest of them.
    fn merged(&self, sections: &[Section]) -> Vec<Section> {
        let mut out: Vec<Section> = Vec::with_capacity(sections.len());
        for x in sections {
            match out.last_mut() {
                Some(last)
                    if last.offset.signum() == x.offset.signum()
                        && x.from - last.to
                            < self.lead(last.offset, 0.0) + self.lead(0.0, x.offset) =>
                {
                    last.to = x.to;
                    if x.offset.abs() > last.offset.abs() {
                        last.offset = x.offset;
                    }
                }
                _ => out.push(*x),
            }
        }
        out
    }

    /// Where `now` is on the planned route and what it needs next.
    fn guide(&self, now: &Vector3<f64>) -> Option<Guide> {
        let plan = self.plan.as_ref()?;
        let w = &plan.route.waypoints;
        let k = self.waypoint.min(w.len() - 1);
        let a = if k == 0 { plan.route.start } else { w[k - 1] };
        let ab = w[k] - a;
        let t = if ab.norm_squared() > 0.0 {
            ((now - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let s = plan.leg_starts[k] + t * ab.norm();
        let next = plan
            .route
            .sections
            .iter()
            .find(|x| x.to + PAST_SECTION_M >= s)
            .copied();
        let v = &self.last_seen;
        let r = Rotation3::from_euler_angles(v.rpy.x, v.rpy.y, v.rpy.z);
        let f = &plan.formation;
        let m = f.attachments.len().min(v.uav.len());
        let seen = f.seen_offset(&v.position, r.matrix(), &v.uav[..m]);
        let bent = (0..m).any(|i| {
            let d = r.inverse() * (v.uav[i] + f.anchor_offset - v.position) - f.attachments[i];
            d.xy().norm() > 0.0
                && wrap_angle(d.y.atan2(d.x) - f.azimuths[i]).abs() > plan.bend_limit[i]
        });
        Some(Guide {
            next,
            s,
            seen,
            bent,
        })
    }

    /// Begins squeezing with `button`, for the planned stretch `x` if there is one.
    fn start_episode(&mut self, button: u32, x: Option<Section>) {
        self.squeeze = button;
        self.aim = x.map(|x| x.offset);
        self.episode = x;
    }

    /// The formation it sees is squeezed as far as the episode aims.
    /// How long (s) the squeeze button changes the formation before a cable reaches its
    /// elevation limit; unbounded without a plan (the formation not known).
    fn squeeze_time(&self) -> f64 {
        let Some(plan) = &self.plan else {
            return f64::INFINITY;
        };
        let (down, up) = plan.formation.squeeze_range();
        let room = if self.squeeze == BUTTON_OPEN {
            down
        } else {
            up
        };
        room / self.p.mapping.elevation_rate
    }

    /// The longest squeeze: `max_shrink_time`, or less where the limit comes first.
    fn shrink_cap(&self) -> f64 {
        self.p.max_shrink_time.min(self.squeeze_time())
    }

    fn aim_reached(&self, guide: Option<Guide>) -> bool {
        match (self.aim, guide) {
            (Some(a), Some(g)) if a > 0.0 => g.seen >= a - AIM_TOLERANCE,
            (Some(a), Some(g)) => g.seen <= a + AIM_TOLERANCE,
            _ => false,
        }
    }

    /// The look-ahead (m): the way covered at cruise while the buttons change the elevation
    /// from `seen` to `offset`, plus a margin.
    fn lead(&self, seen: f64, offset: f64) -> f64 {
        self.p.cruise_rate * (offset - seen).abs() / self.p.mapping.elevation_rate + LOOK_AHEAD_M
    }

    /// Lets it see the scene: `obstacles`, and the first `uavs` UAVs of what it is shown,
    /// spheres of `radius` (m). Blocked, it then presses "open" when the obstacle nearest the
    /// UAVs lies above the payload (a low ceiling: a lower formation fits) and "shrink" when it
    /// is beside the route; without a scene always "shrink".
    pub fn with_scene(mut self, obstacles: ObstacleSet, uavs: usize, radius: f64) -> Self {
        self.scene = Some(Scene {
            obstacles,
            uavs: uavs.min(self.last_seen.uav.len()),
            radius,
        });
        self
    }

    /// The button that frees the formation from what it sees nearest.
    fn squeeze_button(&self) -> u32 {
        let Some(sc) = &self.scene else {
            return BUTTON_SHRINK;
        };
        // The obstacle nearest a UAV...
        let mut nearest = (f64::INFINITY, None);
        for u in &self.last_seen.uav[..sc.uavs] {
            for k in 0..sc.obstacles.len() {
                if let Some((delta, _)) = sc.obstacles.sphere_distance(k, u, sc.radius)
                    && delta < nearest.0
                {
                    nearest = (delta, Some(k));
                }
            }
        }
        // ...seen from the payload: more than 30 deg above its horizon, it is a ceiling over
        // the route, and a lower (opened) formation passes under it. Level with the payload
        // (a wall or a column beside the route), a narrower one passes. The UAVs' own
        // direction would mislead: the avoidance raises a UAV that meets a ceiling's edge.
        let up = nearest.1.and_then(|k| {
            sc.obstacles
                .sphere_distance(k, &self.last_seen.position, 0.0)
                .map(|(_, d)| d.z)
        });
        if up.is_some_and(|z| z > 0.5) {
            BUTTON_OPEN
        } else {
            BUTTON_SHRINK
        }
    }

    /// Joins the task under way, as a person who takes the device over mid-route would: at
    /// first sight of the payload it heads for the end of the route leg (from `route_start`
    /// through the waypoints) nearest to where the payload is, instead of starting the route
    /// again. `route_start` is in the operator's coordinates (payload position, or
    /// roll-pitch-yaw in rotation mode).
    pub fn resume(&mut self, route_start: Vector3<f64>) {
        self.resume_from = Some(route_start);
    }

    /// Index of the waypoint that ends the route leg nearest to `now` (the later leg on a
    /// tie: a payload at a waypoint has finished the leg before it).
    fn nearest_leg(&self, start: &Vector3<f64>, now: &Vector3<f64>) -> usize {
        let w = &self.p.waypoints;
        let mut best = (f64::INFINITY, 0);
        for k in 0..w.len() {
            let a = if k == 0 { *start } else { w[k - 1] };
            // In rotation mode compare wrapped differences: measure from `now` unwrapped.
            let (a, b) = (now + self.diff(&a, now), now + self.diff(&w[k], now));
            let d = segment_distance(now, &a, &b);
            if d <= best.0 + 1e-9 {
                best = (d, k);
            }
        }
        best.1
    }

    pub fn params(&self) -> &OperatorParams {
        &self.p
    }

    pub fn phase(&self) -> OperatorPhase {
        self.phase
    }

    /// Index of the waypoint it heads for (== len when all are reached).
    pub fn waypoint(&self) -> usize {
        self.waypoint
    }

    /// Total time it held "shrink" / "open" (s).
    pub fn shrink_time(&self) -> f64 {
        self.total_shrink
    }
    pub fn open_time(&self) -> f64 {
        self.total_open
    }

    /// Its current estimate of the payload rate (delayed; m/s or rpy rad/s).
    pub fn seen_rate(&self) -> Vector3<f64> {
        self.seen_rate
    }

    fn coordinate(&self, s: &SeenPayload) -> Vector3<f64> {
        match self.p.mode {
            Mode::Translation => s.position,
            Mode::Rotation => s.rpy,
        }
    }

    fn diff(&self, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
        match self.p.mode {
            Mode::Translation => a - b,
            Mode::Rotation => (a - b).map(wrap_angle),
        }
    }

    /// One cycle: hand tip state, felt force (device frame) and, when there is a new one, the
    /// seen payload pose.
    pub fn step(
        &mut self,
        hand_position: &Vector3<f64>,
        hand_velocity: &Vector3<f64>,
        felt_force: &Vector3<f64>,
        seen: Option<&SeenPayload>,
    ) -> OperatorAction {
        let dt = self.p.dt;
        self.clock += dt;
        let mut resumed = false;
        if let Some(s) = seen.filter(|s| s.is_finite()) {
            self.last_seen = *s;
            self.round_trip = s.round_trip_s;
            if !self.seen_any {
                // First sight: the past looks like now.
                let c = self.coordinate(s);
                self.ring.iter_mut().for_each(|x| *x = c);
                self.seen_any = true;
                if let Some(start) = self.resume_from.take() {
                    self.waypoint = self.nearest_leg(&start, &c);
                    resumed = true;
                }
            }
        }
        let n = self.ring.len();
        self.head = (self.head + 1) % n;
        self.ring[self.head] = self.coordinate(&self.last_seen);
        let now = self.ring[(self.head + n - self.delay_steps) % n];
        let before = self.ring[(self.head + 1) % n]; // window_steps before `now`
        self.seen_rate = self.diff(&now, &before) / (self.window_steps as f64 * dt);

        // Intention and goal direction.
        let mut goal_dir = None;
        let mut desired = Vector3::zeros();
        let backing = matches!(
            self.phase,
            OperatorPhase::BackingOff | OperatorPhase::Replanning
        );
        if self.seen_any && !backing {
            while self.waypoint < self.p.waypoints.len() {
                let e = self.diff(&self.p.waypoints[self.waypoint], &now);
                let d = e.norm();
                if d < self.p.tolerance {
                    self.waypoint += 1;
                    // A leg done with the formation squeezed: restore it before the next leg.
                    if self.shrunk > 0.0 && self.phase != OperatorPhase::Opening {
                        self.phase = OperatorPhase::Opening;
                        self.opened = 0.0;
                        self.pause = true;
                    }
                    continue;
                }
                let u = e / d;
                goal_dir = Some(u);
                desired = u * self.p.cruise_rate.min(self.p.approach_gain * d);
                break;
            }
        }
        let arrived = self.waypoint >= self.p.waypoints.len();
        if self.pause && self.phase != OperatorPhase::Opening {
            self.pause = false;
        }
        if arrived || self.phase == OperatorPhase::Done || self.pause || backing {
            desired = Vector3::zeros();
            goal_dir = None;
        }

        // Blocked: pushing, and the payload is not following (and, if asked, it feels it).
        let commanded = self.p.mapping.rate(self.p.mode, hand_position);
        let mut pushing = false;
        let mut following = false;
        if let Some(u) = goal_dir {
            let cmd = commanded.dot(&u);
            pushing = cmd >= self.p.push_fraction * self.p.cruise_rate;
            following = self.seen_rate.dot(&u) >= self.p.follow_fraction * cmd;
            let felt_ok = self.p.resistance.is_none_or(|r| {
                let push_world = self.p.mapping.axes * felt_force;
                -push_world.dot(&u) >= r
            });
            // A new push cannot show before the link's round trip: within it, not
            // following is no block (a person at a station reads the latency off it).
            if !pushing {
                self.push_since = None;
            } else if self.push_since.is_none() {
                self.push_since = Some(self.clock);
            }
            let waiting = self
                .push_since
                .is_some_and(|t0| self.clock - t0 < self.round_trip);
            if pushing && !following && felt_ok && !waiting {
                self.blocked_for += dt;
            } else {
                self.blocked_for = 0.0;
            }
        } else {
            self.push_since = None;
            self.blocked_for = 0.0;
        }
        if self.blocked_for > 0.0 {
            self.unblocked_for = 0.0;
        } else {
            self.unblocked_for += dt;
        }
        let blocked = self.blocked_for >= self.p.block_time;

        // Nothing seen yet (a state still on its way over a link): nothing to judge by.
        let guide = self.guide(&now).filter(|_| self.seen_any);
        let bent = guide.is_some_and(|g| g.bent);
        // Way made along the route: none for `stuck_time` while it tries is stuck.
        if let (Some(g), Some(_)) = (guide, self.replanner.as_ref()) {
            let trying = goal_dir.is_some()
                && matches!(
                    self.phase,
                    OperatorPhase::Steering | OperatorPhase::Shrinking | OperatorPhase::Opening
                );
            if !trying || g.s >= self.progress_mark + STUCK_PROGRESS_M {
                self.progress_mark = g.s;
                self.stalled_for = 0.0;
            } else {
                self.stalled_for += dt;
            }
            if self.stalled_for >= self.p.stuck_time
                && self.replans < MAX_REPLANS
                && let Some(u) = goal_dir
            {
                self.back_off(&u, g.s);
            }
        }
        let mut hold = false;
        let mut buttons = 0;
        match self.phase {
            OperatorPhase::Steering => {
                // A stretch ahead that needs the formation lower: open it before getting there.
                let lower_ahead = guide.and_then(|g| {
                    let x = g.next?;
                    (x.offset < 0.0
                        && self.shrunk == 0.0
                        && g.seen > x.offset + AIM_TOLERANCE
                        && g.s >= x.from - self.lead(g.seen, x.offset))
                    .then_some(x)
                });
                if arrived {
                    self.phase = if self.shrunk > 0.0 {
                        OperatorPhase::Opening
                    } else {
                        OperatorPhase::Done
                    };
                } else if let Some(x) = lower_ahead {
                    tracing::info!(
                        "the virtual operator sees the way ahead lower: it presses open \
                         ({:.0} deg)",
                        x.offset.to_degrees()
                    );
                    self.start_episode(BUTTON_OPEN, Some(x));
                    self.phase = OperatorPhase::Shrinking;
                } else if (blocked || bent)
                    && (self.shrunk == 0.0 || self.shrunk < self.shrink_cap())
                {
                    if self.shrunk == 0.0 {
                        // A new episode: squeeze the way that frees it from what blocks; the
                        // plan says how far, for the stretch it is on or about to enter.
                        let planned = guide.and_then(|g| {
                            g.next
                                .filter(|x| x.from <= g.s + self.lead(g.seen, x.offset))
                        });
                        let button = match planned {
                            Some(x) if x.offset < 0.0 => BUTTON_OPEN,
                            Some(_) => BUTTON_SHRINK,
                            None => self.squeeze_button(),
                        };
                        self.start_episode(button, planned);
                        tracing::info!(
                            "the virtual operator {}: it presses {}",
                            if blocked {
                                "is blocked"
                            } else {
                                "sees a cable dragged"
                            },
                            if self.squeeze == BUTTON_OPEN {
                                "open"
                            } else {
                                "shrink"
                            }
                        );
                    } else if self.aim_reached(guide) {
                        // Squeezed as planned and blocked still: on until it moves.
                        self.aim = None;
                    }
                    self.phase = OperatorPhase::Shrinking;
                } else if self.shrunk > 0.0 {
                    let past = match (self.episode, guide) {
                        (Some(x), Some(g)) => g.s > x.to + PAST_SECTION_M,
                        _ => {
                            self.diff(&now, &self.free_at).norm() >= self.p.moved_on
                                || self.unblocked_for >= self.p.clear_time
                        }
                    };
                    if past {
                        self.phase = OperatorPhase::Opening;
                    }
                }
            }
            OperatorPhase::Shrinking => {
                let squeezed = match self.aim {
                    Some(_) => self.aim_reached(guide),
                    None => pushing && following && self.shrunk >= self.p.min_shrink_time,
                };
                if squeezed || self.shrunk >= self.shrink_cap() || arrived {
                    self.phase = OperatorPhase::Steering;
                    self.free_at = now;
                    self.unblocked_for = 0.0;
                } else if let (Some(a), Some(g), Some(x)) = (self.aim, guide, self.episode)
                    && a < 0.0
                    && g.s >= x.from - PAST_SECTION_M
                    && g.s < x.to
                {
                    // Not yet low enough at the stretch's edge: it waits while it opens.
                    hold = true;
                }
            }
            OperatorPhase::Opening => {
                if self.opened >= self.shrunk {
                    self.shrunk = 0.0;
                    self.opened = 0.0;
                    self.aim = None;
                    self.episode = None;
                    self.phase = if arrived {
                        OperatorPhase::Done
                    } else {
                        OperatorPhase::Steering
                    };
                } else if blocked || bent {
                    // Blocked again while opening: give back what it opened, shrink again.
                    self.shrunk -= self.opened;
                    self.opened = 0.0;
                    self.phase = OperatorPhase::Shrinking;
                }
            }
            OperatorPhase::BackingOff => {
                self.back_time -= dt;
                if (self.back_to - now).norm() < self.p.tolerance || self.back_time <= 0.0 {
                    self.ask_for_route(&now);
                }
            }
            OperatorPhase::Replanning => self.take_route(),
            OperatorPhase::Done => {}
        }
        if hold {
            desired = Vector3::zeros();
        }
        if self.phase == OperatorPhase::BackingOff {
            let e = self.back_to - now;
            let d = e.norm();
            if d > 0.0 {
                desired = e * (self.p.cruise_rate.min(self.p.approach_gain * d) / d);
            }
        }
        match self.phase {
            OperatorPhase::Shrinking => {
                buttons = self.squeeze;
                // Held at the limit, the button changes nothing and is not counted: opening
                // for the time counted restores the formation.
                self.shrunk = (self.shrunk + dt).min(self.squeeze_time());
                self.total_shrink += dt;
            }
            OperatorPhase::Opening => {
                // Restore: the other button.
                buttons = if self.squeeze == BUTTON_OPEN {
                    BUTTON_SHRINK
                } else {
                    BUTTON_OPEN
                };
                self.opened += dt;
                self.total_open += dt;
            }
            _ => {}
        }

        // Hand: band-limited set-point, PD spring on the tip.
        let target = self
            .p
            .mapping
            .position_for_rate(self.p.mode, &desired)
            .zip_map(&self.p.reach, |q, r| q.clamp(-r, r));
        if resumed {
            // Still holding the device: the set-point is where the push had it.
            self.set = target;
            self.set_dot = Vector3::zeros();
        }
        let w = TAU * self.p.bandwidth_hz;
        let set_ddot = (target - self.set) * (w * w) - self.set_dot * (2.0 * w);
        self.set_dot += set_ddot * dt;
        self.set += self.set_dot * dt;
        let hand_force = (self.set - hand_position) * self.p.hand_stiffness
            + (self.set_dot - hand_velocity) * self.p.hand_damping;
        OperatorAction {
            // The tip is put at the set-point this step: no spring force to it yet.
            hand_force: if resumed {
                Vector3::zeros()
            } else {
                hand_force
            },
            buttons,
            tip_held_at: resumed.then_some(self.set),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A person squeezes the way that frees the formation: "open" (lower) under a ceiling,
    /// "shrink" (narrower) between walls.
    #[test]
    fn it_opens_under_a_ceiling_and_shrinks_between_walls() {
        use acts_generator::obstacles::Obstacle;
        let op = || VirtualOperator::new(OperatorParams::translation(vec![Vector3::x() * 10.0]));
        let ring = |r: f64, z: f64| -> [Vector3<f64>; acts_shm_types::MAX_UAVS] {
            std::array::from_fn(|i| {
                let a = i as f64 * std::f64::consts::TAU / 8.0;
                Vector3::new(r * a.cos(), r * a.sin(), z)
            })
        };
        let slab = |center: [f64; 3], half: [f64; 3]| Obstacle::Cuboid {
            center: center.into(),
            half_extents: half.into(),
            yaw: 0.0,
        };
        let look = |obstacles: &[Obstacle]| {
            let mut o = op()
                .unwrap()
                .with_scene(ObstacleSet::new(obstacles).unwrap(), 8, 0.25);
            o.last_seen.uav = ring(1.8, 5.4);
            o.last_seen.position = Vector3::new(0.0, 0.0, 4.0);
            o.squeeze_button()
        };
        // A ceiling ahead, its underside 0.2 m above the UAVs (its edge is nearest).
        assert_eq!(look(&[slab([3.3, 0.0, 6.6], [1.5, 6.0, 1.0])]), BUTTON_OPEN);
        // Right overhead.
        assert_eq!(look(&[slab([0.0, 0.0, 6.6], [1.5, 6.0, 1.0])]), BUTTON_OPEN);
        // Walls at the sides, floor to 8 m.
        assert_eq!(
            look(&[slab([0.0, 3.0, 4.0], [6.0, 0.5, 4.0])]),
            BUTTON_SHRINK
        );
        // Without a scene: shrink, as before.
        assert_eq!(op().unwrap().squeeze_button(), BUTTON_SHRINK);
    }

    /// A world for the planned-route tests: the payload moves at the rate the tip commands
    /// unless `blocked(x, delta)`, the buttons move every elevation at 0.1 rad/s, and the UAVs
    /// are seen where the formation puts them (cable `bent` turned by 30 deg). Returns the
    /// payload x and the squeeze at each cycle, and the buttons.
    fn fly(
        op: &mut VirtualOperator,
        f: &FormationModel,
        steps: usize,
        blocked: impl Fn(f64, f64) -> bool,
        bent: impl Fn(f64) -> bool,
    ) -> Vec<(f64, f64, u32)> {
        fly_path(op, f, steps, |p, d| blocked(p.x, d), bent)
            .into_iter()
            .map(|(p, d, b)| (p.x, d, b))
            .collect()
    }

    /// As [`fly`] with the position logged: a step into a blocked place
    /// (`blocked(position, squeeze)`) is not taken.
    fn fly_path(
        op: &mut VirtualOperator,
        f: &FormationModel,
        steps: usize,
        blocked: impl Fn(&Vector3<f64>, f64) -> bool,
        bent: impl Fn(f64) -> bool,
    ) -> Vec<(Vector3<f64>, f64, u32)> {
        let (mut p, mut delta) = (Vector3::new(0.0, 0.0, 4.0), 0.0);
        let mut out = Vec::with_capacity(steps);
        let mut tip = Vector3::zeros();
        for _ in 0..steps {
            let mut seen = SeenPayload {
                position: p,
                ..Default::default()
            };
            for i in 0..8 {
                let mut fi = f.clone();
                if i == 0 && bent(p.x) {
                    fi.azimuths[0] += 30f64.to_radians();
                }
                seen.uav[i] = p + fi.anchor(i, delta) - f.anchor_offset;
            }
            let a = op.step(&tip, &Vector3::zeros(), &Vector3::zeros(), Some(&seen));
            tip = op.set; // the hand holds the tip at its set-point
            let v = op.p.mapping.rate(Mode::Translation, &tip);
            if !blocked(&(p + v * 1e-3), delta) {
                p += v * 1e-3;
            }
            // The generator offsets every elevation alike, within the common range.
            let (down, up) = f.squeeze_range();
            delta = (delta
                + match a.buttons {
                    BUTTON_SHRINK => 0.1e-3,
                    BUTTON_OPEN => -0.1e-3,
                    _ => 0.0,
                })
            .clamp(-down, up);
            out.push((p, delta, a.buttons));
        }
        out
    }

    fn planned(section: Section) -> (VirtualOperator, FormationModel) {
        let f = crate::route::test_formation();
        let goal = Vector3::new(12.0, 0.0, 4.0);
        let route = Route {
            start: Vector3::new(0.0, 0.0, 4.0),
            waypoints: vec![goal],
            legs: vec![0],
            sections: vec![section],
        };
        let op = VirtualOperator::new(OperatorParams::translation(vec![goal]))
            .unwrap()
            .with_route(route, f.clone());
        (op, f)
    }

    /// A closed door on its planned route (the map does not show it): pushing and squeezing
    /// get it nowhere, so after `stuck_time` it backs off, plans another way through the
    /// other doorway (y = 6..12 m), restores the formation and reaches the goal.
    #[test]
    fn stuck_at_a_closed_door_it_backs_off_and_takes_the_other_doorway() {
        use crate::replan::Replanner;
        use crate::route::{RouteParams, plan};
        let wall = |y: f64, h: f64| Obstacle::Cuboid {
            center: Vector3::new(5.5, y, 4.0),
            half_extents: Vector3::new(0.5, h, 4.0),
            yaw: 0.0,
        };
        // The map: the wall beside and beyond the doorways, the door at |y| < 3 m missing.
        let map = vec![wall(4.5, 1.5), wall(18.0, 6.0), wall(-13.5, 10.5)];
        let f = crate::route::test_formation();
        let (start, goal) = (Vector3::new(0.0, 0.0, 4.0), Vector3::new(12.0, 0.0, 4.0));
        let params = RouteParams::default();
        let route = plan(
            &start,
            &[goal],
            &ObstacleSet::new(&map).unwrap(),
            &f,
            &params,
        )
        .unwrap();
        assert_eq!(route.waypoints, vec![goal]);
        let replanner = Replanner::new(map, vec![goal], f.clone(), params, false).unwrap();
        let mut op = VirtualOperator::new(OperatorParams::translation(vec![goal]))
            .unwrap()
            .with_route(route, f.clone())
            .with_replanner(replanner);
        // The door stops the formation 2 m before it, squeezed or not.
        let door = |p: &Vector3<f64>, _: f64| (3.5..7.5).contains(&p.x) && p.y.abs() < 3.0 + 1.0;
        let log = fly_path(&mut op, &f, 140_000, door, |_| false);
        // Until it turns off the straight line.
        let straight = log.iter().position(|r| r.0.y.abs() > 0.1).unwrap();
        let stopped = log[..straight].iter().map(|r| r.0.x).fold(0.0, f64::max);
        assert!(op.replans() == 1, "{} routes planned again", op.replans());
        let widest = log.iter().map(|r| r.0.y).fold(0.0, f64::max);
        assert!(
            widest > 6.0 && widest < 12.0,
            "passed the wall at y = {widest} m"
        );
        // It backed off from where it was stopped before it went round.
        let stuck_at = log.iter().position(|r| r.0.x >= stopped - 1e-6).unwrap();
        let back = log[stuck_at..straight]
            .iter()
            .map(|r| r.0.x)
            .fold(f64::INFINITY, f64::min);
        assert!(stopped - back > 1.5, "backed off {} m", stopped - back);
        assert!(
            (log.last().unwrap().0 - goal).norm() < 0.3,
            "{:?}",
            log.last()
        );
        assert_eq!(op.phase(), OperatorPhase::Done);
        assert!((op.open_time() - op.shrink_time()).abs() <= 2e-3);
    }

    /// Before it has seen the payload (its first state still on its way over a slow link)
    /// it neither squeezes nor counts itself stuck: the UAVs it would judge are not there.
    #[test]
    fn before_the_first_sight_it_does_nothing() {
        let (mut op, _) = planned(Section {
            from: 3.0,
            to: 9.0,
            offset: 28f64.to_radians(),
        });
        for _ in 0..2_000 {
            let a = op.step(
                &Vector3::zeros(),
                &Vector3::zeros(),
                &Vector3::zeros(),
                None,
            );
            assert_eq!(a.buttons, 0);
            assert_eq!(a.hand_force, Vector3::zeros());
        }
        assert_eq!(op.phase(), OperatorPhase::Steering);
        assert_eq!(op.shrink_time(), 0.0);
    }

    /// Never stuck without a replanner, and no replanning while the way is made.
    #[test]
    fn without_a_replanner_a_stuck_operator_keeps_pushing() {
        let goal = Vector3::new(12.0, 0.0, 4.0);
        let f = crate::route::test_formation();
        let route = Route {
            start: Vector3::new(0.0, 0.0, 4.0),
            waypoints: vec![goal],
            legs: vec![0],
            sections: Vec::new(),
        };
        let mut op = VirtualOperator::new(OperatorParams::translation(vec![goal]))
            .unwrap()
            .with_route(route, f.clone());
        let log = fly_path(&mut op, &f, 40_000, |p, _| p.x > 3.5, |_| false);
        assert!(log.iter().all(|r| r.0.x >= 0.0 && r.0.x <= 3.5 + 1e-9));
        assert!(log[20_000..].iter().all(|r| r.0.x > 3.4));
        assert_ne!(op.phase(), OperatorPhase::BackingOff);
    }

    /// Under a ceiling planned at 3-9 m that needs the formation 13 deg lower: it opens before
    /// it gets there (waiting at the edge if it must), flies under it opened, restores the
    /// formation once past and reaches the goal.
    #[test]
    fn it_opens_ahead_of_a_planned_low_stretch_and_restores_after() {
        let need = -13f64.to_radians();
        let (mut op, f) = planned(Section {
            from: 3.0,
            to: 9.0,
            offset: need,
        });
        let log = fly(&mut op, &f, 60_000, |_, _| false, |_| false);
        let first_open = log.iter().find(|r| r.2 == BUTTON_OPEN).unwrap();
        assert!(first_open.0 < 3.0, "opened at x = {}", first_open.0);
        for &(x, d, _) in &log {
            if (3.0..9.0).contains(&x) {
                assert!(d <= need + AIM_TOLERANCE + 1e-3, "{d} rad at x = {x}");
            }
        }
        let restore = log.iter().find(|r| r.2 == BUTTON_SHRINK).unwrap();
        assert!(
            restore.0 > 9.0 + PAST_SECTION_M,
            "restored at x = {}",
            restore.0
        );
        let (x, d, _) = *log.last().unwrap();
        assert!(x > 11.75 && d.abs() < 2e-3, "ended at x = {x}, {d} rad");
        assert_eq!(op.phase(), OperatorPhase::Done);
    }

    /// Blocked at a gap planned at 3-9 m that needs 28 deg of shrink: it squeezes as far as
    /// that, not only until the payload budges (here at 20 deg), and restores past the gap.
    #[test]
    fn blocked_it_squeezes_as_far_as_the_plan_needs() {
        let need = 28f64.to_radians();
        let (mut op, f) = planned(Section {
            from: 3.0,
            to: 9.0,
            offset: need,
        });
        let budge = 20f64.to_radians();
        let log = fly(
            &mut op,
            &f,
            80_000,
            |x, d| (2.5..9.0).contains(&x) && d < budge,
            |_| false,
        );
        let peak = log.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(
            (need - AIM_TOLERANCE - 1e-3..need + 1e-3).contains(&peak),
            "squeezed to {} deg",
            peak.to_degrees()
        );
        let restore = log.iter().find(|r| r.2 == BUTTON_OPEN).unwrap();
        assert!(
            restore.0 > 9.0 + PAST_SECTION_M,
            "restored at x = {}",
            restore.0
        );
        assert!((op.open_time() - op.shrink_time()).abs() <= 2e-3);
        assert!(log.last().unwrap().0 > 11.75);
    }

    /// Not blocked, but a cable seen dragged 30 deg out of its place (more than half-way to
    /// its neighbour, 22.5 deg): it squeezes as the stretch ahead needs.
    /// Blocked past its planned +20 deg, it squeezes on to the formation's limit (+28 deg:
    /// the 42 deg cables at 70), where the button changes nothing more; past the stretch it
    /// opens by as much as the squeeze changed the formation. Counting the time it held the
    /// button (up to `max_shrink_time`, 8 s) it opened 80 deg for 28 and left the formation
    /// at the lower limit.
    #[test]
    fn held_at_the_limit_a_squeeze_is_undone_exactly() {
        let (mut op, f) = planned(Section {
            from: 2.0,
            to: 4.0,
            offset: 20f64.to_radians(),
        });
        let (_, up) = f.squeeze_range();
        assert!((up - 28f64.to_radians()).abs() < 1e-12);
        let log = fly(
            &mut op,
            &f,
            60_000,
            |x, d| (1.8..3.0).contains(&x) && d < 27f64.to_radians(),
            |_| false,
        );
        let top = log.iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(
            (top - up).abs() < 1e-9,
            "squeezed to {} deg",
            top.to_degrees()
        );
        // At the limit it lets go of the button, and gets through.
        let held = log
            .iter()
            .filter(|r| r.1 >= up && r.2 == BUTTON_SHRINK)
            .count();
        assert!(held < 10, "{held} ms at the limit");
        let (x, d, _) = *log.last().unwrap();
        assert!(x > 11.0, "at x = {x}");
        assert!(
            d.abs() < 0.2f64.to_radians(),
            "left at {} deg",
            d.to_degrees()
        );
    }

    #[test]
    fn a_cable_seen_dragged_makes_it_squeeze() {
        let (mut op, f) = planned(Section {
            from: 3.0,
            to: 9.0,
            offset: 20f64.to_radians(),
        });
        let log = fly(
            &mut op,
            &f,
            30_000,
            |_, _| false,
            |x| (2.0..3.0).contains(&x),
        );
        let first = log.iter().find(|r| r.2 == BUTTON_SHRINK).unwrap();
        assert!((2.0..2.5).contains(&first.0), "shrank at x = {}", first.0);
        // Without the bend it does not squeeze where nothing blocks it.
        let (mut op, f) = planned(Section {
            from: 3.0,
            to: 9.0,
            offset: 20f64.to_radians(),
        });
        let log = fly(&mut op, &f, 30_000, |_, _| false, |_| false);
        assert!(log.iter().all(|r| r.2 == 0));
    }

    /// A device tip held perfectly by the hand set-point (for the decision logic only).
    fn run_static(
        op: &mut VirtualOperator,
        q: Vector3<f64>,
        seen: &SeenPayload,
        steps: usize,
    ) -> OperatorAction {
        let mut a = None;
        for _ in 0..steps {
            a = Some(op.step(&q, &Vector3::zeros(), &Vector3::zeros(), Some(seen)));
        }
        a.unwrap()
    }

    #[test]
    fn hand_pulls_the_tip_toward_the_goal_with_2hz_bandwidth() {
        let mut op = VirtualOperator::new(OperatorParams::translation(vec![Vector3::new(
            10.0, 0.0, 0.0,
        )]))
        .unwrap();
        let seen = SeenPayload::default();
        // A critically damped 2nd-order filter at w = 4 pi rad/s reaches 1 - (1 + w t) e^{-w t}
        // of its target: after 0.5 s, 1 - 7.28 e^{-6.28} = 98.64%, moving at
        // w^2 t e^{-w t} = 0.147 /s of the target.
        let a = run_static(&mut op, Vector3::zeros(), &seen, 500);
        // Target tip x: 0.4 / 10 + 0.003 = 0.043 m; on a tip held at 0 the hand pushes
        // 300 N/m * 0.9864 * 0.043 m + 10 N s/m * 0.147 * 0.043 m/s = 12.79 N.
        assert!((a.hand_force.x - 12.79).abs() < 0.1, "{}", a.hand_force);
        assert!(a.hand_force.y.abs() < 1e-9 && a.hand_force.z.abs() < 1e-9);
        assert_eq!(a.buttons, 0);
        // A person that has not seen the payload yet keeps the hand at rest.
        let mut blind = VirtualOperator::new(OperatorParams::translation(vec![Vector3::new(
            10.0, 0.0, 0.0,
        )]))
        .unwrap();
        let a = blind.step(
            &Vector3::zeros(),
            &Vector3::zeros(),
            &Vector3::zeros(),
            None,
        );
        assert_eq!(a.hand_force, Vector3::zeros());
    }

    #[test]
    fn reaction_delay_line_sees_the_past() {
        let p = OperatorParams::translation(vec![Vector3::new(100.0, 0.0, 0.0)]);
        let mut op = VirtualOperator::new(p).unwrap();
        // The payload moves at 1 m/s along x from t = 0.
        let mut t: f64 = 0.0;
        for _ in 0..1000 {
            let s = SeenPayload {
                position: Vector3::new(t, 0.0, 0.0),
                ..Default::default()
            };
            op.step(
                &Vector3::zeros(),
                &Vector3::zeros(),
                &Vector3::zeros(),
                Some(&s),
            );
            t += 1e-3;
        }
        // After 1 s it reports 1 m/s (the delayed window is fully in the motion).
        assert!((op.seen_rate().x - 1.0).abs() < 1e-9);
        // A fresh operator sees the motion only 0.25 s after it starts.
        let mut op = VirtualOperator::new(OperatorParams::translation(vec![Vector3::new(
            100.0, 0.0, 0.0,
        )]))
        .unwrap();
        for k in 0..240 {
            let s = SeenPayload {
                position: Vector3::new(k as f64 * 1e-3, 0.0, 0.0),
                ..Default::default()
            };
            op.step(
                &Vector3::zeros(),
                &Vector3::zeros(),
                &Vector3::zeros(),
                Some(&s),
            );
        }
        assert_eq!(op.seen_rate().x, 0.0);
    }

    /// Behind a slow link the payload answers a push only a round trip later: the operator,
    /// shown the round trip, does not take that wait for a block, while a payload that stops
    /// under a push it answered is blocked after block_time, as on a fast link.
    #[test]
    fn it_does_not_take_the_round_trip_for_a_block() {
        let p = OperatorParams::translation(vec![Vector3::new(100.0, 0.0, 0.0)]);
        let block = p.block_time;
        let push = Vector3::new(0.043, 0.0, 0.0); // commands 0.4 m/s along +x
        // The payload answers 1.2 s after the push starts (1 s round trip, the shaping),
        // then moves at 0.4 m/s; then it stops while still pushed.
        let run = |round_trip_s: f64| {
            let mut op = VirtualOperator::new(p.clone()).unwrap();
            let (mut x, mut shrank_at) = (0.0, None);
            for k in 0..8000 {
                if (1200..5000).contains(&k) {
                    x += 0.4e-3;
                }
                let s = SeenPayload {
                    position: Vector3::new(x, 0.0, 0.0),
                    round_trip_s,
                    ..Default::default()
                };
                let a = op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&s));
                if a.buttons == BUTTON_SHRINK {
                    shrank_at.get_or_insert(k);
                }
            }
            shrank_at
        };
        // Not shown the round trip, it takes the wait for a block after block_time.
        let k = run(0.0).expect("shrank");
        assert!(k < 1200, "shrank at {k} ms, before the payload answered");
        assert!(block < 1.2);
        // Shown it, the first squeeze is for the real stop at 5 s (block_time after it, and
        // its eyes' 0.25 s).
        let k = run(1.0).expect("shrank");
        assert!((6000..6600).contains(&k), "shrank at {k} ms");
    }

    #[test]
    fn shrinks_when_blocked_and_opens_as_long_after_moving_on() {
        let mut p = OperatorParams::translation(vec![Vector3::new(100.0, 0.0, 0.0)]);
        p.moved_on = 2.0;
        let mut op = VirtualOperator::new(p).unwrap();
        let push = Vector3::new(0.043, 0.0, 0.0); // commands 0.4 m/s along +x
        let still = SeenPayload::default();
        // Blocked: the payload does not move while it pushes.
        run_static(&mut op, push, &still, 999);
        assert_eq!(op.phase(), OperatorPhase::Steering);
        let a = run_static(&mut op, push, &still, 2);
        assert_eq!(op.phase(), OperatorPhase::Shrinking);
        assert_eq!(a.buttons, BUTTON_SHRINK);
        // 3 s of shrinking, then the payload moves at 0.4 m/s; it sees that only after its
        // reaction time plus part of its rate window, and keeps shrinking meanwhile.
        run_static(&mut op, push, &still, 3000);
        let mut x = 0.0;
        let mut release_t = None;
        let mut open_x = None;
        for k in 0..20_000 {
            x += 0.4e-3;
            let s = SeenPayload {
                position: Vector3::new(x, 0.0, 0.0),
                ..Default::default()
            };
            let a = op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&s));
            if release_t.is_none() && a.buttons != BUTTON_SHRINK {
                release_t = Some(k as f64 * 1e-3);
            }
            if open_x.is_none() && a.buttons == BUTTON_OPEN {
                open_x = Some(x);
            }
            if op.phase() == OperatorPhase::Steering && op.open_time() > 0.0 {
                break;
            }
        }
        let release = release_t.unwrap();
        // Seen rate >= 0.3 * 0.4 m/s needs 0.024 m of motion inside the delayed 0.2 s window,
        // i.e. 0.25 s delay + 0.06 s: released 0.31 s after the payload moved.
        assert!(
            (0.30..0.32).contains(&release),
            "released after {release} s"
        );
        // Shrank 1 ms + 3 s + 0.309 s; opened as long (to one cycle).
        assert!(
            (3.3..3.32).contains(&op.shrink_time()),
            "{}",
            op.shrink_time()
        );
        assert!((op.open_time() - op.shrink_time()).abs() <= 1.5e-3);
        // It opened once the seen payload was 2 m past where it got free (0.024 m), seen
        // 0.25 s late: at x = 2.024 + 0.1 m.
        let open_x = open_x.unwrap();
        assert!((open_x - 2.124).abs() < 2e-3, "opened at {open_x}");
    }

    #[test]
    fn a_slow_start_is_not_a_block_and_the_goal_ends_the_task() {
        let goal = Vector3::new(2.0, 0.0, 0.0);
        let mut op = VirtualOperator::new(OperatorParams::translation(vec![goal])).unwrap();
        // The payload follows the command with a 0.5 s lag (the shaping filters' virtual
        // inertia): never blocked, no button.
        let (mut x, mut v) = (0.0, 0.0);
        let mut q = Vector3::zeros();
        for _ in 0..20_000 {
            let s = SeenPayload {
                position: Vector3::new(x, 0.0, 0.0),
                ..Default::default()
            };
            let a = op.step(&q, &Vector3::zeros(), &Vector3::zeros(), Some(&s));
            assert_eq!(a.buttons, 0);
            // Tip follows the hand's set-point (stiff grip, massless tip).
            q += a.hand_force / 300.0;
            let cmd = op.params().mapping.rate(Mode::Translation, &q).x;
            v += (cmd - v) * 1e-3 / 0.5;
            x += v * 1e-3;
        }
        assert_eq!(op.phase(), OperatorPhase::Done);
        assert!((x - goal.x).abs() < 0.3, "stopped at {x}");
        assert_eq!(op.shrink_time(), 0.0);
    }

    #[test]
    fn rotation_mode_uses_wrapped_angles() {
        let mut op =
            VirtualOperator::new(OperatorParams::rotation(vec![Vector3::new(0.0, 0.0, 3.0)]))
                .unwrap();
        // Seen yaw -3.0 rad: the short way to +3.0 is through pi, i.e. negative yaw rate.
        let s = SeenPayload {
            rpy: Vector3::new(0.0, 0.0, -3.0),
            ..Default::default()
        };
        let a = run_static(&mut op, Vector3::zeros(), &s, 500);
        assert!(a.hand_force.z < -1.0, "{}", a.hand_force);
        assert!(a.hand_force.x.abs() < 1e-9);
    }

    #[test]
    fn bad_params_name_the_field() {
        let p = OperatorParams {
            block_time: 0.1,
            ..Default::default()
        };
        assert_eq!(
            VirtualOperator::new(p).unwrap_err().field,
            "operator.block_time"
        );
        let mut p = OperatorParams::default();
        p.waypoints.push(Vector3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(
            VirtualOperator::new(p).unwrap_err().field,
            "operator.waypoints"
        );
    }
}

#[cfg(test)]
mod rotation_tests {
    use super::*;

    #[test]
    fn rotation_blocked_yaw_makes_it_shrink_for_at_least_min_shrink_time() {
        let mut p = OperatorParams::rotation(vec![Vector3::new(0.0, 0.0, 44f64.to_radians())]);
        p.min_shrink_time = 2.0;
        let mut op = VirtualOperator::new(p.clone()).unwrap();
        // The tip that commands the cruise yaw rate; the payload stuck at 17 deg of yaw.
        let push = p
            .mapping
            .position_for_rate(Mode::Rotation, &Vector3::new(0.0, 0.0, p.cruise_rate));
        let stuck = SeenPayload {
            rpy: Vector3::new(0.0, 0.0, 17f64.to_radians()),
            ..Default::default()
        };
        let mut shrink_at = None;
        for k in 0..1500 {
            let a = op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&stuck));
            if a.buttons == BUTTON_SHRINK {
                shrink_at.get_or_insert(k);
            }
        }
        // Blocked for block_time (1 s) after the first sight.
        let k = shrink_at.expect("never shrank");
        assert!((995..1010).contains(&k), "shrank at step {k}");
        // Free after 0.5 s of squeezing (the payload turns at the commanded rate, which it sees
        // ~0.31 s later), yet it keeps squeezing to 2 s.
        let mut yaw = 17f64.to_radians();
        let mut released = None;
        for k in 0..5000 {
            yaw += p.cruise_rate * 1e-3;
            let s = SeenPayload {
                rpy: Vector3::new(0.0, 0.0, yaw),
                ..Default::default()
            };
            let a = op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&s));
            if a.buttons != BUTTON_SHRINK {
                released.get_or_insert(k);
            }
        }
        assert!(
            (op.shrink_time() - 2.0).abs() < 2e-3,
            "shrank {} s",
            op.shrink_time()
        );
        assert!(released.is_some());
    }

    #[test]
    fn a_resumed_operator_heads_for_the_end_of_the_leg_it_finds_the_payload_on() {
        // Route (0,0,4) -> (-6,0,4) -> (-15,5,1), as in the translation scenario.
        let wps = vec![Vector3::new(-6.0, 0.0, 4.0), Vector3::new(-15.0, 5.0, 1.0)];
        let start = Vector3::new(0.0, 0.0, 4.0);
        let seen = |p: Vector3<f64>| SeenPayload {
            position: p,
            ..Default::default()
        };
        let z = Vector3::zeros();
        // Mid first leg: it keeps heading for the first waypoint.
        let mut op = VirtualOperator::new(OperatorParams::translation(wps.clone())).unwrap();
        op.resume(start);
        op.step(&z, &z, &z, Some(&seen(Vector3::new(-3.0, 0.1, 4.0))));
        assert_eq!(op.waypoint(), 0);
        // On the second leg: it does not fly back to the first waypoint.
        let mut op = VirtualOperator::new(OperatorParams::translation(wps.clone())).unwrap();
        op.resume(start);
        op.step(&z, &z, &z, Some(&seen(Vector3::new(-9.0, 1.8, 3.0))));
        assert_eq!(op.waypoint(), 1);
        // Not resumed: the route starts again from its first waypoint.
        let mut op = VirtualOperator::new(OperatorParams::translation(wps.clone())).unwrap();
        let a = op.step(&z, &z, &z, Some(&seen(Vector3::new(-9.0, 1.8, 3.0))));
        assert_eq!(op.waypoint(), 0);
        assert_eq!(a.tip_held_at, None);
        // Resumed mid-leg, the hand still holds the tip where its cruise push had it (the
        // target for the cruise rate toward the waypoint), and only once.
        let mut op = VirtualOperator::new(OperatorParams::translation(wps)).unwrap();
        op.resume(start);
        let at = Vector3::new(-3.0, 0.0, 4.0);
        let a = op.step(&z, &z, &z, Some(&seen(at)));
        let p = op.params();
        let cruise = Vector3::new(-p.cruise_rate, 0.0, 0.0);
        let want = p.mapping.position_for_rate(p.mode, &cruise);
        let tip = a.tip_held_at.expect("the tip is held on resume");
        assert!((tip - want).norm() < 1e-12, "tip {tip:?}, want {want:?}");
        assert_eq!(a.hand_force, z);
        assert_eq!(op.step(&tip, &z, &z, Some(&seen(at))).tip_held_at, None);
    }

    #[test]
    fn at_an_intermediate_waypoint_it_opens_before_the_next_leg() {
        let w1 = Vector3::new(0.0, 0.0, 0.3);
        let w2 = Vector3::new(0.2, 0.2, 0.3);
        let p = OperatorParams::rotation(vec![w1, w2]);
        let mut op = VirtualOperator::new(p.clone()).unwrap();
        let push = p
            .mapping
            .position_for_rate(Mode::Rotation, &Vector3::new(0.0, 0.0, p.cruise_rate));
        let at = |yaw: f64| SeenPayload {
            rpy: Vector3::new(0.0, 0.0, yaw),
            ..Default::default()
        };
        // Blocked at yaw 0 for 1.5 s: it shrinks.
        for _ in 0..1500 {
            op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&at(0.0)));
        }
        assert_eq!(op.phase(), OperatorPhase::Shrinking);
        // Then the payload sits at the first waypoint: it opens, holding still.
        let mut a = None;
        for _ in 0..400 {
            a = Some(op.step(&push, &Vector3::zeros(), &Vector3::zeros(), Some(&at(0.3))));
        }
        assert_eq!(a.unwrap().buttons, BUTTON_OPEN);
        assert_eq!(op.waypoint(), 1);
        assert_eq!(op.phase(), OperatorPhase::Opening);
        // Its hand goes back to the centre: the set-point it aims for commands no rate.
        let mut hand = push;
        for _ in 0..3000 {
            let a = op.step(&hand, &Vector3::zeros(), &Vector3::zeros(), Some(&at(0.3)));
            hand += a.hand_force / p.hand_stiffness * 0.01;
            if op.phase() != OperatorPhase::Opening {
                break;
            }
        }
        assert!((op.open_time() - op.shrink_time()).abs() <= 1.5e-3);
        assert_eq!(op.phase(), OperatorPhase::Steering);
        assert!(
            p.mapping.rate(Mode::Rotation, &hand).norm() < 0.01,
            "hand still commands {}",
            p.mapping.rate(Mode::Rotation, &hand)
        );
    }
}
