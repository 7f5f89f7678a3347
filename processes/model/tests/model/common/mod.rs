//! Shared strategies and a deterministic proptest configuration.
#![allow(dead_code)]

use acts_model::{MAX_CABLES, direction_from_angles, rotation_from_rpy};
use nalgebra::{Matrix3, Vector3, Vector6};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// Fixed seed, no regression files: the same cases on every run.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x00AC_7500),
        failure_persistence: None,
        ..Config::default()
    }
}

pub fn vec3(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-range..range).prop_map(Vector3::from)
}

pub fn vec6(range: f64) -> impl Strategy<Value = Vector6<f64>> {
    prop::array::uniform6(-range..range).prop_map(|a| Vector6::from_column_slice(&a))
}

/// Roll-pitch-yaw away from gimbal lock and from the +-pi wrap of roll and yaw.
pub fn rpy() -> impl Strategy<Value = Vector3<f64>> {
    (-2.8..2.8f64, -1.3..1.3f64, -2.8..2.8f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
}

pub fn rotation() -> impl Strategy<Value = Matrix3<f64>> {
    rpy().prop_map(|v| rotation_from_rpy(&v))
}

/// Unit vector over the whole sphere.
pub fn unit() -> impl Strategy<Value = Vector3<f64>> {
    (-1.5..1.5f64, -3.1..3.1f64).prop_map(|(e, a)| direction_from_angles(e, a))
}

/// One cable: attachment point in F_P, direction, angular velocity and acceleration, length.
#[derive(Debug, Clone, Copy)]
pub struct Cable {
    pub pb: Vector3<f64>,
    pub n: Vector3<f64>,
    pub omega: Vector3<f64>,
    pub omega_dot: Vector3<f64>,
    pub rho: f64,
}

pub fn cable() -> impl Strategy<Value = Cable> {
    (vec3(0.4), unit(), vec3(1.5), vec3(2.0), 0.5..2.0f64).prop_map(
        |(pb, n, omega, omega_dot, rho)| Cable {
            pb,
            n,
            omega,
            omega_dot,
            rho,
        },
    )
}

pub fn cables() -> impl Strategy<Value = Vec<Cable>> {
    prop::collection::vec(cable(), 1..=MAX_CABLES)
}
