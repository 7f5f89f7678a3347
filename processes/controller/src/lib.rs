//! Closed-loop controller of section 4.3: task-space inverse dynamics (Eq. 35), tension
//! distribution (Eqs. 38-42, App. B) and the quadrotor outer/inner loops (4.3.2), combined
//! per cycle in [`closed_loop`].

pub mod brake;
pub mod closed_loop;
pub mod quadrotor;
pub mod task;
pub mod task_space;
pub mod tension;
