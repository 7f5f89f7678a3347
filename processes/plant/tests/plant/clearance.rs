//! Clearance: known distances of the payload box, cable segments and UAV spheres to obstacles;
//! physical contact with the obstacles.

use crate::common;

use acts_plant::{
    Actuation, CableParams, ExternalForces, InitialState, Obstacle, ObstacleSet, Plant,
    PlantParams, UavInitial,
};
use nalgebra::{UnitQuaternion, Vector3};

/// Wall: 0.2 m thick, face at x = `face`, 4 m x 4 m.
fn wall(face: f64) -> Obstacle {
    Obstacle::Cuboid {
        center: Vector3::new(face + 0.1, 0.0, 0.0),
        half_extents: Vector3::new(0.1, 2.0, 2.0),
        yaw: 0.0,
    }
}

/// m = 1: payload 0.6 x 0.6 x 0.2 at the origin, cable straight up from (0, 0, 0.1) to the
/// anchor at (0, 0, 1.1), UAV CoM at (0, 0, 1.15).
fn plant_with(obstacles: Vec<Obstacle>, yaw: f64) -> Plant {
    let mut p: PlantParams = common::params();
    p.cables = vec![CableParams {
        attachment: Vector3::new(0.0, 0.0, 0.1),
        length: 1.0,
    }];
    p.obstacles = obstacles;
    let mut init = InitialState {
        payload_orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        ..InitialState::default()
    };
    init.uav[0] = UavInitial {
        position: Vector3::new(0.0, 0.0, 1.15),
        ..UavInitial::default()
    };
    Plant::new(p, &init).unwrap()
}

#[test]
fn box_near_a_wall() {
    // Box face at x = 0.3, wall face at x = 0.9.
    let c = plant_with(vec![wall(0.9)], 0.0).clearance();
    assert!((c.payload - 0.6).abs() < 1e-9, "{}", c.payload);
    // The cable (x = 0) is 0.9 m away, the UAV sphere (r = 0.25) 0.65 m.
    assert!((c.cable[0] - 0.9).abs() < 1e-9);
    assert!((c.uav[0] - 0.65).abs() < 1e-9);
    assert!((c.min - 0.6).abs() < 1e-9);
    assert!(!c.collision);
    // Yawed 45 deg, a vertical edge points at the wall: 0.3 sqrt 2 from the centre.
    let c = plant_with(vec![wall(0.9)], 45f64.to_radians()).clearance();
    assert!(
        (c.payload - (0.9 - 0.3 * 2f64.sqrt())).abs() < 1e-9,
        "{}",
        c.payload
    );
    // Wall moved into the box: contact.
    let c = plant_with(vec![wall(0.25)], 0.0).clearance();
    assert_eq!(c.payload, 0.0);
    assert!(c.collision);
}

#[test]
fn spheres_and_capsules() {
    // Sphere of radius 0.1 at (0.5, 0, 0.6): 0.4 m from the cable (segment on the z axis
    // from z = 0.1 to 1.1) and its UAV sphere is sqrt(0.25 + 0.3025) - 0.35 away.
    let sphere = Obstacle::Sphere {
        center: Vector3::new(0.5, 0.0, 0.6),
        radius: 0.1,
    };
    let c = plant_with(vec![sphere.clone()], 0.0).clearance();
    assert!((c.cable[0] - 0.4).abs() < 1e-9, "{}", c.cable[0]);
    assert!((c.uav[0] - ((0.25f64 + 0.55 * 0.55).sqrt() - 0.35)).abs() < 1e-9);
    // Horizontal capsule of radius 0.05 along y at x = -1, z = 1.15: 0.7 m from the UAV sphere.
    let capsule = Obstacle::Capsule {
        a: Vector3::new(-1.0, -1.0, 1.15),
        b: Vector3::new(-1.0, 1.0, 1.15),
        radius: 0.05,
    };
    let c = plant_with(vec![capsule.clone()], 0.0).clearance();
    assert!((c.uav[0] - 0.7).abs() < 1e-9, "{}", c.uav[0]);
    // Cable top (0, 0, 1.1) to the axis point (-1, 0, 1.15), minus the radius.
    assert!((c.cable[0] - (1.0025f64.sqrt() - 0.05)).abs() < 1e-9);
    // Nearest of several obstacles wins.
    let c = plant_with(vec![capsule, sphere, wall(0.9)], 0.0).clearance();
    assert!((c.cable[0] - 0.4).abs() < 1e-9);
    // The sphere is nearer to the box's top edge (0.3, y, 0.1) than the wall (0.6).
    assert!(
        (c.payload - ((0.04f64 + 0.25).sqrt() - 0.1)).abs() < 1e-9,
        "{}",
        c.payload
    );
    assert!((c.min - c.cable[0].min(c.payload).min(c.uav[0])).abs() < 1e-15);
}

