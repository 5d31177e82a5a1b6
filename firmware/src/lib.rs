//! GRITSBot firmware logic in `no_std` Rust: the robot side of the Robotarium's UDP
//! protocol, written once and run on a microcontroller or, through the `gritsbot-emu`
//! crate, in a host process that behaves like a robot on the network.
//!
//! The robot registers by broadcasting `{"MAC": ...}` once per second until a server
//! answers with msgType 44, then follows velocity, wheel-speed, pose, LED, battery,
//! sleep and stop commands, sends a heartbeat once per second, reports status and
//! errors, and stops when no valid message arrived for 500 ms. Every datagram is
//! classified into exactly one [`Counters`] field; no input can make it panic.
//!
//! # Layout
//! - [`time`]: `Instant` / `Duration` in microseconds; time comes from an injected clock.
//! - [`hal`]: the hardware traits (radio, motors, battery, LEDs, clock) and a `Board`
//!   that names one implementation of each.
//! - [`protocol`]: message types, the flat JSON reader, [`Command`] (server -> robot)
//!   and [`Report`] (robot -> server), both parsed and encoded.
//! - [`robot`]: the state machine ([`Robot`]) and its timing constants.
//! - [`motor`]: (v, omega) to wheel rev/s, limits with joint scaling, stepper quantization.
//! - [`pose`]: poses, dead reckoning, the onboard go-to-pose controller.
//! - [`battery`]: the 400 mAh LiPo and charger model, the load model, the monitor
//!   that raises "charging" / "charged" / "charging failed" / "battery warning".
//! - [`counters`]: what was received, rejected and done.
//! - [`mac`]: the MAC address type.
//! - [`mock`]: in-memory peripherals for tests.
//!
//! # Units
//! SI in code (names carry the unit: `v_mps`, `w_radps`, `v_bat_volts`), the
//! protocol's units on the wire: `w` in rad/s but `wMax` in deg/s, wheel speeds in
//! revolutions per second. See [`protocol`] for every field.
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod battery;
pub mod counters;
pub mod hal;
pub mod mac;
pub mod mock;
pub mod motor;
pub mod pose;
pub mod protocol;
pub mod robot;
pub mod time;

pub use counters::Counters;
pub use mac::MacAddress;
pub use protocol::{Command, Report};
pub use robot::{Config, Drive, Robot};
