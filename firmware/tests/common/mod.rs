//! A robot on mock peripherals, driven by hand: deliver datagrams, move the clock,
//! poll, and read what it sent as `serde_json` values (an independent JSON reader).
#![allow(dead_code)]

use std::net::{Ipv4Addr, SocketAddrV4};

use firmware::hal::Destination;
use firmware::mock::MockBoard;
use firmware::time::Duration;
use firmware::{Config, MacAddress, Robot};
use serde_json::Value;

/// The robot's MAC in these tests.
pub const MAC: MacAddress = MacAddress([0x02, 0x47, 0x52, 0x00, 0x00, 0x07]);
/// The server's command socket.
pub const SERVER: SocketAddrV4 = SocketAddrV4::new(Ipv4Addr::new(10, 0, 0, 5), 5000);
/// The port the server tells the robot to send to.
pub const SEND_TO: u16 = 4999;
/// Somebody else on the network.
pub const STRANGER: SocketAddrV4 = SocketAddrV4::new(Ipv4Addr::new(10, 0, 0, 99), 6000);

pub struct Bot {
    pub robot: Robot<MockBoard>,
}

impl Bot {
    /// A booted robot that has not been polled yet.
    pub fn new() -> Self {
        Self {
            robot: Robot::new(MockBoard::peripherals(MAC), Config::default()),
        }
    }

    /// A robot registered with [`SERVER`], its outbox drained.
    pub fn registered() -> Self {
        let mut bot = Self::new();
        bot.poll();
        bot.server_sends(&host_ip());
        bot.poll();
        bot.sent();
        bot
    }

    pub fn poll(&mut self) {
        self.robot.poll();
    }

    pub fn advance_ms(&mut self, ms: u64) {
        self.robot
            .peripherals_mut()
            .clock
            .advance(Duration::from_millis(ms));
    }

    /// Advance and poll in `step_ms` steps.
    pub fn run_ms(&mut self, total_ms: u64, step_ms: u64) {
        let mut t = 0;
        while t < total_ms {
            self.advance_ms(step_ms);
            self.poll();
            t += step_ms;
        }
    }

    pub fn deliver(&mut self, from: SocketAddrV4, bytes: &[u8]) {
        assert!(
            self.robot.peripherals_mut().radio.deliver(from, bytes),
            "mock inbox full"
        );
    }

    /// Deliver a JSON message from the server and poll once.
    pub fn server_sends(&mut self, json: &str) {
        self.deliver(SERVER, json.as_bytes());
        self.poll();
    }

    /// Everything sent since the last call, parsed by serde_json.
    pub fn sent(&mut self) -> Vec<(Destination, Value)> {
        let mut out = Vec::new();
        while let Some(s) = self.robot.peripherals_mut().radio.take_sent() {
            let v: Value = serde_json::from_slice(&s.bytes).unwrap_or_else(|e| {
                panic!(
                    "robot sent invalid JSON {:?}: {e}",
                    String::from_utf8_lossy(&s.bytes)
                )
            });
            out.push((s.to, v));
        }
        out
    }

    /// Sent messages of one msgType.
    pub fn sent_of(&mut self, msg_type: u64) -> Vec<Value> {
        self.sent()
            .into_iter()
            .filter(|(_, v)| v["msgType"].as_u64() == Some(msg_type))
            .map(|(_, v)| v)
            .collect()
    }

    pub fn wheels(&self) -> (f32, f32) {
        let c = self.robot.peripherals().motors.commanded;
        (c.left, c.right)
    }
}

/// The registration answer from [`SERVER`].
pub fn host_ip() -> String {
    format!(
        r#"{{"msgType":44,"send_to":{SEND_TO},"receive_on":4998,"host":"{}","ap":"robotarium","pass":"secret","cha":11}}"#,
        SERVER.ip()
    )
}

/// The sorted keys of a JSON object.
pub fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
    k.sort();
    k
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}
