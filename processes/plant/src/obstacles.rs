//! Obstacles for evaluation and their clearance to the system (distances from parry 0.31,
//! through rapier's re-export).
//!
//! World frame, metres. Parts of the system: (a) the payload box, (b) each cable as the segment
//! B_i -> A_i, (c) each UAV as a sphere of radius `UavParams::radius` centred at its centre of
//! mass. Clearance = minimum distance to any obstacle (+inf without obstacles); a part touches
//! an obstacle when its distance is <= 0 (parry reports 0 for touching or overlapping shapes).
//! Brute force over parts x obstacles, no allocation per query.

use acts_model::Obstacle;
use acts_shm_types::MAX_UAVS;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Pose, Vector};
use rapier3d_f64::parry::query;
use rapier3d_f64::parry::shape::{Ball, Capsule, Cuboid, Segment, Shape, TriMesh};

use crate::conv::{iso_to_r, pose_to_r, vec_to_r};
use crate::error::PlantError;
use crate::state::PlantState;
pub use acts_shm_types::MAX_OBSTACLE_CLEARANCES;

/// Obstacle frame to world: the cuboid's centre and its yaw about world z.
pub(crate) fn cuboid_pose(center: &Vector3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(*center),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

fn vertex(p: &[f64; 3]) -> Vector {
    vec_to_r(&Vector3::from(*p))
}

/// The parry shape of a validated obstacle and its pose.
fn shape(o: &Obstacle) -> (Pose, ObstacleShape) {
    match o {
        Obstacle::Cuboid {
            center,
            half_extents,
            yaw,
        } => (
            iso_to_r(&cuboid_pose(center, *yaw)),
            ObstacleShape::Cuboid(Cuboid::new(vec_to_r(half_extents))),
        ),
        Obstacle::Sphere { center, radius } => (
            Pose::from_translation(vec_to_r(center)),
            ObstacleShape::Ball(Ball::new(*radius)),
        ),
        Obstacle::Capsule { a, b, radius } => (
            Pose::IDENTITY,
            ObstacleShape::Capsule(Capsule::new(vec_to_r(a), vec_to_r(b), *radius)),
        ),
        Obstacle::TriMesh { vertices, indices } => (
            Pose::IDENTITY,
            ObstacleShape::TriMesh(Box::new(
                TriMesh::new(vertices.iter().map(vertex).collect(), indices.clone())
                    // Validated first: the index buffer is consistent.
                    .unwrap_or_else(|_| {
                        TriMesh::new(vec![vec_to_r(&Vector3::zeros()); 3], vec![[0, 1, 2]])
                            .expect("one degenerate triangle")
                    }),
            )),
        ),
    }
}

/// The vertices of a mesh obstacle in rapier's vector type.
pub(crate) fn mesh_vertices(vertices: &[[f64; 3]]) -> Vec<Vector> {
    vertices.iter().map(vertex).collect()
}

/// parry shape of an obstacle.
#[derive(Debug, Clone)]
pub(crate) enum ObstacleShape {
    Cuboid(Cuboid),
    Ball(Ball),
    Capsule(Capsule),
    TriMesh(Box<TriMesh>),
}

impl ObstacleShape {
    pub(crate) fn as_shape(&self) -> &dyn Shape {
        match self {
            ObstacleShape::Cuboid(s) => s,
            ObstacleShape::Ball(s) => s,
            ObstacleShape::Capsule(s) => s,
            ObstacleShape::TriMesh(s) => s.as_ref(),
        }
    }
}

/// Minimum distances of the system's parts to the obstacles (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Active count m.
    pub m: usize,
    /// Payload box.
    pub payload: f64,
    /// Cable segments B_i -> A_i (first m valid).
    pub cable: [f64; MAX_UAVS],
    /// UAV spheres (first m valid).
    pub uav: [f64; MAX_UAVS],
    /// Per obstacle (the first [`MAX_OBSTACLE_CLEARANCES`]): payload, nearest cable, nearest
    /// UAV; infinity past the last obstacle.
    pub per_obstacle: [[f64; 3]; MAX_OBSTACLE_CLEARANCES],
    /// Minimum over all parts.
    pub min: f64,
    /// Some part touches or overlaps an obstacle (`min <= 0`).
    pub collision: bool,
}

/// A part of the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Payload,
    Cable(usize),
    Uav(usize),
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Part::Payload => write!(f, "the payload"),
            Part::Cable(i) => write!(f, "cable {i}"),
            Part::Uav(i) => write!(f, "UAV {i}"),
        }
    }
}

/// The part of the system nearest an obstacle, closer than a margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrusion {
    /// Index into the config's obstacles.
    pub obstacle: usize,
    pub part: Part,
    /// Its distance (m; 0 when touching or inside).
    pub distance: f64,
}

/// Obstacles prepared for distance queries.
#[derive(Debug, Clone)]
pub struct ObstacleSet {
    shapes: Vec<(Pose, ObstacleShape)>,
}

