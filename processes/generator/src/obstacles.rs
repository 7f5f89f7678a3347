//! Obstacle distances for the shapes that approximate the system (section 4.1.2, Fig. 4a).
//!
//! World frame, z up, metres. The environment is a set of static [`Obstacle`]s turned into
//! parry shapes with a BVH over their AABBs ([`ObstacleSet`]). The system (payload, cables,
//! UAVs) is approximated by spheres ([`SystemShapes`], placed each cycle into
//! [`SystemSpheres`]). [`ObstacleSet::query`] gives, for every system sphere `S_j`, the
//! obstacles `O_k` within `max_range` (= `delta_max`) with
//! - `delta_jk`: surface-to-surface distance, i.e. the distance from the sphere's centre to
//!   the obstacle minus the sphere's radius; negative when they overlap (penetration depth);
//! - `d_jk`: unit vector FROM the sphere TO the obstacle (the paper's convention), so the
//!   repulsion `-U d_jk` of Eqs. 27-28 pushes the sphere away. On penetration it is the
//!   contact normal: `-d_jk` is the shortest way out.
//!
//! Results go into a caller-provided [`QueryResults`] of fixed capacity: no heap allocation
//! per query (parry's traversal stacks are inline for trees up to depth 32, see
//! [`ObstacleSet::bvh_depth`]). A sphere keeps its [`MAX_HITS_PER_SPHERE`] nearest obstacles;
//! farther ones in range are counted as dropped.
//!
//! glam (parry's math) and nalgebra (the rest of acts) meet only in the private `conv` module.

use acts_model::obstacle::classify_mesh;
pub use acts_model::obstacle::{MeshClass, Obstacle, ObstacleError};
use acts_model::{MAX_CABLES, ParamError, UNIT_TOLERANCE};
use conv::{to_glam, to_na};
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Shape, TriMesh, TriMeshFlags};
use std::fmt;

/// The one place where nalgebra and glam types are converted (nalgebra `convert-glam033`).
mod conv {
    use nalgebra::Vector3;
    use parry3d_f64::math::Vector;

    pub(super) fn to_glam(v: &Vector3<f64>) -> Vector {
        Vector::from(*v)
    }

    pub(super) fn to_na(v: Vector) -> Vector3<f64> {
        Vector3::from(v)
    }
}

/// Most obstacles kept per system sphere; beyond that the nearest are kept.
pub const MAX_HITS_PER_SPHERE: usize = 8;
/// Most spheres approximating the payload.
pub const MAX_PAYLOAD_SPHERES: usize = 8;
/// Most spheres along one cable (the UAV sphere not included).
pub const MAX_CABLE_SPHERES: usize = 16;
/// Capacity of [`SystemSpheres`]: payload spheres plus, per cable, its spheres and its UAV.
pub const MAX_SYSTEM_SPHERES: usize = MAX_PAYLOAD_SPHERES + MAX_CABLES * (MAX_CABLE_SPHERES + 1);

/// Default room for the obstacles gathered for the whole system in one BVH pass.
pub const MAX_CANDIDATES: usize = 1024;

/// Below this centre-to-surface distance (m) the direction comes from the surface normal.
const DIRECTION_EPS: f64 = 1e-9;

/// Bad per-cycle input to [`SystemShapes::place`], [`ObstacleSet::query`] or the avoidance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputError {
    /// More cables than [`MAX_CABLES`].
    TooManyCables { m: usize },
    /// A per-cable slice does not have the common length `m`.
    LengthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A NaN or infinite entry (`index`: the cable or sphere, 0 for the payload pose).
    NonFinite { what: &'static str, index: usize },
    /// A cable direction is not a unit vector.
    NotUnitDirection { index: usize, norm: f64 },
    /// A cable length is not positive.
    BadCableLength { index: usize, rho: f64 },
    /// The query range is negative or not finite.
    BadRange { max_range: f64 },
    /// More spheres than the results buffer holds.
    Capacity { needed: usize, capacity: usize },
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::TooManyCables { m } => write!(f, "{m} cables exceed the capacity {MAX_CABLES}"),
            Self::LengthMismatch {
                what,
                expected,
                found,
            } => write!(f, "`{what}` has {found} entries, expected {expected}"),
            Self::NonFinite { what, index } => write!(f, "`{what}[{index}]` is not finite"),
            Self::NotUnitDirection { index, norm } => {
                write!(f, "cable direction {index} has norm {norm}, expected 1")
            }
            Self::BadCableLength { index, rho } => {
                write!(f, "cable {index} has length {rho}, expected > 0")
            }
            Self::BadRange { max_range } => {
                write!(f, "query range {max_range} must be finite and >= 0")
            }
            Self::Capacity { needed, capacity } => {
                write!(f, "{needed} spheres exceed the results capacity {capacity}")
            }
        }
    }
}

impl std::error::Error for InputError {}

/// One obstacle near one system sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleHit {
    /// Index of the obstacle in the slice given to [`ObstacleSet::new`].
    pub obstacle: u32,
    /// `delta_jk` (m): surface-to-surface distance, negative on penetration.
    pub delta: f64,
    /// `d_jk`: unit vector from the sphere to the obstacle.
    pub d: Vector3<f64>,
}

const NO_HIT: ObstacleHit = ObstacleHit {
    obstacle: u32::MAX,
    delta: f64::INFINITY,
    d: Vector3::new(0.0, 0.0, 0.0),
};

/// The obstacles near one sphere, nearest first, at most [`MAX_HITS_PER_SPHERE`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereHits {
    len: usize,
    hits: [ObstacleHit; MAX_HITS_PER_SPHERE],
    dropped: usize,
}

impl SphereHits {
    const EMPTY: Self = Self {
        len: 0,
        hits: [NO_HIT; MAX_HITS_PER_SPHERE],
        dropped: 0,
    };

    /// Kept hits, sorted by increasing `delta`.
    pub fn as_slice(&self) -> &[ObstacleHit] {
        &self.hits[..self.len]
    }

    /// The closest obstacle in range, if any.
    pub fn nearest(&self) -> Option<&ObstacleHit> {
        self.as_slice().first()
    }

    /// Obstacles in range that were left out because the buffer was full (they were farther
    /// than every kept one).
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    fn clear(&mut self) {
        self.len = 0;
        self.dropped = 0;
    }

    /// Insertion into the sorted array; when full, the farthest is dropped.
    fn insert(&mut self, hit: ObstacleHit) {
        if self.len == MAX_HITS_PER_SPHERE {
            self.dropped += 1;
            if hit.delta >= self.hits[MAX_HITS_PER_SPHERE - 1].delta {
                return;
            }
            self.len -= 1;
        }
        let mut i = self.len;
        while i > 0 && self.hits[i - 1].delta > hit.delta {
            self.hits[i] = self.hits[i - 1];
            i -= 1;
        }
        self.hits[i] = hit;
        self.len += 1;
    }
}

