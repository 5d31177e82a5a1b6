//! The controllers every scene can name.

mod constant;
mod go_to;

use super::registry::ControllerRegistry;

pub(crate) fn register_all(r: &mut ControllerRegistry) {
    r.register(
        "go_to",
        "drive each robot to its goal position (CLF unicycle position controller)",
        go_to::build,
    );
    r.register(
        "constant",
        "fixed unicycle commands per robot, optionally until a time, then stop",
        constant::build,
    );
}
