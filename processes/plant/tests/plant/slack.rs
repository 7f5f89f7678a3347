//! Slack cables: exactly zero tension; the taut ones carry the load.

use crate::common;

use acts_plant::{Actuation, ExternalForces};
use nalgebra::Vector3;

#[test]
fn slack_cable_carries_exactly_zero_tension() {
    let p = common::params();
    let mut init = common::symmetric_init(&p);
    // Move UAV 3 toward its attachment point: anchor distance 0.8 rho.
    let slack = 3;
    let b = init.payload_position + init.payload_orientation * p.cables[slack].attachment;
    let a = init.uav[slack].position + p.uav.anchor_offset;
    init.uav[slack].position = b + (a - b) * 0.8 - p.uav.anchor_offset;
    let mut plant = common::pinned_rig(p.clone(), &init);
    let (act, e) = (Actuation::default(), ExternalForces::zero());
    for _ in 0..3000 {
        let s = plant.step(&act, &e).unwrap();
        assert_eq!(s.cable[slack].tension, 0.0);
        assert!(s.cable[slack].slack);
    }
    let s = *plant.state();
    assert!((s.cable[slack].distance - 0.8).abs() < 1e-3);
    let taut: Vec<usize> = (0..8).filter(|&i| i != slack).collect();
    // Force and moment balance of the payload with the 7 taut cables (Eq. 21).
    let mut f = Vector3::new(0.0, 0.0, -p.payload.mass * p.solver.gravity);
    let mut mom = Vector3::zeros();
    for &i in &taut {
        let c = &s.cable[i];
        assert!(c.tension > 0.0 && !c.slack, "cable {i}: {} N", c.tension);
        let n = (s.uav[i].anchor - c.attachment).normalize();
        f += c.tension * n;
        mom += (c.attachment - s.payload.position).cross(&(c.tension * n));
    }
    let w = p.payload.mass * p.solver.gravity;
    assert!(f.norm() < 1e-3 * w, "force residual {f}");
    assert!(mom.norm() < 1e-3 * w, "moment residual {mom}");
    // Equal rope stiffness by symmetry: the load sharing is the least-squares one. Without
    // cable 3 it doubles cables 1 and 5 (~5.72 N) and nearly unloads cable 7 (~3 mN).
    let t_ls = common::statics_tensions(&s, &taut, p.payload.mass, p.solver.gravity);
    for (k, &i) in taut.iter().enumerate() {
        let t = s.cable[i].tension;
        assert!(
            (t - t_ls[k]).abs() < 0.01 * t_ls[k] + 1e-4,
            "cable {i}: {t:.5} N vs least squares {:.5} N",
            t_ls[k]
        );
    }
    assert!(s.cable[1].tension > 5.5 && s.cable[5].tension > 5.5);
    assert!(s.payload.velocity.norm() < 1e-6);
}

/// A cable that is slack at rest becomes taut when the payload falls onto it, and goes slack
/// again while the payload bounces: zero tension exactly whenever the anchor distance is
/// below the length.
#[test]
fn tension_is_zero_whenever_distance_is_short() {
    let mut p = common::params();
    p.cables.truncate(1);
    p.cables[0].attachment = Vector3::new(0.0, 0.0, 0.1);
    let mut init = acts_plant::InitialState {
        payload_position: Vector3::new(0.0, 0.0, 1.5),
        ..acts_plant::InitialState::default()
    };
    // Anchor 0.5 m above the attachment: 0.5 m of slack, the payload falls.
    init.uav[0].position = Vector3::new(0.0, 0.0, 2.1) - p.uav.anchor_offset;
    let mut plant = common::pinned_rig(p, &init);
    let (act, e) = (Actuation::default(), ExternalForces::zero());
    let mut taut_steps = 0;
    for _ in 0..2000 {
        let s = plant.step(&act, &e).unwrap();
        let c = s.cable[0];
        if c.distance < 1.0 - 1e-3 {
            assert_eq!(c.tension, 0.0, "distance {}", c.distance);
        }
        if c.tension > 0.0 {
            taut_steps += 1;
        }
    }
    assert!(taut_steps > 0);
}