/// Fixed-capacity output of [`ObstacleSet::query`]: entry `j` belongs to sphere `j`. Also
/// holds the scratch list of candidate obstacles gathered for the whole system.
#[derive(Debug, Clone)]
pub struct QueryResults {
    spheres: Vec<SphereHits>,
    len: usize,
    candidates: Vec<(u32, Aabb)>,
}

impl QueryResults {
    /// Room for `capacity` spheres and [`MAX_CANDIDATES`] candidates (allocated once, here).
    pub fn new(capacity: usize) -> Self {
        Self::with_candidate_capacity(capacity, MAX_CANDIDATES)
    }

    /// Room for `capacity` spheres and `candidates` obstacles near the whole system.
    pub fn with_candidate_capacity(capacity: usize, candidates: usize) -> Self {
        Self {
            spheres: vec![SphereHits::EMPTY; capacity],
            len: 0,
            candidates: Vec::with_capacity(candidates),
        }
    }

    pub fn capacity(&self) -> usize {
        self.spheres.len()
    }

    /// Number of spheres of the last query.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Hits of sphere `j` of the last query (empty beyond it).
    pub fn sphere(&self, j: usize) -> &[ObstacleHit] {
        if j < self.len {
            self.spheres[j].as_slice()
        } else {
            &[]
        }
    }

    /// Per-sphere hits of the last query, in sphere order.
    pub fn iter(&self) -> impl Iterator<Item = &SphereHits> {
        self.spheres[..self.len].iter()
    }
}

/// Counts of one query.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct QueryStats {
    /// Obstacles whose AABB met the AABB of all inflated spheres (one BVH pass).
    pub gathered: usize,
    /// More than the candidate capacity were near: one BVH pass per sphere was used instead.
    pub fallback: bool,
    /// Sphere-obstacle pairs whose AABBs met (exact distances computed).
    pub candidates: usize,
    /// Obstacle-sphere pairs within range.
    pub in_range: usize,
    /// Pairs within range left out because a sphere's buffer was full.
    pub dropped: usize,
}

#[derive(Debug, Clone)]
enum Geometry {
    Ball(Ball),
    Cuboid(Cuboid),
    Capsule(Capsule),
    /// `solid`: closed and outward-wound, so that a point can be inside.
    Mesh {
        mesh: Box<TriMesh>,
        solid: bool,
    },
}

#[derive(Debug, Clone)]
struct Entry {
    pose: Pose,
    geometry: Geometry,
}

impl Entry {
    /// Signed distance from `c` to the obstacle's surface (negative inside) and the unit
    /// direction from `c` toward the obstacle (toward the surface's inside). `None` only for a
    /// mesh whose surface is farther than `max_dist` while `c` is outside it (the primitives
    /// are cheap enough to answer always).
    fn point_query(&self, c: Vector, max_dist: f64) -> Option<(f64, Vector)> {
        let pose = &self.pose;
        match &self.geometry {
            Geometry::Ball(s) => signed(s, pose, c, f64::MAX),
            Geometry::Cuboid(s) => signed(s, pose, c, f64::MAX),
            Geometry::Capsule(s) => signed(s, pose, c, f64::MAX),
            // The bounded search prunes the mesh's own BVH; a point deep inside a solid has no
            // triangle within reach, so look again without bound (rare: only then).
            Geometry::Mesh { mesh, solid } => signed(&**mesh, pose, c, max_dist).or_else(|| {
                if *solid {
                    signed(&**mesh, pose, c, f64::MAX).filter(|(dist, _)| *dist < 0.0)
                } else {
                    None
                }
            }),
        }
    }

    fn shape(&self) -> &dyn Shape {
        match &self.geometry {
            Geometry::Ball(s) => s,
            Geometry::Cuboid(s) => s,
            Geometry::Capsule(s) => s,
            Geometry::Mesh { mesh, .. } => &**mesh,
        }
    }

    fn aabb(&self) -> Aabb {
        match &self.geometry {
            Geometry::Ball(s) => s.compute_aabb(&self.pose),
            Geometry::Cuboid(s) => s.compute_aabb(&self.pose),
            Geometry::Capsule(s) => s.compute_aabb(&self.pose),
            Geometry::Mesh { mesh, .. } => mesh.compute_aabb(&self.pose),
        }
    }
}

/// Point projection (what parry's own ball queries do): the ball-obstacle distance is the
/// centre's distance minus the radius, and its contact normal is the projection direction.
fn signed<S: Shape>(shape: &S, pose: &Pose, c: Vector, max_dist: f64) -> Option<(f64, Vector)> {
    let proj = shape.project_point_with_max_dist(pose, c, false, max_dist)?;
    let v = proj.point - c;
    let dist = v.length();
    if dist > DIRECTION_EPS {
        let dir = v / dist;
        return Some(if proj.is_inside {
            (-dist, -dir)
        } else {
            (dist, dir)
        });
    }
    // Centre on the surface: the inward surface normal (as parry's contact does).
    let local = pose.inverse_transform_point(c);
    let (lp, feature) = shape.project_local_point_and_get_feature(local);
    let outward = shape
        .feature_normal_at_point(lp.subshape, feature, lp.point)
        .or_else(|| lp.point.try_normalize())
        .unwrap_or(Vector::Z);
    Some((0.0, -(pose.rotation * outward)))
}

/// Builds the parry mesh of a validated mesh; closed meshes are made solid, outward-wound.
fn build_mesh(
    index: usize,
    vertices: &[[f64; 3]],
    indices: &[[u32; 3]],
) -> Result<Geometry, ObstacleError> {
    let class = classify_mesh(vertices, indices);
    let mut idx = indices.to_vec();
    if class == MeshClass::ClosedInward {
        for t in &mut idx {
            t.swap(1, 2);
        }
    }
    let closed = class != MeshClass::Open;
    let flags = if closed {
        TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES
    } else {
        TriMeshFlags::empty()
    };
    let points = vertices
        .iter()
        .map(|p| to_glam(&Vector3::from(*p)))
        .collect();
    let mesh = TriMesh::with_flags(points, idx, flags).map_err(|_| {
        ObstacleError::new(
            index,
            "indices",
            indices.len() as f64,
            "a mesh parry accepts",
        )
    })?;
    Ok(Geometry::Mesh {
        mesh: Box::new(mesh),
        solid: closed,
    })
}

