//! The user-control stage: the controller API, the registry of controllers
//! a scene can name, and the built-in controllers.

mod api;
mod builtin;
mod registry;

pub use api::{CommandKind, Commands, Controller, Observation};
pub use registry::{ControllerFactory, ControllerParams, ControllerRegistry};
