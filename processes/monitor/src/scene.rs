//! The 3D scene of a plant state as a `foxglove.SceneUpdate` (Foxglove's 3D panel).
//!
//! World frame (`world`, z up, metres), colours as in the paper's Figs. 10 and 14: payload
//! yellow, cables red (grey when slack below tension_min, blue above tension_max), obstacles
//! brown, goal region magenta; UAVs dark grey with their clearance sphere, the reference pose as
//! a green ghost box, disturbance forces as cyan arrows (0.1 m per N, as in Fig. 18).

use acts_config::{Config, Obstacle};
use acts_outcome::geometry::Geometry;
use acts_shm_types::{PlantState, Reference};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
    TriangleListPrimitive, Vector3,
};
use nalgebra as na;

pub const FRAME: &str = "world";
/// Arrow length per newton of disturbance force (m/N).
const ARROW_M_PER_N: f64 = 0.1;
/// LinePrimitive type LINE_LIST: pairs of points.
const LINE_LIST: i32 = 2;

fn color(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn v3(v: &na::Vector3<f64>) -> Option<Vector3> {
    Some(Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    })
}

fn p3(v: &na::Vector3<f64>) -> Point3 {
    Point3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn pose(p: &na::Vector3<f64>, q: &na::UnitQuaternion<f64>) -> Option<Pose> {
    Some(Pose {
        position: v3(p),
        orientation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    })
}

/// Rotation taking `from` onto the direction of `to` (any axis when they are opposite).
fn rotation_onto(from: &na::Vector3<f64>, to: &na::Vector3<f64>) -> na::UnitQuaternion<f64> {
    na::UnitQuaternion::rotation_between(from, to).unwrap_or_else(|| {
        let axis = if from.x.abs() < 0.9 {
            na::Vector3::x_axis()
        } else {
            na::Vector3::y_axis()
        };
        na::UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI)
    })
}

/// Builds scene updates for one session (static parts prepared once).
#[derive(Debug, Clone)]
pub struct SceneBuilder {
    geometry: Geometry,
    tension_min: f64,
    tension_max: f64,
    obstacles: SceneEntity,
    goal: Option<SceneEntity>,
}