#[test]
fn no_obstacles_means_infinite_clearance() {
    let c = plant_with(vec![], 0.0).clearance();
    assert_eq!(c.min, f64::INFINITY);
    assert!(!c.collision);
    let set = ObstacleSet::new(&[]).unwrap();
    assert!(set.is_empty());
}

/// With `physical_obstacles`, a payload pushed into a wall stops at it: contact is physical.
#[test]
fn payload_is_stopped_by_a_wall() {
    let mut p: PlantParams = common::params();
    p.cables = vec![CableParams {
        attachment: Vector3::new(0.0, 0.0, 0.1),
        length: 1.0,
    }];
    // Wall face 0.2 m beside the box.
    p.obstacles = vec![Obstacle::Cuboid {
        center: Vector3::new(0.6, 0.0, 1.0),
        half_extents: Vector3::new(0.1, 2.0, 2.0),
        yaw: 0.0,
    }];
    let mut init = InitialState {
        payload_position: Vector3::new(0.0, 0.0, 1.0),
        ..InitialState::default()
    };
    init.uav[0].position = Vector3::new(0.0, 0.0, 2.15);
    let half = Vector3::new(0.3, 0.3, 0.1);
    let run = |physical: bool| {
        let mut p = p.clone();
        p.physical_obstacles = physical;
        let mut plant = Plant::new(p, &init).unwrap();
        plant.set_uav_pinned(0, true).unwrap();
        let mut e = ExternalForces::zero();
        e.payload = Vector3::new(10.0, 0.0, 0.0);
        let mut touched = false;
        for _ in 0..3000 {
            plant.step(&Actuation::default(), &e).unwrap();
            touched |= plant.clearance().collision;
        }
        // Front-most point of the (tilted) box.
        let s = plant.state();
        let mut front = f64::MIN;
        for corner in [-1.0, 1.0].iter().flat_map(|&a| {
            [-1.0, 1.0]
                .iter()
                .flat_map(move |&b| [-1.0, 1.0].map(move |c| Vector3::new(a, b, c)))
        }) {
            let x = (s.payload.position + s.payload.orientation * corner.component_mul(&half)).x;
            front = front.max(x);
        }
        (front, plant.clearance(), touched)
    };
    let (front, c, touched) = run(true);
    assert!(touched);
    // The box rests against the wall face at x = 0.5, penetrating by a few mm at most.
    assert!((front - 0.5).abs() < 5e-3, "front = {front}");
    assert!(c.payload < 5e-3);
    // Without physical obstacles it swings through the wall.
    let (front, _, _) = run(false);
    assert!(front > 0.6, "front = {front}");
}

/// A floor given as a triangle mesh: a sphere 1 m above it is 1 m - r away, and a mesh with an
/// index past its vertices is rejected naming the triangle.
#[test]
fn triangle_mesh_floor_distance() {
    let floor = Obstacle::TriMesh {
        vertices: vec![
            [-50.0, -50.0, 0.0],
            [50.0, -50.0, 0.0],
            [50.0, 50.0, 0.0],
            [-50.0, 50.0, 0.0],
        ],
        indices: vec![[0, 1, 2], [0, 2, 3]],
    };
    let set = ObstacleSet::new(std::slice::from_ref(&floor)).unwrap();
    let d = set.sphere_distance(&Vector3::new(1.0, 2.0, 1.0), 0.25);
    assert!((d - 0.75).abs() < 1e-9, "{d}");
    let bad = Obstacle::TriMesh {
        vertices: vec![[0.0; 3]; 3],
        indices: vec![[0, 1, 3]],
    };
    let e = ObstacleSet::new(&[bad]).unwrap_err().to_string();
    assert!(e.contains("obstacles[0].indices[0]"), "{e}");
}

