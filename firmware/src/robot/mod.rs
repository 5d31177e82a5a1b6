//! The firmware's state machine: registration, commands, watchdog, heartbeat.

mod commands;
mod state;

pub use state::{
    Config, DEFAULT_LISTEN_PORT, DEFAULT_SERVER_PORT, Drive, ERROR_REPLY_INTERVAL,
    HEARTBEAT_PERIOD, MAX_DATAGRAMS_PER_POLL, MAX_SLEEP, REGISTRATION_PERIOD, Robot,
    WATCHDOG_TIMEOUT,
};