fn build_entry(index: usize, o: &Obstacle) -> Result<Entry, ObstacleError> {
    o.validate(index)?;
    Ok(match o {
        Obstacle::Cuboid {
            center,
            half_extents,
            yaw,
        } => Entry {
            pose: Pose::new(to_glam(center), Vector::new(0.0, 0.0, *yaw)),
            geometry: Geometry::Cuboid(Cuboid::new(to_glam(half_extents))),
        },
        Obstacle::Sphere { center, radius } => Entry {
            pose: Pose::from_translation(to_glam(center)),
            geometry: Geometry::Ball(Ball::new(*radius)),
        },
        Obstacle::Capsule { a, b, radius } => {
            if a == b {
                Entry {
                    pose: Pose::from_translation(to_glam(a)),
                    geometry: Geometry::Ball(Ball::new(*radius)),
                }
            } else {
                Entry {
                    pose: Pose::IDENTITY,
                    geometry: Geometry::Capsule(Capsule::new(to_glam(a), to_glam(b), *radius)),
                }
            }
        }
        Obstacle::TriMesh { vertices, indices } => Entry {
            pose: Pose::IDENTITY,
            geometry: build_mesh(index, vertices, indices)?,
        },
    })
}

/// The static environment: parry shapes and a BVH over their AABBs, built once.
#[derive(Debug, Clone)]
pub struct ObstacleSet {
    entries: Vec<Entry>,
    aabbs: Vec<Aabb>,
    bvh: Bvh,
}

impl ObstacleSet {
    /// The set of a config's `[[obstacles]]`.
    pub fn from_config(obstacles: &[acts_config::Obstacle]) -> Result<Self, ObstacleError> {
        let obstacles: Vec<Obstacle> = obstacles.iter().map(Obstacle::from).collect();
        Self::new(&obstacles)
    }

    /// Validates every obstacle (the error names `obstacles[i].field` and its value) and builds
    /// the shapes and the BVH. An empty slice gives an empty environment.
    pub fn new(obstacles: &[Obstacle]) -> Result<Self, ObstacleError> {
        if obstacles.len() >= u32::MAX as usize {
            return Err(ObstacleError::new(
                obstacles.len(),
                "len",
                obstacles.len() as f64,
                "fewer than 2^32 - 1 obstacles",
            ));
        }
        let entries = obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| build_entry(i, o))
            .collect::<Result<Vec<_>, _>>()?;
        let aabbs: Vec<Aabb> = entries.iter().map(Entry::aabb).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs);
        Ok(Self {
            entries,
            aabbs,
            bvh,
        })
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Depth of the BVH (0 when empty). parry keeps its traversal stack inline up to 32
    /// pending nodes, so the query allocates nothing for trees at most 32 deep.
    pub fn bvh_depth(&self) -> u32 {
        if self.bvh.is_empty() {
            0
        } else {
            self.bvh.subtree_depth(0)
        }
    }

    /// `(delta, d)` between the sphere `(center, radius)` and obstacle `k`, if `k` exists:
    /// `delta` surface to surface (negative on penetration), `d` unit from sphere to obstacle.
    pub fn sphere_distance(
        &self,
        k: usize,
        center: &Vector3<f64>,
        radius: f64,
    ) -> Option<(f64, Vector3<f64>)> {
        let (dist, dir) = self
            .entries
            .get(k)?
            .point_query(to_glam(center), f64::MAX)?;
        Some((dist - radius, to_na(dir)))
    }

    /// For every sphere `j`, the obstacles with `delta_jk < max_range` (nearest
    /// [`MAX_HITS_PER_SPHERE`] kept, the others counted as dropped) into `out` entry `j`.
    /// Candidates: one BVH pass with the AABB of all spheres inflated by `max_range` gathers up
    /// to the buffer's candidate capacity, then each sphere's inflated AABB is tested against
    /// them; with more candidates than that, one BVH pass per sphere (same result, slower).
    pub fn query(
        &self,
        spheres: &[SystemSphere],
        max_range: f64,
        out: &mut QueryResults,
    ) -> Result<QueryStats, InputError> {
        if !(max_range.is_finite() && max_range >= 0.0) {
            return Err(InputError::BadRange { max_range });
        }
        if spheres.len() > out.capacity() {
            return Err(InputError::Capacity {
                needed: spheres.len(),
                capacity: out.capacity(),
            });
        }
        let mut stats = QueryStats::default();
        // One BVH pass for the AABB of all inflated spheres, then per sphere a scan of the
        // gathered AABBs: cheaper than one pass per sphere when the spheres are close together.
        let mut all = Aabb::new_invalid();
        for (j, s) in spheres.iter().enumerate() {
            if !(s.center.iter().all(|x| x.is_finite()) && s.radius.is_finite()) {
                return Err(InputError::NonFinite {
                    what: "spheres",
                    index: j,
                });
            }
            let a = inflated(s, max_range);
            all = Aabb::new(all.mins.min(a.mins), all.maxs.max(a.maxs));
        }
        out.len = spheres.len();
        out.candidates.clear();
        let room = out.candidates.capacity();
        if !spheres.is_empty() {
            for k in self.bvh.intersect_aabb(&all) {
                if out.candidates.len() == room {
                    stats.fallback = true;
                    break;
                }
                out.candidates.push((k, self.aabbs[k as usize]));
            }
        }
        stats.gathered = out.candidates.len();
        for (s, hits) in spheres.iter().zip(out.spheres.iter_mut()) {
            hits.clear();
            let a = inflated(s, max_range);
            if stats.fallback {
                for k in self.bvh.intersect_aabb(&a) {
                    self.test(k, s, max_range, hits, &mut stats);
                }
            } else {
                for (k, b) in &out.candidates {
                    if overlap(&a, b) {
                        self.test(*k, s, max_range, hits, &mut stats);
                    }
                }
            }
            stats.dropped += hits.dropped;
        }
        Ok(stats)
    }

    /// Exact distance between sphere `s` and obstacle `k`, kept if within range.
    fn test(
        &self,
        k: u32,
        s: &SystemSphere,
        max_range: f64,
        hits: &mut SphereHits,
        stats: &mut QueryStats,
    ) {
        stats.candidates += 1;
        let reach = s.radius + max_range;
        let Some((dist, dir)) = self.entries[k as usize].point_query(to_glam(&s.center), reach)
        else {
            return;
        };
        let delta = dist - s.radius;
        if delta < max_range {
            stats.in_range += 1;
            hits.insert(ObstacleHit {
                obstacle: k,
                delta,
                d: to_na(dir),
            });
        }
    }
}

/// A convex body placed by translation only: the whole formation at once, for planning
/// ([`ObstacleSet::clearance`]). Not for the cycle: building one allocates.
#[derive(Debug, Clone)]
pub struct ConvexBody {
    shape: BodyShape,
}

#[derive(Debug, Clone)]
enum BodyShape {
    Hull(ConvexPolyhedron),
    Cuboid(Cuboid, Pose),
}