impl ObstacleSet {
    /// Validates and converts the obstacles.
    pub fn new(obstacles: &[Obstacle]) -> Result<Self, PlantError> {
        Obstacle::validate_all(obstacles)?;
        Ok(Self {
            shapes: obstacles.iter().map(shape).collect(),
        })
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True without obstacles.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Distance of `shape` at `pose` to the nearest obstacle; with `per = (table, part)` each
    /// obstacle's distance is also folded into `table[k][part]`.
    fn min_distance(
        &self,
        pose: &Pose,
        shape: &dyn Shape,
        mut per: Option<(&mut [[f64; 3]; MAX_OBSTACLE_CLEARANCES], usize)>,
    ) -> f64 {
        let mut d = f64::INFINITY;
        for (k, (op, os)) in self.shapes.iter().enumerate() {
            // Every pair used here (box, segment, ball vs box, ball, capsule) is supported by
            // parry's dispatcher; NaN would flag an unsupported pair rather than hide it.
            let dk = query::distance(pose, shape, op, os.as_shape())
                .map(|r| r.distance)
                .unwrap_or(f64::NAN);
            d = d.min(dk);
            if let Some((table, part)) = per.as_mut()
                && let Some(row) = table.get_mut(k)
            {
                row[*part] = row[*part].min(dk);
            }
        }
        d
    }

    /// The part and obstacle of `state` nearest each other, if closer than `margin` m (every
    /// obstacle, not only the first [`MAX_OBSTACLE_CLEARANCES`]); the closest one wins.
    pub fn intrusion(
        &self,
        state: &PlantState,
        payload_half_extents: &Vector3<f64>,
        uav_radius: f64,
        margin: f64,
    ) -> Option<Intrusion> {
        let m = state.m.min(MAX_UAVS);
        let payload = (
            pose_to_r(&state.payload.position, &state.payload.orientation),
            Cuboid::new(vec_to_r(payload_half_extents)),
        );
        let ball = Ball::new(uav_radius);
        let mut worst: Option<Intrusion> = None;
        for (k, (op, os)) in self.shapes.iter().enumerate() {
            let mut consider = |part: Part, pose: &Pose, shape: &dyn Shape| {
                let d = query::distance(pose, shape, op, os.as_shape())
                    .map(|r| r.distance)
                    .unwrap_or(0.0);
                if d < margin && worst.is_none_or(|w| d < w.distance) {
                    worst = Some(Intrusion {
                        obstacle: k,
                        part,
                        distance: d,
                    });
                }
            };
            consider(Part::Payload, &payload.0, &payload.1);
            for i in 0..m {
                let (a, b) = (&state.cable[i].attachment, &state.uav[i].anchor);
                consider(
                    Part::Cable(i),
                    &Pose::IDENTITY,
                    &Segment::new(vec_to_r(a), vec_to_r(b)),
                );
                let at = Pose::from_translation(vec_to_r(&state.uav[i].position));
                consider(Part::Uav(i), &at, &ball);
            }
        }
        worst
    }

    /// Distance of a sphere to the nearest obstacle.
    pub fn sphere_distance(&self, center: &Vector3<f64>, radius: f64) -> f64 {
        let shape = Ball::new(radius);
        self.min_distance(&Pose::from_translation(vec_to_r(center)), &shape, None)
    }

    /// Clearance of a plant state (truth or measured) with the given payload half extents and
    /// UAV sphere radius.
    pub fn clearance(
        &self,
        state: &PlantState,
        payload_half_extents: &Vector3<f64>,
        uav_radius: f64,
    ) -> Clearance {
        let m = state.m.min(MAX_UAVS);
        let mut per = [[f64::INFINITY; 3]; MAX_OBSTACLE_CLEARANCES];
        let payload = self.min_distance(
            &pose_to_r(&state.payload.position, &state.payload.orientation),
            &Cuboid::new(vec_to_r(payload_half_extents)),
            Some((&mut per, 0)),
        );
        let mut c = Clearance {
            m,
            payload,
            cable: [f64::INFINITY; MAX_UAVS],
            uav: [f64::INFINITY; MAX_UAVS],
            per_obstacle: per,
            min: f64::INFINITY,
            collision: false,
        };
        let ball = Ball::new(uav_radius);
        let mut min = c.payload;
        for i in 0..m {
            let (a, b) = (&state.cable[i].attachment, &state.uav[i].anchor);
            let seg = Segment::new(vec_to_r(a), vec_to_r(b));
            c.cable[i] = self.min_distance(&Pose::IDENTITY, &seg, Some((&mut c.per_obstacle, 1)));
            let at = Pose::from_translation(vec_to_r(&state.uav[i].position));
            c.uav[i] = self.min_distance(&at, &ball, Some((&mut c.per_obstacle, 2)));
            min = min.min(c.cable[i]).min(c.uav[i]);
        }
        c.min = min;
        c.collision = min <= 0.0;
        c
    }
}
