//! gaitd: the walking model, gait format and cyclic genetic algorithm of Parker et al. for primitive
//! legged robots, and the shells (daemon, IPC, robot link) around them.
//!
//! The modules `body`, `activation`, `capabilities`, `model` and `gait` form the sans-IO core:
//! no threads, clocks, files, sockets or IPC.

pub mod activation;
pub mod anytime;
pub mod body;
pub mod capabilities;
pub mod cga;
pub mod config;
pub mod diagram;
pub mod gait;
pub mod guard;
pub mod ipc;
pub mod learner;
pub mod link;
pub mod metrics;
pub mod model;
pub mod pacing;
pub mod published;
pub mod setting;
pub mod state;
