//! Reference trajectory generator (section 4.2).
//!
//! This crate holds the formation geometry (N_des from the config's elevations and azimuths,
//! Eq. 26) and the hover reference: x_ref held at the initial pose, N_ref = N_des and
//! chi_ref from the loop closure (Eq. 2) with zero derivatives, which is the generator's exact
//! output for no operator input and no obstacles. Obstacle avoidance, the DIB and input shaping
//! (Eqs. 27-34, 48-49) build on it.

pub mod formation;
pub mod hover;
