//! Sensor model: zero-mean Gaussian noise on the ground truth (section 5: "SimScape sensors
//! ... with Gaussian noise added to the measurements"), seeded ChaCha8, so that a run is
//! reproducible for its seed.
//!
//! Noise, per scalar channel, independent: positions (m), velocities (m/s), orientations as a
//! small WORLD-frame rotation vector delta (rad, R_meas = exp(delta^) R), angular velocities
//! (rad/s, in each body's own reporting frame), accelerations, tensions (N). Measured tensions
//! are clamped at 0 (a load cell on a slack cable reads 0 +- noise; the controller expects
//! t >= 0); slack flags are passed through. Attachment and anchor points and anchor distances
//! are recomputed from the noisy poses. Draw order per call: payload (p, delta, v, omega, a,
//! alpha), then per UAV (p, delta, v, omega), then per cable (t).

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::cable::CableParams;
use crate::check::check_nonneg;
use crate::error::PlantError;
use crate::state::{MeasuredState, PlantState};

/// Standard deviations of the sensor noise (SI units; 0 disables a channel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// Position sigma (m). Default 0.5 mm.
    pub position: f64,
    /// Linear velocity sigma (m/s). Default 2 mm/s.
    pub velocity: f64,
    /// Orientation sigma, per component of the rotation vector (rad). Default 0.02 deg.
    pub orientation: f64,
    /// Angular velocity sigma (rad/s). Default 0.002 rad/s.
    pub angular_velocity: f64,
    /// Payload linear acceleration sigma (m/s^2). Default 0 (ground-truth finite difference).
    pub acceleration: f64,
    /// Payload angular acceleration sigma (rad/s^2). Default 0.
    pub angular_acceleration: f64,
    /// Tension sigma (N). Default 0.02 N.
    pub tension: f64,
    /// Seed of the ChaCha8 generator.
    pub seed: u64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            position: 0.5e-3,
            velocity: 2e-3,
            orientation: 0.02_f64.to_radians(),
            angular_velocity: 2e-3,
            acceleration: 0.0,
            angular_acceleration: 0.0,
            tension: 0.02,
            seed: 0,
        }
    }
}

impl SensorParams {
    /// All sigmas finite and >= 0.
    pub fn validate(&self) -> Result<(), PlantError> {
        check_nonneg("sensor.position", self.position)?;
        check_nonneg("sensor.velocity", self.velocity)?;
        check_nonneg("sensor.orientation", self.orientation)?;
        check_nonneg("sensor.angular_velocity", self.angular_velocity)?;
        check_nonneg("sensor.acceleration", self.acceleration)?;
        check_nonneg("sensor.angular_acceleration", self.angular_acceleration)?;
        check_nonneg("sensor.tension", self.tension)
    }

    /// No noise at all.
    pub fn noiseless(seed: u64) -> Self {
        Self {
            position: 0.0,
            velocity: 0.0,
            orientation: 0.0,
            angular_velocity: 0.0,
            acceleration: 0.0,
            angular_acceleration: 0.0,
            tension: 0.0,
            seed,
        }
    }
}

/// Seeded noise source. No allocation per measurement.
#[derive(Debug, Clone)]
pub struct Sensor {
    params: SensorParams,
    rng: ChaCha8Rng,
}

impl Sensor {
    /// Validates the sigmas and seeds the generator.
    pub fn new(params: SensorParams) -> Result<Self, PlantError> {
        params.validate()?;
        Ok(Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
        })
    }

    /// The sigmas.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    fn n(&mut self, sigma: f64) -> f64 {
        let z: f64 = self.rng.sample(StandardNormal);
        sigma * z
    }

    fn v(&mut self, sigma: f64) -> Vector3<f64> {
        let x = self.n(sigma);
        let y = self.n(sigma);
        let z = self.n(sigma);
        Vector3::new(x, y, z)
    }

    fn rot(&mut self, q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        let delta = self.v(self.params.orientation);
        UnitQuaternion::from_scaled_axis(delta) * q
    }

    /// A noisy copy of `truth`. `cables` and `anchor_offset` give the geometry used to recompute
    /// attachment / anchor points and anchor distances from the noisy poses.
    pub fn measure(
        &mut self,
        truth: &PlantState,
        cables: &[CableParams],
        anchor_offset: &Vector3<f64>,
    ) -> MeasuredState {
        let s = self.params;
        let mut out = *truth;
        let p = &mut out.payload;
        p.position += self.v(s.position);
        p.orientation = self.rot(&p.orientation);
        p.rotation = p.orientation.to_rotation_matrix().into_inner();
        p.velocity += self.v(s.velocity);
        p.angular_velocity += self.v(s.angular_velocity);
        p.acceleration += self.v(s.acceleration);
        p.angular_acceleration += self.v(s.angular_acceleration);
        let m = truth.m.min(cables.len());
        for i in 0..m {
            let u = &mut out.uav[i];
            u.position += self.v(s.position);
            u.orientation = self.rot(&u.orientation);
            u.rotation = u.orientation.to_rotation_matrix().into_inner();
            u.velocity += self.v(s.velocity);
            u.angular_velocity += self.v(s.angular_velocity);
            u.anchor = u.position + u.orientation * anchor_offset;
        }
        for (i, cable) in cables.iter().enumerate().take(m) {
            let t = truth.cable[i].tension + self.n(s.tension);
            let c = &mut out.cable[i];
            c.tension = t.max(0.0);
            c.attachment = out.payload.position + out.payload.orientation * cable.attachment;
            c.distance = (out.uav[i].anchor - c.attachment).norm();
        }
        out
    }
}
