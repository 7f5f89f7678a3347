//! The haptic device process (sections 4.1.1, 4.4): device drivers, the operator command
//! mapping (Eq. 46), force feedback (Eq. 47) through a passivity layer, and safety.

pub mod attitude;
pub mod driver;
pub mod feedback;
pub mod link;
pub mod mapping;
pub mod operator;
pub mod param;
pub mod plugin;
pub mod replan;
pub mod replay;
pub mod route;
pub mod safety;
pub mod script;
pub mod seen;
pub mod setup;
pub mod sim;
pub mod task;
pub mod watchdog;