impl SceneBuilder {
    pub fn new(cfg: &Config) -> Self {
        let mut obstacles = SceneEntity {
            frame_id: FRAME.into(),
            id: "obstacles".into(),
            ..Default::default()
        };
        let brown = color(0.55, 0.35, 0.2, 1.0);
        for o in &cfg.obstacles {
            match o {
                Obstacle::Cuboid {
                    center,
                    half_extents,
                    yaw_deg,
                } => obstacles.cubes.push(CubePrimitive {
                    pose: pose(
                        &na::Vector3::from(*center),
                        &na::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians()),
                    ),
                    size: v3(&(na::Vector3::from(*half_extents) * 2.0)),
                    color: brown,
                }),
                Obstacle::Sphere { center, radius } => obstacles.spheres.push(SpherePrimitive {
                    pose: pose(&na::Vector3::from(*center), &na::UnitQuaternion::identity()),
                    size: v3(&na::Vector3::repeat(2.0 * radius)),
                    color: brown,
                }),
                Obstacle::Capsule { a, b, radius } => {
                    let (a, b) = (na::Vector3::from(*a), na::Vector3::from(*b));
                    let axis = b - a;
                    let q = rotation_onto(&na::Vector3::z(), &axis);
                    obstacles.cylinders.push(CylinderPrimitive {
                        pose: pose(&((a + b) / 2.0), &q),
                        size: v3(&na::Vector3::new(2.0 * radius, 2.0 * radius, axis.norm())),
                        bottom_scale: 1.0,
                        top_scale: 1.0,
                        color: brown,
                    });
                    for c in [a, b] {
                        obstacles.spheres.push(SpherePrimitive {
                            pose: pose(&c, &na::UnitQuaternion::identity()),
                            size: v3(&na::Vector3::repeat(2.0 * radius)),
                            color: brown,
                        });
                    }
                }
                Obstacle::TriMesh { vertices, indices } => {
                    let points = indices
                        .iter()
                        .filter_map(|t| {
                            let v = t.map(|i| vertices.get(i as usize));
                            Some([v[0]?, v[1]?, v[2]?])
                        })
                        .flatten()
                        .map(|v| p3(&na::Vector3::from(*v)))
                        .collect();
                    obstacles.triangles.push(TriangleListPrimitive {
                        pose: pose(&na::Vector3::zeros(), &na::UnitQuaternion::identity()),
                        points,
                        color: brown,
                        ..Default::default()
                    });
                }
            }
        }
        let g = &cfg.goal;
        let goal = g.position.map(|c| {
            let rot = g.rpy_deg.map_or(na::UnitQuaternion::identity(), |r| {
                na::UnitQuaternion::from_euler_angles(
                    r[0].to_radians(),
                    r[1].to_radians(),
                    r[2].to_radians(),
                )
            });
            SceneEntity {
                frame_id: FRAME.into(),
                id: "goal".into(),
                cubes: vec![CubePrimitive {
                    pose: pose(&na::Vector3::from(c), &rot),
                    size: v3(&(na::Vector3::from(g.half_extents) * 2.0)),
                    color: color(1.0, 0.0, 1.0, 0.3),
                }],
                ..Default::default()
            }
        });
        Self {
            geometry: Geometry::from_config(cfg),
            tension_min: cfg.limits.tension_min,
            tension_max: cfg.limits.tension_max,
            obstacles,
            goal,
        }
    }

    /// The scene of ground truth `s` (and the latest reference), stamped `log_time_ns`.
    pub fn update(&self, s: &PlantState, r: Option<&Reference>, log_time_ns: u64) -> SceneUpdate {
        let g = &self.geometry;
        let stamp = Some(Timestamp::new(
            (log_time_ns / 1_000_000_000) as u32,
            (log_time_ns % 1_000_000_000) as u32,
        ));
        let entity = |id: &str| SceneEntity {
            timestamp: stamp,
            frame_id: FRAME.into(),
            id: id.into(),
            ..Default::default()
        };
        let m = (s.count as usize).min(g.count);
        let pose_w = g.pose(&s.truth);
        let size = v3(&na::Vector3::from(g.payload_size));

        let mut payload = entity("payload");
        payload.cubes.push(CubePrimitive {
            pose: pose(&pose_w.payload, &pose_w.payload_rotation),
            size,
            color: color(1.0, 0.85, 0.0, 1.0),
        });
        payload.texts.push(TextPrimitive {
            pose: pose(
                &(pose_w.payload + na::Vector3::new(0.0, 0.0, 0.6)),
                &na::UnitQuaternion::identity(),
            ),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: color(1.0, 1.0, 1.0, 1.0),
            text: format!("t = {:.2} s", s.time_s),
        });

        let mut cables = entity("cables");
        let mut lines = LinePrimitive {
            r#type: LINE_LIST,
            pose: pose(&na::Vector3::zeros(), &na::UnitQuaternion::identity()),
            thickness: 0.02,
            scale_invariant: false,
            color: color(0.85, 0.1, 0.1, 1.0),
            ..Default::default()
        };
        let mut uavs = entity("uavs");
        for i in 0..m {
            lines.points.push(p3(&pose_w.attachment[i]));
            lines.points.push(p3(&pose_w.anchor[i]));
            let t = s.truth.tension[i];
            let c = if t < self.tension_min {
                Color {
                    r: 0.6,
                    g: 0.6,
                    b: 0.6,
                    a: 1.0,
                }
            } else if t > self.tension_max {
                Color {
                    r: 0.1,
                    g: 0.3,
                    b: 1.0,
                    a: 1.0,
                }
            } else {
                Color {
                    r: 0.85,
                    g: 0.1,
                    b: 0.1,
                    a: 1.0,
                }
            };
            lines.colors.extend([c, c]);
            uavs.cubes.push(CubePrimitive {
                pose: pose(&pose_w.uav[i], &pose_w.uav_rotation[i]),
                size: v3(&na::Vector3::new(0.35, 0.35, 0.06)),
                color: color(0.15, 0.15, 0.15, 1.0),
            });
            uavs.spheres.push(SpherePrimitive {
                pose: pose(&pose_w.uav[i], &na::UnitQuaternion::identity()),
                size: v3(&na::Vector3::repeat(2.0 * g.uav_radius)),
                color: color(0.3, 0.3, 0.35, 0.15),
            });
        }
        cables.lines.push(lines);

        let mut disturbances = entity("disturbances");
        let mut arrow = |at: na::Vector3<f64>, f: na::Vector3<f64>| {
            let len = f.norm() * ARROW_M_PER_N;
            if len > 1e-3 {
                disturbances.arrows.push(ArrowPrimitive {
                    pose: pose(&at, &rotation_onto(&na::Vector3::x(), &f)),
                    shaft_length: (len - 0.08).max(0.02),
                    shaft_diameter: 0.03,
                    head_length: 0.08,
                    head_diameter: 0.07,
                    color: color(0.0, 0.9, 0.9, 1.0),
                });
            }
        };
        arrow(pose_w.payload, na::Vector3::from(s.disturbance_payload));
        for i in 0..m {
            arrow(pose_w.uav[i], na::Vector3::from(s.disturbance_uav[i]));
        }

        let mut entities = vec![payload, cables, uavs, disturbances];
        if let Some(r) = r {
            let mut ghost = entity("reference");
            ghost.cubes.push(CubePrimitive {
                pose: pose(
                    &na::Vector3::from(r.position),
                    &na::UnitQuaternion::from_euler_angles(r.rpy[0], r.rpy[1], r.rpy[2]),
                ),
                size,
                color: color(0.1, 0.8, 0.2, 0.25),
            });
            entities.push(ghost);
        }
        let mut obstacles = self.obstacles.clone();
        obstacles.timestamp = stamp;
        entities.push(obstacles);
        if let Some(goal) = &self.goal {
            let mut goal = goal.clone();
            goal.timestamp = stamp;
            entities.push(goal);
        }
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_has_one_cable_segment_per_uav_and_the_static_bodies() {
        let mut cfg = Config::default();
        cfg.obstacles.push(Obstacle::Capsule {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 2.0],
            radius: 0.2,
        });
        cfg.obstacles.push(Obstacle::TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            indices: vec![[0, 1, 2], [0, 1, 9]],
        });
        cfg.goal.position = Some([1.0, 2.0, 3.0]);
        cfg.goal.half_extents = [0.5, 0.5, 0.5];
        let b = SceneBuilder::new(&cfg);
        let mut s = PlantState {
            count: 8,
            time_s: 1.5,
            ..Default::default()
        };
        s.truth.payload_orientation = [1.0, 0.0, 0.0, 0.0];
        s.truth.tension[..8].copy_from_slice(&[0.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 46.0]);
        s.disturbance_payload = [5.0, 0.0, 0.0];
        let u = b.update(&s, Some(&Reference::default()), 1_500_000_000);
        let get = |id: &str| u.entities.iter().find(|e| e.id == id).unwrap();
        let cables = &get("cables").lines[0];
        assert_eq!(cables.points.len(), 16);
        assert_eq!(cables.colors.len(), 16);
        // Slack cable grey, over-tensioned cable blue, the others red.
        assert_eq!(cables.colors[0].r, 0.6);
        assert_eq!(cables.colors[14].b, 1.0);
        assert_eq!(cables.colors[2].r, 0.85);
        assert_eq!(get("uavs").cubes.len(), 8);
        // A capsule is a cylinder between two spheres, 2 m long.
        let obs = get("obstacles");
        assert_eq!(obs.cylinders.len(), 1);
        assert!((obs.cylinders[0].size.unwrap().z - 2.0).abs() < 1e-12);
        assert_eq!(obs.spheres.len(), 2);
        // The triangle with a vertex index out of range is left out.
        assert_eq!(obs.triangles[0].points.len(), 3);
        assert_eq!(get("goal").cubes[0].size.unwrap().x, 1.0);
        // 5 N on the payload: one 0.5 m cyan arrow along +x.
        let arrows = &get("disturbances").arrows;
        assert_eq!(arrows.len(), 1);
        assert!((arrows[0].shaft_length + arrows[0].head_length - 0.5).abs() < 1e-12);
        assert_eq!(get("payload").timestamp.unwrap().sec(), 1);
        assert!(u.entities.iter().any(|e| e.id == "reference"));
    }
}
