//! Obstacles for evaluation and their clearance to the system (distances from parry 0.31,
//! through rapier's re-export).
//!
//! World frame, metres. Parts of the system: (a) the payload box, (b) each cable as the segment
//! B_i -> A_i, (c) each UAV as a sphere of radius `UavParams::radius` centred at its centre of
//! mass. Clearance = minimum distance to any obstacle (+inf without obstacles); a part touches
//! an obstacle when its distance is <= 0 (parry reports 0 for touching or overlapping shapes).
//! Brute force over parts x obstacles, no allocation per query.

use nalgebra::{Isometry3, Vector3};
use rapier3d_f64::math::Pose;
use rapier3d_f64::parry::query;
use rapier3d_f64::parry::shape::{Ball, Capsule, Cuboid, Segment, Shape, TriMesh};

use crate::conv::{iso_to_r, pose_to_r, vec_to_r};
use crate::error::PlantError;
use crate::params::{MAX_UAVS, check_finite, check_pos, check_vec_finite, check_vec_pos};
use crate::state::PlantState;
pub use acts_shm_types::MAX_OBSTACLE_CLEARANCES;

/// One obstacle.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// Box with the given half extents, placed by `pose` (box frame to world).
    Cuboid {
        /// Half extents along the box axes (m).
        half_extents: Vector3<f64>,
        /// Box frame to world.
        pose: Isometry3<f64>,
    },
    /// Sphere.
    Sphere {
        /// Centre (m, world).
        center: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// Capsule: all points within `radius` of the segment a-b.
    Capsule {
        /// First end of the axis (m, world).
        a: Vector3<f64>,
        /// Second end of the axis (m, world).
        b: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// Triangle mesh (walls, floors, terrain), vertices in world frame (m).
    TriMesh {
        vertices: Vec<Vector3<f64>>,
        indices: Vec<[u32; 3]>,
    },
}

impl Obstacle {
    /// Checks the geometry; `index` names the obstacle in the error.
    pub fn validate(&self, index: usize) -> Result<(), PlantError> {
        let f = |s: &str| format!("obstacles[{index}].{s}");
        match self {
            Obstacle::Cuboid { half_extents, pose } => {
                check_vec_pos(&f("half_extents"), half_extents)?;
                check_vec_finite(&f("pose.translation"), &pose.translation.vector)?;
                let q = pose.rotation.coords;
                for k in 0..4 {
                    check_finite(&f("pose.rotation"), q[k])?;
                }
                Ok(())
            }
            Obstacle::Sphere { center, radius } => {
                check_vec_finite(&f("center"), center)?;
                check_pos(&f("radius"), *radius)
            }
            Obstacle::Capsule { a, b, radius } => {
                check_vec_finite(&f("a"), a)?;
                check_vec_finite(&f("b"), b)?;
                check_pos(&f("radius"), *radius)
            }
            Obstacle::TriMesh { vertices, indices } => {
                for (k, v) in vertices.iter().enumerate() {
                    check_vec_finite(&f(&format!("vertices[{k}]")), v)?;
                }
                if indices.is_empty() {
                    return Err(PlantError::param(
                        f("indices"),
                        0usize,
                        "at least one triangle",
                    ));
                }
                for (k, t) in indices.iter().enumerate() {
                    if let Some(&bad) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                        return Err(PlantError::param(
                            f(&format!("indices[{k}]")),
                            bad as usize,
                            "an index into vertices",
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// The parry shape and its pose.
    pub(crate) fn shape(&self) -> (Pose, ObstacleShape) {
        match self {
            Obstacle::Cuboid { half_extents, pose } => (
                iso_to_r(pose),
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
                    TriMesh::new(vertices.iter().map(vec_to_r).collect(), indices.clone())
                        // validate() ran first: the index buffer is consistent.
                        .unwrap_or_else(|_| {
                            TriMesh::new(vec![vec_to_r(&Vector3::zeros()); 3], vec![[0, 1, 2]])
                                .expect("one degenerate triangle")
                        }),
                )),
            ),
        }
    }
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

/// Obstacles prepared for distance queries.
#[derive(Debug, Clone)]
pub struct ObstacleSet {
    shapes: Vec<(Pose, ObstacleShape)>,
}

impl ObstacleSet {
    /// Validates and converts the obstacles.
    pub fn new(obstacles: &[Obstacle]) -> Result<Self, PlantError> {
        for (i, o) in obstacles.iter().enumerate() {
            o.validate(i)?;
        }
        Ok(Self {
            shapes: obstacles.iter().map(Obstacle::shape).collect(),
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
