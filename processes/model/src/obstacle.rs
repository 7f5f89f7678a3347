//! Static obstacles of the environment, as every process sees them.
//!
//! World frame, z up, metres and radians. A [`Obstacle`] is plain geometry; each process builds
//! its own query structures from it (parry shapes, colliders). [`Obstacle::validate`] is the one
//! check of that geometry: an error names `obstacles[index].field`, the value and what it must
//! satisfy. [`MeshClass`] tells a closed (solid) triangle mesh from an open surface.

use std::collections::HashMap;

use nalgebra::Vector3;

/// A static obstacle in the world frame (m, rad).
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// Box rotated by `yaw` about world z.
    Cuboid {
        /// Centre (m).
        center: Vector3<f64>,
        /// Half extents along the box axes (m).
        half_extents: Vector3<f64>,
        /// Rotation about world z (rad, counter-clockwise seen from above).
        yaw: f64,
    },
    /// Ball.
    Sphere {
        /// Centre (m).
        center: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// All points within `radius` of the segment `a b` (a column when vertical).
    Capsule {
        /// First end of the axis (m).
        a: Vector3<f64>,
        /// Second end of the axis (m).
        b: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// Triangles (walls, columns, floors). A closed mesh (every edge shared by exactly two
    /// triangles, after merging equal vertices) is a solid, whatever its winding; an open mesh
    /// is a two-sided surface (see [`MeshClass`]).
    TriMesh {
        /// Vertices (m).
        vertices: Vec<[f64; 3]>,
        /// Triangles as indices into `vertices`.
        indices: Vec<[u32; 3]>,
    },
}

/// A bad obstacle: `obstacles[index].field = value` and what it must be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("obstacles[{index}].{field} = {value}: must be {requirement}")]
pub struct ObstacleError {
    /// Position of the obstacle in its list.
    pub index: usize,
    /// Field name, with the element for arrays (e.g. `half_extents[2]`, `indices[4][1]`).
    pub field: String,
    /// The rejected value.
    pub value: f64,
    /// What the field must satisfy.
    pub requirement: &'static str,
}

impl ObstacleError {
    /// Error for `obstacles[index].field` holding `value`.
    pub fn new(
        index: usize,
        field: impl Into<String>,
        value: f64,
        requirement: &'static str,
    ) -> Self {
        Self {
            index,
            field: field.into(),
            value,
            requirement,
        }
    }
}

/// Topology of a valid triangle mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshClass {
    /// Some edge is not shared by exactly two triangles (or the volume is zero): a two-sided
    /// surface, distances to it are unsigned.
    Open,
    /// Closed, triangles wound counter-clockwise seen from outside.
    ClosedOutward,
    /// Closed, wound the other way: flip every triangle to make it outward.
    ClosedInward,
}

/// Smallest twice-area of a triangle and smallest six-fold volume of a closed mesh (m^2, m^3).
const DEGENERATE: f64 = 1e-12;

fn check_point(index: usize, field: &str, v: &Vector3<f64>) -> Result<(), ObstacleError> {
    for (c, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(ObstacleError::new(
                index,
                format!("{field}[{c}]"),
                *x,
                "finite",
            ));
        }
    }
    Ok(())
}

fn check_positive(index: usize, field: String, x: f64) -> Result<(), ObstacleError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ObstacleError::new(index, field, x, "finite and > 0"))
    }
}

fn check_mesh(
    index: usize,
    vertices: &[[f64; 3]],
    indices: &[[u32; 3]],
) -> Result<(), ObstacleError> {
    if indices.is_empty() {
        return Err(ObstacleError::new(
            index,
            "indices.len",
            0.0,
            "at least one triangle",
        ));
    }
    for (v, p) in vertices.iter().enumerate() {
        for (c, x) in p.iter().enumerate() {
            if !x.is_finite() {
                return Err(ObstacleError::new(
                    index,
                    format!("vertices[{v}][{c}]"),
                    *x,
                    "finite",
                ));
            }
        }
    }
    for (t, tri) in indices.iter().enumerate() {
        for (c, &i) in tri.iter().enumerate() {
            if i as usize >= vertices.len() {
                return Err(ObstacleError::new(
                    index,
                    format!("indices[{t}][{c}]"),
                    f64::from(i),
                    "a vertex index",
                ));
            }
        }
        let [a, b, c] = tri.map(|i| Vector3::from(vertices[i as usize]));
        let area2 = (b - a).cross(&(c - a)).norm();
        if area2.is_nan() || area2 <= DEGENERATE {
            return Err(ObstacleError::new(
                index,
                format!("indices[{t}]"),
                0.5 * area2,
                "a triangle of non-zero area",
            ));
        }
    }
    Ok(())
}

