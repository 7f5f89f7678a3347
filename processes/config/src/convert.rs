//! Conversion of the scenario's obstacles to the runtime geometry of `acts-model`: coordinates
//! as given (m, world), the cuboid's yaw from degrees to radians.

use crate::Obstacle;

impl From<&Obstacle> for acts_model::Obstacle {
    fn from(o: &Obstacle) -> Self {
        match o {
            Obstacle::Cuboid {
                center,
                half_extents,
                yaw_deg,
            } => Self::Cuboid {
                center: (*center).into(),
                half_extents: (*half_extents).into(),
                yaw: yaw_deg.to_radians(),
            },
            Obstacle::Sphere { center, radius } => Self::Sphere {
                center: (*center).into(),
                radius: *radius,
            },
            Obstacle::Capsule { a, b, radius } => Self::Capsule {
                a: (*a).into(),
                b: (*b).into(),
                radius: *radius,
            },
            Obstacle::TriMesh { vertices, indices } => Self::TriMesh {
                vertices: vertices.clone(),
                indices: indices.clone(),
            },
        }
    }
}
