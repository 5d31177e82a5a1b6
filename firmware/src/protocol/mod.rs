//! The GRITSBot UDP protocol: one flat JSON object per datagram with a numeric
//! `msgType` ([`MsgType`]). [`Command`] is what servers send, [`Report`] what robots
//! send; both parse and encode, so servers and tests use the same codec as the robot.

mod command;
mod fields;
pub mod json;
mod json_str;
mod msg_type;
mod report;
mod wire;

pub use command::{Command, HostConfig, ParseError};
pub use fields::{FieldError, FieldProblem};
pub use msg_type::MsgType;
pub use report::{Heartbeat, PARAMETERS_LEN, Report, TEXT_LEN, Text};
pub use wire::{EncodeError, MAX_DATAGRAM_LEN, MAX_TX_LEN};
