//! The controllers every scene can name, one file each; each file's docs
//! show its `[controller.<name>]` table.

mod attitude_sync;
mod common;
mod consensus;
mod constant;
mod coverage;
mod formation;
mod go_to;
mod go_to_pose;
mod leader_follower;
mod rendezvous;
mod waypoints;

use super::registry::ControllerRegistry;

pub(crate) fn register_all(r: &mut ControllerRegistry) {
    r.register(
        "go_to",
        "drive each robot to its goal position (CLF unicycle position controller)",
        go_to::build,
    );
    r.register(
        "go_to_pose",
        "drive each robot to its goal pose (rps hybrid or CLF pose controller)",
        go_to_pose::build,
    );
    r.register(
        "constant",
        "fixed unicycle commands per robot, optionally until a time, then stop",
        constant::build,
    );
    r.register(
        "waypoints",
        "follow a track of waypoints in order (CLF position controller, cruising between them)",
        waypoints::build,
    );
    r.register(
        "consensus",
        "meet by averaging positions with the network's neighbours (rps consensus example)",
        consensus::build,
    );
    r.register(
        "formation",
        "regular polygon by edge tension on relative positions in each robot's own frame, no communication",
        formation::build,
    );
    r.register(
        "rendezvous",
        "fault-tolerant rendezvous (resilient safe point, Park & Hutchinson) with malicious robots",
        rendezvous::build,
    );
    r.register(
        "attitude_sync",
        "passivity-based heading synchronization and speed consensus over the network",
        attitude_sync::build,
    );
    r.register(
        "coverage",
        "Lloyd coverage control of a density drawn in the scene",
        coverage::build,
    );
    r.register(
        "leader_follower",
        "a leader tours waypoints, followers keep their distances over the network (rps example)",
        leader_follower::build,
    );
}
