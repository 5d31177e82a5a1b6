//! Runs the testbed's Python experiment scripts, written against its
//! simulator's API (`rps`, V1 or V2), in the twin.
//!
//! The script runs unmodified in its own process, as the testbed runs user
//! code on its server: a Python interpreter with the twin's clean-room
//! `rps` package (`twin/python`) on its path, in its own working directory
//! and process group, under resource limits. The package talks to the twin
//! over one Unix socket with a compact binary message per step
//! (`docs/script-link.md`); every `step()` of the script is one pass of
//! the twin's pipeline, and the package's barrier certificates are answered
//! by the twin's own filter.
//!
//! # Layout
//! - [`protocol`]: the link's wire format (framing, messages, decoding).
//! - [`client`]: the script's side of the link in Rust (tests, benches).
//! - [`session`]: the twin's side: the link's state machine over one run.
//! - [`solve`]: answers to the script's barrier and QP requests.
//! - [`world`]: the scene a script runs in (a scene file or the testbed's).
//! - [`child`]: the script's process, its limits, log and data files.
//! - [`verify`]: Monte Carlo verification of a script.
//! - [`api`]: which API generation a script is written against.
//! - [`package`]: the embedded `rps` package, written out for the child.

pub mod api;
pub mod child;
pub mod client;
pub mod package;
pub mod protocol;
pub mod session;
pub mod solve;
pub mod verify;
pub mod world;
