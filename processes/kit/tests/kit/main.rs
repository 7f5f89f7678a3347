//! The kit's integration tests, one binary (heartbeat.rs, with its counting allocator, is
//! apart).

mod delivery;
mod layout;
mod startup;
mod task;
