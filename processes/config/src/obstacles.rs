//! `[[obstacles]]`: static obstacles in the world frame, as the file spells them (`shape = ...`).
//!
//! The generator keeps the system clear of them, the plant measures the clearance to them and
//! makes them solid; each converts this shape into its own. Lengths in m, yaw in deg. Counts are
//! bounded ([`MAX_OBSTACLES`], [`MAX_MESH_VERTICES`], [`MAX_MESH_TRIANGLES`]) because every
//! obstacle is queried at every physics step.

use crate::error::{Check, all_finite, all_positive, count_at_most, finite, invalid, positive};
use serde::{Deserialize, Serialize};

/// Most obstacles in one scenario.
pub const MAX_OBSTACLES: usize = 256;
/// Most vertices over all triangle meshes of a scenario.
pub const MAX_MESH_VERTICES: usize = 65_536;
/// Most triangles over all triangle meshes of a scenario.
pub const MAX_MESH_TRIANGLES: usize = 131_072;

/// Static obstacle (world frame).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "snake_case")]
pub enum Obstacle {
    Cuboid {
        center: [f64; 3],
        half_extents: [f64; 3],
        #[serde(default)]
        yaw_deg: f64,
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
    /// Triangle mesh (walls, floors, terrain): vertices (m) and triangles as vertex indices.
    /// A closed mesh is a solid; an open one a two-sided surface.
    TriMesh {
        vertices: Vec<[f64; 3]>,
        indices: Vec<[u32; 3]>,
    },
}

impl Obstacle {
    /// The shape's name as the config spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            Obstacle::Cuboid { .. } => "cuboid",
            Obstacle::Sphere { .. } => "sphere",
            Obstacle::Capsule { .. } => "capsule",
            Obstacle::TriMesh { .. } => "tri_mesh",
        }
    }

    /// `f` is the obstacle's path, `obstacles[i]`.
    pub fn validate(&self, f: &str) -> Check {
        match self {
            Obstacle::Cuboid {
                center,
                half_extents,
                yaw_deg,
            } => {
                all_finite(&format!("{f}.center"), center)?;
                all_positive(&format!("{f}.half_extents"), half_extents)?;
                finite(&format!("{f}.yaw_deg"), *yaw_deg)
            }
            Obstacle::Sphere { center, radius } => {
                all_finite(&format!("{f}.center"), center)?;
                positive(&format!("{f}.radius"), *radius)
            }
            Obstacle::Capsule { a, b, radius } => {
                all_finite(&format!("{f}.a"), a)?;
                all_finite(&format!("{f}.b"), b)?;
                positive(&format!("{f}.radius"), *radius)
            }
            Obstacle::TriMesh { vertices, indices } => {
                count_at_most(
                    &format!("{f}.vertices"),
                    vertices.len(),
                    MAX_MESH_VERTICES,
                    "vertices",
                )?;
                count_at_most(
                    &format!("{f}.indices"),
                    indices.len(),
                    MAX_MESH_TRIANGLES,
                    "triangles",
                )?;
                for (k, v) in vertices.iter().enumerate() {
                    all_finite(&format!("{f}.vertices[{k}]"), v)?;
                }
                if indices.is_empty() {
                    return Err(invalid(format!("{f}.indices"), "[]", "no triangle given"));
                }
                for (k, t) in indices.iter().enumerate() {
                    if let Some(bad) = t.iter().find(|&&i| i as usize >= vertices.len()) {
                        return Err(invalid(
                            format!("{f}.indices[{k}]"),
                            bad,
                            format!("is not a vertex index (0..{})", vertices.len()),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

/// Every obstacle, their number and the mesh sizes summed over the scenario.
pub fn validate(obstacles: &[Obstacle]) -> Check {
    count_at_most("obstacles", obstacles.len(), MAX_OBSTACLES, "obstacles")?;
    let (mut vertices, mut triangles) = (0, 0);
    for (i, o) in obstacles.iter().enumerate() {
        let f = format!("obstacles[{i}]");
        o.validate(&f)?;
        if let Obstacle::TriMesh {
            vertices: v,
            indices: t,
        } = o
        {
            vertices += v.len();
            triangles += t.len();
            for (name, total, max, what) in [
                ("vertices", vertices, MAX_MESH_VERTICES, "vertices"),
                ("indices", triangles, MAX_MESH_TRIANGLES, "triangles"),
            ] {
                if total > max {
                    return Err(invalid(
                        format!("{f}.{name}"),
                        format!("{total} {what} in all meshes"),
                        format!("more than the {max} allowed"),
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(vertices: usize, triangles: usize) -> Obstacle {
        Obstacle::TriMesh {
            vertices: vec![[0.0; 3]; vertices],
            indices: vec![[0, 1, 2]; triangles],
        }
    }

    #[test]
    fn counts_are_bounded() {
        let s = Obstacle::Sphere {
            center: [0.0; 3],
            radius: 1.0,
        };
        validate(&vec![s.clone(); MAX_OBSTACLES]).unwrap();
        let e = validate(&vec![s; MAX_OBSTACLES + 1]).unwrap_err();
        assert_eq!(e.field(), Some("obstacles"));
        assert!(e.to_string().contains("257 obstacles"), "{e}");

        validate(&[mesh(MAX_MESH_VERTICES, 1)]).unwrap();
        let e = validate(&[mesh(MAX_MESH_VERTICES + 1, 1)]).unwrap_err();
        assert_eq!(e.field(), Some("obstacles[0].vertices"));
        assert!(e.to_string().contains("65537"), "{e}");
        let e = validate(&[mesh(3, MAX_MESH_TRIANGLES + 1)]).unwrap_err();
        assert_eq!(e.field(), Some("obstacles[0].indices"));

        // Each mesh fits, together they do not.
        let half = MAX_MESH_TRIANGLES / 2 + 1;
        let e = validate(&[mesh(3, half), mesh(3, half)]).unwrap_err();
        assert_eq!(e.field(), Some("obstacles[1].indices"));
        assert!(e.to_string().contains("in all meshes"), "{e}");
    }
}