#[test]
fn each_obstacle_gets_its_own_clearance() {
    // A wall 0.6 m from the box (0.9 from the cable, 0.65 from the UAV) and a sphere nearer
    // to all three: the overall minimum is the sphere's, and each keeps its own figures.
    let sphere = Obstacle::Sphere {
        center: Vector3::new(-0.5, 0.0, 0.6),
        radius: 0.1,
    };
    let c = plant_with(vec![wall(0.9), sphere], 0.0).clearance();
    let [wall_c, sphere_c] = [c.per_obstacle[0], c.per_obstacle[1]];
    assert!((wall_c[0] - 0.6).abs() < 1e-9, "{wall_c:?}");
    assert!((wall_c[1] - 0.9).abs() < 1e-9, "{wall_c:?}");
    assert!((wall_c[2] - 0.65).abs() < 1e-9, "{wall_c:?}");
    // Cable on the z axis: 0.5 - 0.1; box edge (-0.3, 0.1): |(0.2, 0.5)| - 0.1; UAV sphere at
    // (0, 0, 1.15): |(0.5, 0.55)| - 0.35.
    assert!((sphere_c[1] - 0.4).abs() < 1e-9, "{sphere_c:?}");
    assert!(
        (sphere_c[0] - (0.29f64.sqrt() - 0.1)).abs() < 1e-9,
        "{sphere_c:?}"
    );
    assert!(
        (sphere_c[2] - (0.5525f64.sqrt() - 0.35)).abs() < 1e-9,
        "{sphere_c:?}"
    );
    assert!((c.min - sphere_c[2]).abs() < 1e-12);
    // No third obstacle.
    assert!(c.per_obstacle[2].iter().all(|d| d.is_infinite()));
}

/// A start pose inside an obstacle, or within the clearance mark of one, is refused at
/// start-up with the part and the obstacle named (the session would begin in a collision).
#[test]
fn a_start_pose_in_an_obstacle_is_refused_naming_it() {
    use acts_kit::Mode;
    use acts_kit::task::{Context, Task};
    use acts_plant::task::PlantTask;
    let base = acts_config::Config::default();
    let p = base.initial.position;
    let start = |cfg: &acts_config::Config| {
        let ctx = Context {
            config: cfg,
            mode: Mode::Lockstep,
            ticks: 1,
            rejoin: false,
            side: acts_shm_types::topology::Side::All,
        };
        PlantTask::new(&ctx).err().map(|e| e.to_string())
    };
    assert_eq!(start(&base), None, "the default start is clear");
    // So is every shipped scenario's.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    for f in std::fs::read_dir(&dir).unwrap().flatten() {
        if f.path().extension().is_some_and(|x| x == "toml") {
            let cfg = acts_config::Config::load(&f.path()).unwrap();
            assert_eq!(start(&cfg), None, "{}", f.path().display());
        }
    }
    // A sphere where the payload starts, after a far one: obstacles[1] is named.
    let mut cfg = base.clone();
    for c in [[p[0] + 50.0, p[1], p[2]], p] {
        cfg.obstacles.push(acts_config::Obstacle::Sphere {
            center: c,
            radius: 0.3,
        });
    }
    let e = start(&cfg).expect("refused");
    assert!(
        e.contains("the payload") && e.contains("obstacles[1] (sphere)") && e.contains("inside"),
        "{e}"
    );
    // Clear of it by 0.2 m, but the marks ask for 0.3 m.
    let mut cfg = base.clone();
    cfg.obstacles.push(acts_config::Obstacle::Sphere {
        center: [p[0], p[1], p[2] - 0.1 - 0.2 - 0.5],
        radius: 0.5,
    });
    cfg.marks.min_clearance_m = Some(0.3);
    let e = start(&cfg).expect("refused");
    assert!(e.contains("marks.min_clearance_m = 0.3"), "{e}");
    cfg.marks.min_clearance_m = Some(0.1);
    assert_eq!(start(&cfg), None);
}
