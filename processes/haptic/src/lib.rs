//! The haptic device process (sections 4.1.1, 4.4).
//!
//! This crate has the `script` driver: timed operator commands from the config. The device
//! driver trait, the simulated device with its virtual operator, the force feedback (Eq. 47)
//! and its passivity layer build on it.

pub mod script;