impl ConvexBody {
    /// The convex hull of `points` (m, relative to the body's origin); `None` when they span
    /// no volume.
    pub fn hull(points: &[Vector3<f64>]) -> Option<Self> {
        let pts: Vec<Vector> = points.iter().map(to_glam).collect();
        ConvexPolyhedron::from_convex_hull(&pts).map(|h| Self {
            shape: BodyShape::Hull(h),
        })
    }

    /// A box of `half_extents` (m) turned by `rotation` about the body's origin.
    pub fn cuboid(half_extents: &Vector3<f64>, rotation: &Matrix3<f64>) -> Self {
        let q = nalgebra::UnitQuaternion::from_matrix(rotation);
        let rot = parry3d_f64::math::Rotation::from_xyzw(q.i, q.j, q.k, q.w);
        let pose = Pose::from_parts(Vector::ZERO, rot);
        Self {
            shape: BodyShape::Cuboid(Cuboid::new(to_glam(half_extents)), pose),
        }
    }

    fn placed(&self, at: &Vector3<f64>) -> (Pose, &dyn Shape) {
        let t = Pose::from_translation(to_glam(at));
        match &self.shape {
            BodyShape::Hull(h) => (t, h),
            BodyShape::Cuboid(c, r) => (t * *r, c),
        }
    }
}

impl ObstacleSet {
    /// Distance (m) from `body` placed at `at` to the nearest obstacle, capped at `reach`:
    /// only obstacles whose AABB is within `reach` of the body's are measured. 0 when they
    /// touch or overlap, also when the body lies wholly inside a solid mesh.
    pub fn clearance(&self, body: &ConvexBody, at: &Vector3<f64>, reach: f64) -> f64 {
        let (pose, shape) = body.placed(at);
        let a = shape.compute_aabb(&pose);
        let r = Vector::splat(reach.max(0.0));
        let query = Aabb::new(a.mins - r, a.maxs + r);
        let mut best = reach;
        for k in self.bvh.intersect_aabb(&query) {
            let e = &self.entries[k as usize];
            let d = parry3d_f64::query::distance(&e.pose, e.shape(), &pose, shape)
                .map_or(0.0, |d| d.distance);
            let inside = matches!(e.geometry, Geometry::Mesh { solid: true, .. })
                && e.point_query(pose.translation, f64::MAX)
                    .is_some_and(|(dist, _)| dist < 0.0);
            best = best.min(if inside { 0.0 } else { d });
        }
        best
    }
}

/// AABB of the sphere grown by `max_range`.
fn inflated(s: &SystemSphere, max_range: f64) -> Aabb {
    let c = to_glam(&s.center);
    let reach = Vector::splat(s.radius + max_range);
    Aabb::new(c - reach, c + reach)
}

fn overlap(a: &Aabb, b: &Aabb) -> bool {
    a.mins.cmple(b.maxs).all() && b.mins.cmple(a.maxs).all()
}

/// Which part of the system a sphere stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SphereGroup {
    /// In `P` (Eq. 27).
    Payload,
    /// A sphere along cable `i`, in `C_i` (Eq. 28).
    Cable(usize),
    /// The sphere of UAV `i`, also in `C_i` (Eq. 28).
    Uav(usize),
}

impl SphereGroup {
    /// `i` if the sphere belongs to `C_i` (cable or UAV).
    pub fn cable_index(self) -> Option<usize> {
        match self {
            Self::Payload => None,
            Self::Cable(i) | Self::Uav(i) => Some(i),
        }
    }
}

/// One sphere of the system approximation, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SystemSphere {
    pub center: Vector3<f64>,
    pub radius: f64,
    pub group: SphereGroup,
    /// `l_j` (m): distance from the centre to the attachment point `B_i` (0 for the payload).
    pub l: f64,
}

const NO_SPHERE: SystemSphere = SystemSphere {
    center: Vector3::new(0.0, 0.0, 0.0),
    radius: 0.0,
    group: SphereGroup::Payload,
    l: 0.0,
};

/// Sizes of the system approximation (Fig. 4a).
#[derive(Debug, Clone, PartialEq)]
pub struct SystemShapesParams {
    /// Payload sphere centres in the payload frame F_P (m), 1..=[`MAX_PAYLOAD_SPHERES`].
    pub payload_centers: Vec<Vector3<f64>>,
    /// Radius of every payload sphere (m).
    pub payload_radius: f64,
    /// Spheres per cable `k`, at `l_j = rho_i j / (k + 1)`, `j = 1..k`, from `B_i`.
    pub cable_spheres: usize,
    /// Radius of the cable spheres `r_c` (m).
    pub cable_radius: f64,
    /// Radius of the UAV sphere at the anchor `A_i` (m).
    pub uav_radius: f64,
}

impl Default for SystemShapesParams {
    /// The 0.6 x 0.6 x 0.2 m box is covered by four spheres of radius 0.235 m centred on its
    /// quarters (+-0.15, +-0.15, 0): the half-diagonal of a 0.3 x 0.3 x 0.2 quarter is 0.2345 m.
    /// Five cable spheres of 0.05 m (0.33 m apart on a 2 m cable, the UAV sphere 0.33 m beyond
    /// the last) and a 0.25 m UAV sphere (`system.uav.radius`).
    fn default() -> Self {
        Self {
            payload_centers: vec![
                Vector3::new(0.15, 0.15, 0.0),
                Vector3::new(-0.15, 0.15, 0.0),
                Vector3::new(-0.15, -0.15, 0.0),
                Vector3::new(0.15, -0.15, 0.0),
            ],
            payload_radius: 0.235,
            cable_spheres: 5,
            cable_radius: 0.05,
            uav_radius: 0.25,
        }
    }
}

/// Validated system approximation; [`SystemShapes::place`] puts it in the world each cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct SystemShapes {
    payload_centers: [Vector3<f64>; MAX_PAYLOAD_SPHERES],
    payload_count: usize,
    payload_radius: f64,
    cable_spheres: usize,
    cable_radius: f64,
    uav_radius: f64,
}

impl SystemShapes {
    pub fn new(params: &SystemShapesParams) -> Result<Self, ParamError> {
        let n = params.payload_centers.len();
        if n == 0 || n > MAX_PAYLOAD_SPHERES {
            return Err(ParamError::new("payload_centers.len", n as f64));
        }
        let mut payload_centers = [Vector3::zeros(); MAX_PAYLOAD_SPHERES];
        for (dst, c) in payload_centers.iter_mut().zip(&params.payload_centers) {
            if let Some(x) = c.iter().find(|x| !x.is_finite()) {
                return Err(ParamError::new("payload_centers", *x));
            }
            *dst = *c;
        }
        for (field, r) in [
            ("payload_radius", params.payload_radius),
            ("cable_radius", params.cable_radius),
            ("uav_radius", params.uav_radius),
        ] {
            if !(r.is_finite() && r > 0.0) {
                return Err(ParamError::new(field, r));
            }
        }
        if params.cable_spheres > MAX_CABLE_SPHERES {
            return Err(ParamError::new(
                "cable_spheres",
                params.cable_spheres as f64,
            ));
        }
        Ok(Self {
            payload_centers,
            payload_count: n,
            payload_radius: params.payload_radius,
            cable_spheres: params.cable_spheres,
            cable_radius: params.cable_radius,
            uav_radius: params.uav_radius,
        })
    }

