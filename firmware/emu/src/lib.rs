//! `gritsbot-emu`: GRITSBots on the network without the hardware. Each emulated robot
//! runs the real `firmware` state machine on a board made of a UDP socket, a stepper
//! model, the LiPo model and a simulated clock, and moves a simulated body (the
//! paper's unicycle with its measured gap, slip noise and whole stepper steps). Its
//! true pose is published like a motion-capture system's, so a server, the twin's
//! hardware bridge or a tracker test can compare what it commanded with what happened.
//!
//! # Layout
//! - [`config`]: [`EmulatorConfig`] and its parts, validated once; MACs from indices.
//! - [`board`]: the firmware's hardware traits over UDP and simulated parts.
//! - `rx`: the radio's receive queue, a batch of datagrams per system call.
//! - [`plant`]: the simulated body.
//! - [`fleet`]: N robots stepped together in simulated time (for tests that want
//!   control over time, and as the core of the real-time runner).
//! - [`emulator`]: [`Emulator::spawn`]: the fleet in real time on a thread, with the
//!   ground-truth stream.
//! - [`truth`]: the ground-truth frame and its JSON wire form.
//! - [`server`]: [`RefServer`], a small reference server for tests and tools.
//!
//! # Use from Rust
//! ```no_run
//! use gritsbot_emu::{Emulator, EmulatorConfig, RefServer};
//! let mut server = RefServer::bind("127.0.0.1:0").unwrap();
//! let emu = Emulator::spawn(EmulatorConfig {
//!     robots: 4,
//!     server: server.local_addr().unwrap(),
//!     ..EmulatorConfig::default()
//! })
//! .unwrap();
//! server.poll(std::time::Duration::from_millis(200)).unwrap();
//! let truth = emu.truth();
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod board;
pub mod config;
pub mod emulator;
pub mod fleet;
pub mod plant;
mod rx;
pub mod server;
pub mod truth;

pub use config::{ChargerPad, EmulatorConfig, PlantConfig, Pose2, mac_for_index};
pub use emulator::Emulator;
pub use fleet::{EmuError, Fleet, RobotInfo};
pub use server::RefServer;
pub use truth::{TruthFrame, TruthSample};
