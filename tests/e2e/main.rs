//! The end-to-end tests, one binary: each file a module. One binary links once, and its
//! lockstep sessions pair up across files (see `acts_tests::lockstep`) while a realtime one has
//! the machine alone.

mod closed_loop;
mod haptic;
mod link;
mod recording;
mod remote;
mod replay;
mod scenarios;
mod shared_control;
mod suite;
