//! Reference trajectory generator (section 4.2) and inputs provider (4.1.2).
//!
//! Stages, each a pure module: obstacle distances for the system's shapes ([`obstacles`]),
//! the potential U ([`potential`]), obstacle inputs Eqs. 27-28 ([`avoidance`]), the internal
//! motions generator Eqs. 6-8, 29-30 ([`internal`]), the DIB Eqs. 31-34 ([`dib`]), input
//! shaping Eqs. 48-49 ([`shaping`]) and the anchor references of Eq. 2 and Prop. 1
//! ([`anchors`]). [`formation`] holds N_des; [`hover`] the reference for no input.

pub mod anchors;
pub mod avoidance;
pub mod dib;
pub mod formation;
pub mod generator;
pub mod hover;
pub mod internal;
pub mod obstacles;
pub mod potential;
pub mod shaping;
pub mod task;
