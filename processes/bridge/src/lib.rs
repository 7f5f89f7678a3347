//! The bridge between an operator's station and the vehicle side of a session (two machines,
//! or two iceoryx2 roots on one): frames on Zenoh ([`wire`]), what the link does
//! ([`link`]), the vehicle's playout of commands ([`playout`]), who may join ([`secure`]: mutual TLS) and the process ([`run`]); the injected impairment (`[link]`) is
//! [`acts_kit::impair`].

pub mod link;
pub mod playout;
pub mod run;
pub mod secure;
pub mod wire;
