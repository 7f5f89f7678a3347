//! Two identical runs are bit-identical (rapier single-threaded, seeded noise).

use crate::common;

use acts_plant::{
    Actuation, DisturbanceSchedule, Obstacle, PaperScheduleParams, Plant, PlantParams, SensorParams,
};
use nalgebra::Vector3;

fn run(p: &PlantParams, steps: usize) -> Vec<(acts_plant::PlantState, acts_plant::MeasuredState)> {
    let init = common::symmetric_init(p);
    let mut plant = Plant::new(p.clone(), &init).unwrap();
    let sched = DisturbanceSchedule::paper_d1_d4(
        p.m(),
        &PaperScheduleParams {
            start: 0.1,
            phase_duration: 0.4,
            gap: 0.1,
            seed: 11,
            ..PaperScheduleParams::default()
        },
    )
    .unwrap();
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = plant.time();
        // Open-loop inputs that exercise thrust and all torque axes.
        let mut a = Actuation::default();
        for i in 0..p.m() {
            let ph = k as f64 * 1e-3 + i as f64;
            a.uav[i].thrust = 9.0 + 0.5 * ph.sin();
            a.uav[i].torque = Vector3::new(1e-4 * ph.cos(), -1e-4 * ph.sin(), 5e-5);
        }
        plant.step(&a, &sched.forces_at(t)).unwrap();
        out.push((*plant.state(), plant.measure()));
    }
    out
}

#[test]
fn identical_runs_are_bit_identical() {
    let mut p = common::params();
    p.sensor = SensorParams {
        seed: 42,
        ..SensorParams::default()
    };
    // A wall the formation drifts toward: contacts are in the loop too.
    p.obstacles.push(Obstacle::Cuboid {
        center: Vector3::new(1.6, 0.0, 2.5),
        half_extents: Vector3::new(0.1, 3.0, 3.0),
        yaw: 0.0,
    });
    let a = run(&p, 2500);
    let b = run(&p, 2500);
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.0, y.0, "truth differs at step {k}");
        assert_eq!(x.1, y.1, "measurement differs at step {k}");
        assert_eq!(
            x.0.payload.position.x.to_bits(),
            y.0.payload.position.x.to_bits()
        );
        assert_eq!(
            x.0.cable[5].tension.to_bits(),
            y.0.cable[5].tension.to_bits()
        );
    }
    // The runs did something: the payload moved and the noise is there.
    let last = &a[a.len() - 1];
    assert!((last.0.payload.position - Vector3::new(0.0, 0.0, 2.0)).norm() > 1e-3);
    assert_ne!(last.0.payload.position, last.1.payload.position);
    // Another sensor seed changes the measurement, not the truth.
    p.sensor.seed = 43;
    let c = run(&p, 200);
    assert_eq!(c[199].0, a[199].0);
    assert_ne!(c[199].1, a[199].1);
}
