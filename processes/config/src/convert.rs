//! Conversions of the scenario to the runtime types of `acts-model`, each in one place:
//! obstacles (coordinates as given, m, world; the cuboid's yaw from degrees to radians) and the
//! desired formation (its first `MAX_CABLES` cables; angles in radians, payload frame).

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

impl From<&crate::Formation> for acts_model::Formation {
    fn from(f: &crate::Formation) -> Self {
        Self::from_cables((0..f.count()).map(|i| acts_model::FormationCable {
            attachment: f.attachments[i].into(),
            length: f.cable_length_of(i),
            elevation: f.elevation_of(i),
            azimuth: f.azimuth_of(i),
        }))
    }
}