    /// `|P|`.
    pub fn payload_count(&self) -> usize {
        self.payload_count
    }

    /// `|C_i|`: the cable's spheres plus its UAV.
    pub fn cable_count(&self) -> usize {
        self.cable_spheres + 1
    }

    /// Number of spheres for `m` cables.
    pub fn sphere_count(&self, m: usize) -> usize {
        self.payload_count + m * self.cable_count()
    }

    /// World spheres for the payload pose `(p, R)`, attachment points `P_b_i` (F_P), unit
    /// cable directions `n_i` (world) and lengths `rho_i`: payload spheres first, then for each
    /// cable its spheres from `B_i` outward and the UAV sphere at `A_i = p + R P_b_i + rho_i n_i`.
    pub fn place(
        &self,
        p: &Vector3<f64>,
        r: &Matrix3<f64>,
        pb: &[Vector3<f64>],
        n: &[Vector3<f64>],
        rho: &[f64],
        out: &mut SystemSpheres,
    ) -> Result<(), InputError> {
        let m = pb.len();
        if m > MAX_CABLES {
            return Err(InputError::TooManyCables { m });
        }
        for (what, found) in [("n", n.len()), ("rho", rho.len())] {
            if found != m {
                return Err(InputError::LengthMismatch {
                    what,
                    expected: m,
                    found,
                });
            }
        }
        if !(p.iter().all(|x| x.is_finite()) && r.iter().all(|x| x.is_finite())) {
            return Err(InputError::NonFinite {
                what: "payload pose",
                index: 0,
            });
        }
        for i in 0..m {
            if !pb[i].iter().all(|x| x.is_finite()) {
                return Err(InputError::NonFinite {
                    what: "pb",
                    index: i,
                });
            }
            let norm = n[i].norm();
            if norm.is_nan() || (norm - 1.0).abs() > UNIT_TOLERANCE {
                return Err(InputError::NotUnitDirection { index: i, norm });
            }
            if !(rho[i].is_finite() && rho[i] > 0.0) {
                return Err(InputError::BadCableLength {
                    index: i,
                    rho: rho[i],
                });
            }
        }
        let mut j = 0;
        for c in &self.payload_centers[..self.payload_count] {
            out.spheres[j] = SystemSphere {
                center: p + r * c,
                radius: self.payload_radius,
                group: SphereGroup::Payload,
                l: 0.0,
            };
            j += 1;
        }
        let k = self.cable_spheres;
        for i in 0..m {
            let b = p + r * pb[i];
            for s in 1..=k {
                let l = rho[i] * s as f64 / (k + 1) as f64;
                out.spheres[j] = SystemSphere {
                    center: b + n[i] * l,
                    radius: self.cable_radius,
                    group: SphereGroup::Cable(i),
                    l,
                };
                j += 1;
            }
            out.spheres[j] = SystemSphere {
                center: b + n[i] * rho[i],
                radius: self.uav_radius,
                group: SphereGroup::Uav(i),
                l: rho[i],
            };
            j += 1;
        }
        out.len = j;
        out.m = m;
        Ok(())
    }
}

impl Default for SystemShapes {
    fn default() -> Self {
        Self::new(&SystemShapesParams::default()).expect("default system shapes are valid")
    }
}

/// The placed spheres (capacity [`MAX_SYSTEM_SPHERES`], allocated once at construction).
#[derive(Debug, Clone)]
pub struct SystemSpheres {
    spheres: Vec<SystemSphere>,
    len: usize,
    m: usize,
}

impl SystemSpheres {
    pub fn new() -> Self {
        Self {
            spheres: vec![NO_SPHERE; MAX_SYSTEM_SPHERES],
            len: 0,
            m: 0,
        }
    }

    /// Spheres of the last [`SystemShapes::place`].
    pub fn as_slice(&self) -> &[SystemSphere] {
        &self.spheres[..self.len]
    }

    /// Number of cables of the last placement.
    pub fn cables(&self) -> usize {
        self.m
    }
}

impl Default for SystemSpheres {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::query;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn probe(center: Vector3<f64>, radius: f64) -> SystemSphere {
        SystemSphere {
            center,
            radius,
            group: SphereGroup::Payload,
            l: 0.0,
        }
    }

