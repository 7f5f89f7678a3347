//! Parameter and input validation: errors name the field and the value; rejected steps leave
//! the state unchanged.

use crate::common;

use acts_plant::{
    Actuation, CableParams, ExternalForces, InputChannel, Obstacle, Plant, PlantError, PlantParams,
    StepError,
};
use nalgebra::Vector3;

fn field_of(p: PlantParams) -> String {
    let init = common::symmetric_init(&PlantParams::default());
    match Plant::new(p, &init) {
        Err(PlantError::InvalidParam { field, .. }) => field,
        other => panic!("expected InvalidParam, got {other:?}"),
    }
}

#[test]
fn bad_parameters_name_their_field() {
    let mut p = common::params();
    p.payload.mass = -1.5;
    assert_eq!(field_of(p), "payload.mass");

    let mut p = common::params();
    p.uav.inertia.y = f64::NAN;
    assert_eq!(field_of(p), "uav.inertia.y");

    let mut p = common::params();
    p.uav.inertia = Vector3::new(0.001, 0.001, 0.01);
    assert_eq!(field_of(p), "uav.inertia");

    let mut p = common::params();
    p.cables = CableParams::ring(17, 0.3, 0.1, 1.0);
    assert_eq!(field_of(p), "cables.len");

    let mut p = common::params();
    p.cables.clear();
    assert_eq!(field_of(p), "cables.len");

    let mut p = common::params();
    p.cables[6].length = 0.0;
    assert_eq!(field_of(p), "cables[6].length");

    let mut p = common::params();
    p.solver.dt = 0.0;
    assert_eq!(field_of(p), "solver.dt");

    let mut p = common::params();
    p.solver.substeps = 0;
    assert_eq!(field_of(p), "solver.substeps");

    let mut p = common::params();
    p.uav.thrust_max = f64::INFINITY;
    assert_eq!(field_of(p), "uav.thrust_max");

    let mut p = common::params();
    p.sensor.tension = -0.1;
    assert_eq!(field_of(p), "sensor.tension");

    let mut p = common::params();
    p.obstacles.push(Obstacle::Sphere {
        center: Vector3::zeros(),
        radius: 0.0,
    });
    assert_eq!(field_of(p), "obstacles[0].radius");

    // The message carries field and value.
    let mut p = common::params();
    p.payload.size.z = -0.2;
    let init = common::symmetric_init(&PlantParams::default());
    let msg = Plant::new(p, &init).unwrap_err().to_string();
    assert!(
        msg.contains("payload.size.z") && msg.contains("-0.2"),
        "{msg}"
    );
}

#[test]
fn initial_overstretch_names_the_cable() {
    let p = common::params();
    let mut init = common::symmetric_init(&p);
    let n = |init: &acts_plant::InitialState| {
        let b = init.payload_position + p.cables[5].attachment;
        (init.uav[5].position + p.uav.anchor_offset - b).normalize()
    };
    let dir = n(&init);
    // 0.5 mm too far is tolerated...
    let mut ok = init;
    ok.uav[5].position += 0.5e-3 * dir;
    assert!(Plant::new(p.clone(), &ok).is_ok());
    // ...2 mm is not.
    init.uav[5].position += 2e-3 * dir;
    match Plant::new(p, &init) {
        Err(PlantError::CableOverstretched {
            cable,
            distance,
            length,
        }) => {
            assert_eq!(cable, 5);
            assert!((distance - length - 2e-3).abs() < 1e-9);
        }
        other => panic!("expected CableOverstretched, got {other:?}"),
    }
}

#[test]
fn non_finite_inputs_are_rejected_and_state_unchanged() {
    let p = common::params();
    let init = common::symmetric_init(&p);
    let mut plant = Plant::new(p, &init).unwrap();
    let good = Actuation::uniform_thrust(8, 9.0);
    plant.step(&good, &ExternalForces::zero()).unwrap();
    let before = *plant.state();

    let mut a = good;
    a.uav[2].thrust = f64::NAN;
    assert_eq!(
        plant.step(&a, &ExternalForces::zero()).unwrap_err(),
        StepError::NonFiniteInput {
            channel: InputChannel::Thrust,
            uav: Some(2)
        }
    );
    let mut a = good;
    a.uav[7].torque.z = f64::INFINITY;
    assert!(matches!(
        plant.step(&a, &ExternalForces::zero()),
        Err(StepError::NonFiniteInput {
            channel: InputChannel::Torque,
            uav: Some(7)
        })
    ));
    let mut e = ExternalForces::zero();
    e.payload.y = f64::NAN;
    assert!(matches!(
        plant.step(&good, &e),
        Err(StepError::NonFiniteInput {
            channel: InputChannel::PayloadForce,
            uav: None
        })
    ));
    let mut e = ExternalForces::zero();
    e.uav[0].x = f64::NAN;
    assert!(matches!(
        plant.step(&good, &e),
        Err(StepError::NonFiniteInput {
            channel: InputChannel::UavForce,
            uav: Some(0)
        })
    ));
    assert_eq!(*plant.state(), before);
    assert_eq!(plant.counters().rejected_steps, 4);
    assert_eq!(plant.counters().steps, 1);

    // Entries beyond m are ignored, NaN or not.
    let mut a = good;
    a.uav[12].thrust = f64::NAN;
    plant.step(&a, &ExternalForces::zero()).unwrap();
    assert_eq!(plant.state().step, 2);
}

#[test]
fn pin_index_is_checked() {
    let p = common::params();
    let init = common::symmetric_init(&p);
    let mut plant = Plant::new(p, &init).unwrap();
    assert!(matches!(
        plant.set_uav_pinned(8, true),
        Err(PlantError::IndexOutOfRange {
            index: 8,
            count: 8,
            ..
        })
    ));
}