impl Obstacle {
    /// Checks the geometry: finite coordinates, positive sizes, triangles of non-zero area
    /// indexing existing vertices. `index` names the obstacle in the error.
    pub fn validate(&self, index: usize) -> Result<(), ObstacleError> {
        match self {
            Obstacle::Cuboid {
                center,
                half_extents,
                yaw,
            } => {
                check_point(index, "center", center)?;
                for c in 0..3 {
                    check_positive(index, format!("half_extents[{c}]"), half_extents[c])?;
                }
                if !yaw.is_finite() {
                    return Err(ObstacleError::new(index, "yaw", *yaw, "finite"));
                }
                Ok(())
            }
            Obstacle::Sphere { center, radius } => {
                check_point(index, "center", center)?;
                check_positive(index, "radius".into(), *radius)
            }
            Obstacle::Capsule { a, b, radius } => {
                check_point(index, "a", a)?;
                check_point(index, "b", b)?;
                check_positive(index, "radius".into(), *radius)
            }
            Obstacle::TriMesh { vertices, indices } => check_mesh(index, vertices, indices),
        }
    }

    /// Validates every obstacle of a list, naming the first bad one by its position.
    pub fn validate_all(obstacles: &[Obstacle]) -> Result<(), ObstacleError> {
        obstacles
            .iter()
            .enumerate()
            .try_for_each(|(i, o)| o.validate(i))
    }
}

/// Closedness and winding of a mesh that passed [`Obstacle::validate`]; vertices are merged by
/// exact position.
pub fn classify_mesh(vertices: &[[f64; 3]], indices: &[[u32; 3]]) -> MeshClass {
    let mut volume6 = 0.0;
    for tri in indices {
        let [a, b, c] = tri.map(|i| Vector3::from(vertices[i as usize]));
        volume6 += a.dot(&b.cross(&c));
    }
    let mut canon: HashMap<[u64; 3], u32> = HashMap::new();
    let ids: Vec<u32> = vertices
        .iter()
        .map(|p| {
            let n = canon.len() as u32;
            *canon.entry(p.map(f64::to_bits)).or_insert(n)
        })
        .collect();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for tri in indices {
        let t = tri.map(|i| ids[i as usize]);
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let closed = edges.values().all(|&n| n == 2) && volume6.abs() > DEGENERATE;
    match (closed, volume6 < 0.0) {
        (false, _) => MeshClass::Open,
        (true, false) => MeshClass::ClosedOutward,
        (true, true) => MeshClass::ClosedInward,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit cube, outward winding.
    fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let v = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        (v, t)
    }

    #[test]
    fn cube_mesh_is_closed_and_its_flip_inward() {
        let (v, t) = cube();
        Obstacle::TriMesh {
            vertices: v.clone(),
            indices: t.clone(),
        }
        .validate(0)
        .unwrap();
        assert_eq!(classify_mesh(&v, &t), MeshClass::ClosedOutward);
        let flipped: Vec<_> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        assert_eq!(classify_mesh(&v, &flipped), MeshClass::ClosedInward);
        assert_eq!(classify_mesh(&v, &t[..11]), MeshClass::Open);
    }

    #[test]
    fn errors_name_the_obstacle_and_the_field() {
        let e = Obstacle::Sphere {
            center: Vector3::zeros(),
            radius: 0.0,
        }
        .validate(3)
        .unwrap_err();
        assert_eq!((e.index, e.field.as_str(), e.value), (3, "radius", 0.0));
        assert_eq!(
            e.to_string(),
            "obstacles[3].radius = 0: must be finite and > 0"
        );
    }
}