    /// Cube [0, size]^3 as 12 outward (or inward) triangles.
    fn cube_mesh(size: f64, inward: bool) -> Obstacle {
        let vertices: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                [
                    size * (i & 1) as f64,
                    size * ((i >> 1) & 1) as f64,
                    size * ((i >> 2) & 1) as f64,
                ]
            })
            .collect();
        let mut indices = vec![
            [0, 2, 1],
            [1, 2, 3], // z = 0, normal -z
            [4, 5, 6],
            [5, 7, 6], // z = 1
            [0, 1, 4],
            [1, 5, 4], // y = 0
            [2, 6, 3],
            [3, 6, 7], // y = 1
            [0, 4, 2],
            [2, 4, 6], // x = 0
            [1, 3, 5],
            [3, 7, 5], // x = 1
        ];
        if inward {
            for t in &mut indices {
                t.swap(0, 1);
            }
        }
        Obstacle::TriMesh { vertices, indices }
    }

    #[test]
    fn sphere_obstacle_distance_is_centre_distance_minus_radii_toward_the_obstacle() {
        let set = ObstacleSet::new(&[Obstacle::Sphere {
            center: v(3.0, 4.0, 0.0),
            radius: 1.0,
        }])
        .unwrap();
        let (delta, d) = set.sphere_distance(0, &Vector3::zeros(), 0.5).unwrap();
        assert!((delta - 3.5).abs() < 1e-12, "{delta}");
        assert!((d - v(0.6, 0.8, 0.0)).norm() < 1e-12, "{d}");
    }

    #[test]
    fn yawed_cuboid_distance_matches_parry_ball_distance_and_geometry() {
        // 2 x 1 x 1 box yawed 90 deg: its long side now runs along y.
        let yaw = std::f64::consts::FRAC_PI_2;
        let obs = Obstacle::Cuboid {
            center: v(0.0, 0.0, 0.0),
            half_extents: v(1.0, 0.5, 0.5),
            yaw,
        };
        let set = ObstacleSet::new(std::slice::from_ref(&obs)).unwrap();
        // Along x the box is only 0.5 thick after the yaw.
        let (delta, d) = set.sphere_distance(0, &v(2.0, 0.0, 0.0), 0.25).unwrap();
        assert!((delta - 1.25).abs() < 1e-12, "{delta}");
        assert!((d - v(-1.0, 0.0, 0.0)).norm() < 1e-12);
        let (delta_y, _) = set.sphere_distance(0, &v(0.0, 2.0, 0.0), 0.25).unwrap();
        assert!((delta_y - 0.75).abs() < 1e-12, "{delta_y}");

        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cuboid = Cuboid::new(Vector::new(1.0, 0.5, 0.5));
        let pose = Pose::new(Vector::ZERO, Vector::new(0.0, 0.0, yaw));
        for _ in 0..200 {
            let c = v(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            );
            let r = 0.2;
            let (delta, _) = set.sphere_distance(0, &c, r).unwrap();
            let ball_pose = Pose::from_translation(to_glam(&c));
            let reference = query::distance(&ball_pose, &Ball::new(r), &pose, &cuboid)
                .unwrap()
                .distance;
            if reference > 0.0 {
                assert!((delta - reference).abs() < 1e-9, "{delta} vs {reference}");
            } else {
                assert!(delta <= 1e-12);
            }
        }
    }

    #[test]
    fn penetration_gives_negative_delta_and_the_contact_normal() {
        let set = ObstacleSet::new(&[Obstacle::Cuboid {
            center: v(0.0, 0.0, -1.0),
            half_extents: v(5.0, 5.0, 1.0),
            yaw: 0.0,
        }])
        .unwrap();
        // Floor top at z = 0. Ball of 0.25 centred at z = 0.1: 0.15 overlap, obstacle below.
        let (delta, d) = set.sphere_distance(0, &v(0.3, -0.2, 0.1), 0.25).unwrap();
        assert!((delta + 0.15).abs() < 1e-12, "{delta}");
        assert!((d - v(0.0, 0.0, -1.0)).norm() < 1e-12, "{d}");
        // Centre 0.1 inside: depth 0.35, the way out (-d) is still up.
        let (delta, d) = set.sphere_distance(0, &v(0.3, -0.2, -0.1), 0.25).unwrap();
        assert!((delta + 0.35).abs() < 1e-12, "{delta}");
        assert!((d - v(0.0, 0.0, -1.0)).norm() < 1e-12, "{d}");
        // Centre exactly on the surface: the surface normal.
        let (delta, d) = set.sphere_distance(0, &v(1.0, 2.0, 0.0), 0.25).unwrap();
        assert!((delta + 0.25).abs() < 1e-12, "{delta}");
        assert!((d - v(0.0, 0.0, -1.0)).norm() < 1e-12, "{d}");

        // Agrees with parry's contact normal and depth.
        let ball_pose = Pose::from_translation(Vector::new(0.3, -0.2, 0.1));
        let box_pose = Pose::from_translation(Vector::new(0.0, 0.0, -1.0));
        let c = query::contact(
            &ball_pose,
            &Ball::new(0.25),
            &box_pose,
            &Cuboid::new(Vector::new(5.0, 5.0, 1.0)),
            0.0,
        )
        .unwrap()
        .unwrap();
        assert!((c.dist + 0.15).abs() < 1e-12);
        assert!((to_na(c.normal1) - v(0.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn centre_inside_a_box_is_pushed_out_through_the_nearest_face() {
        let set = ObstacleSet::new(&[Obstacle::Cuboid {
            center: Vector3::zeros(),
            half_extents: v(1.0, 1.0, 1.0),
            yaw: 0.3,
        }])
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..100 {
            // In the box frame |x|, |y| <= 0.65 (cos 0.3 + sin 0.3) = 0.81: at least 0.19 m deep.
            let c = v(
                rng.random_range(-0.65..0.65),
                rng.random_range(-0.65..0.65),
                rng.random_range(-0.8..0.8),
            );
            let r = 0.1;
            let (delta, d) = set.sphere_distance(0, &c, r).unwrap();
            assert!(delta < -r);
            // Moving by the penetration depth plus a margin along -d clears the box.
            let out = c - d * (-delta + 1e-6);
            let (after, _) = set.sphere_distance(0, &out, r).unwrap();
            assert!(after > 0.0 && after < 1e-5, "{after}");
        }
    }

    #[test]
    fn capsule_column_distance_is_radial() {
        let set = ObstacleSet::new(&[Obstacle::Capsule {
            a: v(1.0, 1.0, 0.0),
            b: v(1.0, 1.0, 10.0),
            radius: 0.3,
        }])
        .unwrap();
        let (delta, d) = set.sphere_distance(0, &v(1.0, 0.0, 5.0), 0.25).unwrap();
        assert!((delta - 0.45).abs() < 1e-12);
        assert!((d - v(0.0, 1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn closed_mesh_is_a_solid_like_the_cuboid_whatever_its_winding() {
        let cube = ObstacleSet::new(&[Obstacle::Cuboid {
            center: v(0.5, 0.5, 0.5),
            half_extents: v(0.5, 0.5, 0.5),
            yaw: 0.0,
        }])
        .unwrap();
        let meshes = ObstacleSet::new(&[cube_mesh(1.0, false), cube_mesh(1.0, true)]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..300 {
            let c = v(
                rng.random_range(-1.0..2.0),
                rng.random_range(-1.0..2.0),
                rng.random_range(-1.0..2.0),
            );
            let (dc, nc) = cube.sphere_distance(0, &c, 0.1).unwrap();
            for k in 0..2 {
                let (dm, nm) = meshes.sphere_distance(k, &c, 0.1).unwrap();
                assert!((dc - dm).abs() < 1e-9, "mesh {k} at {c}: {dm} vs {dc}");
                assert!((nc - nm).norm() < 1e-6, "mesh {k} at {c}: {nm} vs {nc}");
            }
        }
    }

    #[test]
    fn deep_inside_a_closed_mesh_is_still_reported_by_the_query() {
        // Centre 5 m inside a 10 m cube: no triangle within the 1.1 m reach, still a hit.
        let set = ObstacleSet::new(&[cube_mesh(10.0, false)]).unwrap();
        let mut out = QueryResults::new(1);
        let stats = set
            .query(&[probe(v(5.0, 5.0, 4.0), 0.1)], 1.0, &mut out)
            .unwrap();
        assert_eq!(stats.in_range, 1);
        let h = out.sphere(0)[0];
        assert!((h.delta + 4.1).abs() < 1e-12, "{}", h.delta);
        // The nearest face is z = 0: the way out (-d) is down.
        assert!((h.d - v(0.0, 0.0, 1.0)).norm() < 1e-12, "{}", h.d);
    }

    #[test]
    fn open_floor_mesh_repels_upward_and_is_unsigned() {
        let floor = Obstacle::TriMesh {
            vertices: vec![
                [-10.0, -10.0, 0.0],
                [10.0, -10.0, 0.0],
                [10.0, 10.0, 0.0],
                [-10.0, 10.0, 0.0],
            ],
            indices: vec![[0, 1, 2], [0, 2, 3]],
        };
        let set = ObstacleSet::new(&[floor]).unwrap();
        let (delta, d) = set.sphere_distance(0, &v(1.0, 2.0, 0.7), 0.2).unwrap();
        assert!((delta - 0.5).abs() < 1e-12);
        assert!((d - v(0.0, 0.0, -1.0)).norm() < 1e-12);
        let (delta, d) = set.sphere_distance(0, &v(1.0, 2.0, -0.7), 0.2).unwrap();
        assert!((delta - 0.5).abs() < 1e-12);
        assert!((d - v(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn bad_obstacles_are_named_with_field_and_value() {
        let good = Obstacle::Sphere {
            center: Vector3::zeros(),
            radius: 1.0,
        };
        let cases: Vec<(Obstacle, &str, f64)> = vec![
            (
                Obstacle::Sphere {
                    center: Vector3::zeros(),
                    radius: -0.5,
                },
                "radius",
                -0.5,
            ),
            (
                Obstacle::Cuboid {
                    center: v(0.0, f64::INFINITY, 0.0),
                    half_extents: v(1.0, 1.0, 1.0),
                    yaw: 0.0,
                },
                "center[1]",
                f64::INFINITY,
            ),
            (
                Obstacle::Cuboid {
                    center: Vector3::zeros(),
                    half_extents: v(1.0, 1.0, 0.0),
                    yaw: 0.0,
                },
                "half_extents[2]",
                0.0,
            ),
            (
                Obstacle::Capsule {
                    a: Vector3::zeros(),
                    b: v(0.0, 0.0, 1.0),
                    radius: 0.0,
                },
                "radius",
                0.0,
            ),
            (
                Obstacle::TriMesh {
                    vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                    indices: vec![[0, 1, 2], [0, 1, 7]],
                },
                "indices[1][2]",
                7.0,
            ),
            (
                Obstacle::TriMesh {
                    vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
                    indices: vec![[0, 1, 2]],
                },
                "indices[0]",
                0.0,
            ),
            (
                Obstacle::TriMesh {
                    vertices: vec![[0.0; 3]],
                    indices: vec![],
                },
                "indices.len",
                0.0,
            ),
        ];
        for (bad, field, value) in cases {
            let e = ObstacleSet::new(&[good.clone(), bad]).unwrap_err();
            assert_eq!(e.index, 1);
            assert_eq!(e.field, field);
            assert_eq!(e.value, value);
            assert!(
                e.to_string()
                    .starts_with(&format!("obstacles[1].{field} = "))
            );
        }
    }

    fn random_obstacles(rng: &mut ChaCha8Rng, n: usize, half: f64) -> Vec<Obstacle> {
        (0..n)
            .map(|i| {
                let c = v(
                    rng.random_range(-half..half),
                    rng.random_range(-half..half),
                    rng.random_range(-half..half),
                );
                match i % 3 {
                    0 => Obstacle::Sphere {
                        center: c,
                        radius: rng.random_range(0.1..0.6),
                    },
                    1 => Obstacle::Cuboid {
                        center: c,
                        half_extents: v(
                            rng.random_range(0.1..0.8),
                            rng.random_range(0.1..0.8),
                            rng.random_range(0.1..0.8),
                        ),
                        yaw: rng.random_range(-3.0..3.0),
                    },
                    _ => Obstacle::Capsule {
                        a: c,
                        b: c + v(0.0, 0.0, rng.random_range(0.1..2.0)),
                        radius: rng.random_range(0.1..0.4),
                    },
                }
            })
            .collect()
    }

    #[test]
    fn bvh_query_finds_exactly_what_brute_force_finds() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let obstacles = random_obstacles(&mut rng, 400, 6.0);
        let set = ObstacleSet::new(&obstacles).unwrap();
        let spheres: Vec<SystemSphere> = (0..60)
            .map(|_| {
                probe(
                    v(
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                        rng.random_range(-6.0..6.0),
                    ),
                    rng.random_range(0.05..0.3),
                )
            })
            .collect();
        let range = 0.6;
        // The default path (one BVH pass for all spheres) and the fallback (one per sphere,
        // forced by a tiny candidate buffer) must both agree with brute force.
        for mut out in [
            QueryResults::new(64),
            QueryResults::with_candidate_capacity(64, 3),
        ] {
            let stats = set.query(&spheres, range, &mut out).unwrap();
            assert_eq!(stats.fallback, out.candidates.capacity() < MAX_CANDIDATES);
            assert_eq!(out.len(), 60);
            let mut total = 0;
            for (j, s) in spheres.iter().enumerate() {
                let mut brute: Vec<(f64, u32)> = (0..obstacles.len())
                    .filter_map(|k| {
                        let (delta, _) = set.sphere_distance(k, &s.center, s.radius).unwrap();
                        (delta < range).then_some((delta, k as u32))
                    })
                    .collect();
                brute.sort_by(|a, b| a.0.total_cmp(&b.0));
                total += brute.len();
                brute.truncate(MAX_HITS_PER_SPHERE);
                let got: Vec<(f64, u32)> = out
                    .sphere(j)
                    .iter()
                    .map(|h| (h.delta, h.obstacle))
                    .collect();
                assert_eq!(got, brute, "sphere {j}");
            }
            assert!(total > 30, "test too sparse: {total} pairs");
            assert_eq!(stats.in_range, total);
            assert!(stats.candidates >= total);
        }
    }

    #[test]
    fn bvh_of_ten_thousand_obstacles_keeps_the_traversal_stack_inline() {
        // parry's traversal stack holds 32 nodes inline: deeper trees would allocate.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let set = ObstacleSet::new(&random_obstacles(&mut rng, 10_000, 50.0)).unwrap();
        let depth = set.bvh_depth();
        assert!((14..=32).contains(&depth), "depth {depth}");
        assert_eq!(ObstacleSet::new(&[]).unwrap().bvh_depth(), 0);
    }

    #[test]
    fn crowded_sphere_keeps_the_eight_nearest_sorted() {
        // 20 small balls on a line at increasing distance from the probe.
        let obstacles: Vec<Obstacle> = (0..20)
            .map(|i| Obstacle::Sphere {
                center: v(0.5 + 0.04 * (19 - i) as f64, 0.0, 0.0),
                radius: 0.01,
            })
            .collect();
        let set = ObstacleSet::new(&obstacles).unwrap();
        let mut out = QueryResults::new(1);
        let stats = set
            .query(&[probe(Vector3::zeros(), 0.1)], 2.0, &mut out)
            .unwrap();
        let hits = out.sphere(0);
        assert_eq!(hits.len(), MAX_HITS_PER_SPHERE);
        assert_eq!(stats.in_range, 20);
        assert_eq!(stats.dropped, 12);
        assert_eq!(out.iter().next().unwrap().dropped(), 12);
        for (n, h) in hits.iter().enumerate() {
            // Nearest is obstacle 19 (x = 0.5): delta = 0.5 - 0.01 - 0.1.
            assert_eq!(h.obstacle, 19 - n as u32);
            assert!((h.delta - (0.39 + 0.04 * n as f64)).abs() < 1e-12);
        }
    }

    #[test]
    fn range_is_strict_and_empty_set_finds_nothing() {
        let set = ObstacleSet::new(&[Obstacle::Sphere {
            center: v(2.0, 0.0, 0.0),
            radius: 0.5,
        }])
        .unwrap();
        let mut out = QueryResults::new(2);
        // delta = 2 - 0.5 - 0.5 = 1.0.
        let s = [probe(Vector3::zeros(), 0.5)];
        set.query(&s, 1.0, &mut out).unwrap();
        assert!(out.sphere(0).is_empty());
        set.query(&s, 1.0 + 1e-9, &mut out).unwrap();
        assert_eq!(out.sphere(0).len(), 1);

        let empty = ObstacleSet::new(&[]).unwrap();
        assert!(empty.is_empty());
        let stats = empty.query(&s, 1.0, &mut out).unwrap();
        assert_eq!(stats, QueryStats::default());
        assert!(out.sphere(0).is_empty());
    }

    #[test]
    fn query_rejects_bad_input_without_panicking() {
        let set = ObstacleSet::new(&[]).unwrap();
        let mut out = QueryResults::new(1);
        let s = probe(Vector3::zeros(), 0.1);
        assert!(matches!(
            set.query(&[s, s], 1.0, &mut out),
            Err(InputError::Capacity {
                needed: 2,
                capacity: 1
            })
        ));
        assert!(matches!(
            set.query(&[s], f64::NAN, &mut out),
            Err(InputError::BadRange { .. })
        ));
        let nan = probe(v(f64::NAN, 0.0, 0.0), 0.1);
        assert!(set.query(&[nan], 1.0, &mut out).is_err());
    }

    fn default_geometry() -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vec<f64>) {
        let m = 8;
        let pb = (0..m)
            .map(|i| {
                let a = (45.0 * i as f64).to_radians();
                v(0.28 * a.cos(), 0.28 * a.sin(), 0.1)
            })
            .collect();
        let n = (0..m)
            .map(|i| {
                acts_model::direction_from_angles(
                    40f64.to_radians(),
                    (45.0 * i as f64).to_radians(),
                )
            })
            .collect();
        (pb, n, vec![2.0; m])
    }

    #[test]
    fn default_shapes_cover_the_payload_and_follow_the_cables() {
        let shapes = SystemShapes::default();
        assert_eq!(shapes.payload_count(), 4);
        assert_eq!(shapes.cable_count(), 6);
        assert_eq!(shapes.sphere_count(8), 52);
        // Every point of the 0.6 x 0.6 x 0.2 box lies in some payload sphere.
        let params = SystemShapesParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..2000 {
            let q = v(
                rng.random_range(-0.3..=0.3),
                rng.random_range(-0.3..=0.3),
                rng.random_range(-0.1..=0.1),
            );
            let inside = params
                .payload_centers
                .iter()
                .any(|c| (q - c).norm() <= params.payload_radius);
            assert!(inside, "{q} uncovered");
        }

        let (pb, n, rho) = default_geometry();
        let p = v(1.0, 2.0, 3.0);
        let r = acts_model::rotation_from_rpy(&v(0.1, -0.2, 0.3));
        let mut out = SystemSpheres::new();
        shapes.place(&p, &r, &pb, &n, &rho, &mut out).unwrap();
        let s = out.as_slice();
        assert_eq!(s.len(), 52);
        assert_eq!(out.cables(), 8);
        for (j, sp) in s[..4].iter().enumerate() {
            assert_eq!(sp.group, SphereGroup::Payload);
            assert!((sp.center - (p + r * params.payload_centers[j])).norm() < 1e-12);
        }
        for i in 0..8 {
            let b = p + r * pb[i];
            let a = b + n[i] * rho[i];
            let group = &s[4 + 6 * i..4 + 6 * (i + 1)];
            for (j, sp) in group[..5].iter().enumerate() {
                assert_eq!(sp.group, SphereGroup::Cable(i));
                assert!((sp.l - 2.0 * (j + 1) as f64 / 6.0).abs() < 1e-12);
                // On the segment B_i A_i at distance l_j from B_i.
                assert!(((sp.center - b).norm() - sp.l).abs() < 1e-12);
                assert!((sp.center - b).cross(&(a - b)).norm() < 1e-12);
                assert_eq!(sp.radius, 0.05);
            }
            assert_eq!(group[5].group, SphereGroup::Uav(i));
            assert!((group[5].center - a).norm() < 1e-12);
            assert_eq!(group[5].l, 2.0);
            assert_eq!(group[5].radius, 0.25);
        }
    }

    #[test]
    fn place_and_shapes_reject_bad_input() {
        let shapes = SystemShapes::default();
        let (pb, mut n, rho) = default_geometry();
        let mut out = SystemSpheres::new();
        let p = Vector3::zeros();
        let r = Matrix3::identity();
        assert!(matches!(
            shapes.place(&p, &r, &pb, &n[..7], &rho, &mut out),
            Err(InputError::LengthMismatch { what: "n", .. })
        ));
        n[3] *= 1.1;
        assert!(matches!(
            shapes.place(&p, &r, &pb, &n, &rho, &mut out),
            Err(InputError::NotUnitDirection { index: 3, .. })
        ));
        let bad = SystemShapesParams {
            cable_radius: -0.05,
            ..SystemShapesParams::default()
        };
        assert_eq!(SystemShapes::new(&bad).unwrap_err().field, "cable_radius");
        let bad = SystemShapesParams {
            cable_spheres: 17,
            ..SystemShapesParams::default()
        };
        assert_eq!(SystemShapes::new(&bad).unwrap_err().value, 17.0);
        let bad = SystemShapesParams {
            payload_centers: vec![],
            ..SystemShapesParams::default()
        };
        assert_eq!(
            SystemShapes::new(&bad).unwrap_err().field,
            "payload_centers.len"
        );
    }
}
