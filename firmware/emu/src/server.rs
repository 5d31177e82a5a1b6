//! A small reference server: registers robots by MAC, sends them commands, and keeps
//! what they report. It speaks the protocol through the firmware's own codec
//! ([`Command::encode`], [`Report::parse`]), so it is also an executable description
//! of the server side for the hardware bridge.
//!
//! Registration: a `{"MAC": ...}` from an allowed MAC is answered with msgType 44
//! naming this server's own address (`host`, `send_to`), `receive_on` 4998, the
//! access point `"robotarium"` and channel 6. Commands go to the source address of
//! the robot's datagrams.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::io::{self, ErrorKind};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use firmware::hal::{LinkInfo, Network};
use firmware::protocol::{Heartbeat, HostConfig, MAX_TX_LEN, Text};
use firmware::robot::DEFAULT_LISTEN_PORT;
use firmware::{Command, MacAddress, Report};

/// Heartbeats kept per robot (older ones are only counted).
pub const HEARTBEATS_KEPT: usize = 64;

/// What the server knows about one robot.
#[derive(Clone, Debug)]
pub struct RobotRecord {
    /// Its MAC.
    pub mac: MacAddress,
    /// Where its datagrams come from.
    pub addr: SocketAddr,
    /// When it first registered.
    pub registered_at: Instant,
    /// Heartbeats received in all.
    pub heartbeat_count: u64,
    /// The latest heartbeats with their arrival times, oldest first.
    pub heartbeats: VecDeque<(Instant, Heartbeat)>,
    /// Status messages (90), in order.
    pub statuses: Vec<Text>,
    /// Error messages (91), in order.
    pub errors: Vec<Text>,
    /// Battery replies (22, 23), in order.
    pub replies: Vec<Report>,
    /// The latest radio report (92).
    pub radio: Option<LinkInfo>,
}

/// The reference server.
pub struct RefServer {
    socket: UdpSocket,
    host: HostConfig,
    allow: Option<BTreeSet<MacAddress>>,
    robots: BTreeMap<MacAddress, RobotRecord>,
    by_addr: BTreeMap<SocketAddr, MacAddress>,
    /// Datagrams that were not valid reports, or came from unknown robots.
    pub rejected: u64,
}

impl RefServer {
    /// Binds `addr` (use `127.0.0.1:0` in tests) and accepts every MAC.
    pub fn bind(addr: impl ToSocketAddrs) -> io::Result<RefServer> {
        let socket = UdpSocket::bind(addr)?;
        let local = socket.local_addr()?;
        let host = match local.ip() {
            IpAddr::V4(ip) if !ip.is_unspecified() => ip,
            _ => Ipv4Addr::LOCALHOST,
        };
        let mut ssid = heapless::String::new();
        let _ = ssid.push_str("robotarium");
        Ok(RefServer {
            socket,
            host: HostConfig {
                host,
                send_to_port: local.port(),
                network: Network {
                    ssid,
                    passphrase: heapless::String::new(),
                    channel: Some(6),
                    receive_on_port: DEFAULT_LISTEN_PORT,
                },
            },
            allow: None,
            robots: BTreeMap::new(),
            by_addr: BTreeMap::new(),
            rejected: 0,
        })
    }

    /// Registers only these MACs (the Robotarium looks each MAC up in its list).
    pub fn allow_only(&mut self, macs: impl IntoIterator<Item = MacAddress>) {
        self.allow = Some(macs.into_iter().collect());
    }

    /// The address robots should "broadcast" to and send to.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Registered robots' MACs, sorted.
    pub fn registered(&self) -> Vec<MacAddress> {
        self.robots.keys().copied().collect()
    }

    /// What the server knows about `mac`.
    pub fn robot(&self, mac: &MacAddress) -> Option<&RobotRecord> {
        self.robots.get(mac)
    }

    /// Handles incoming datagrams until `timeout` passes; returns how many it handled.
    pub fn poll(&mut self, timeout: Duration) -> io::Result<usize> {
        let deadline = Instant::now() + timeout;
        let mut handled = 0;
        let mut buf = vec![0u8; 65_536];
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(handled);
            }
            self.socket.set_read_timeout(Some(left))?;
            match self.socket.recv_from(&mut buf) {
                Ok((n, from)) => {
                    self.handle(&buf[..n], from)?;
                    handled += 1;
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    return Ok(handled);
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// Handles every datagram already queued, without waiting; returns how many.
    pub fn poll_pending(&mut self) -> io::Result<usize> {
        self.socket.set_nonblocking(true)?;
        let mut buf = vec![0u8; 65_536];
        let mut handled = 0;
        let result = loop {
            match self.socket.recv_from(&mut buf) {
                Ok((n, from)) => {
                    if let Err(e) = self.handle(&buf[..n], from) {
                        break Err(e);
                    }
                    handled += 1;
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break Ok(handled),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => break Err(e),
            }
        };
        self.socket.set_nonblocking(false)?;
        result
    }

    fn handle(&mut self, bytes: &[u8], from: SocketAddr) -> io::Result<()> {
        let now = Instant::now();
        let report = match Report::parse(bytes) {
            Ok(r) => r,
            Err(_) => {
                self.rejected += 1;
                return Ok(());
            }
        };
        if let Report::Registration { mac } = report {
            if self.allow.as_ref().is_some_and(|a| !a.contains(&mac)) {
                self.rejected += 1;
                return Ok(());
            }
            let record = self.robots.entry(mac).or_insert_with(|| RobotRecord {
                mac,
                addr: from,
                registered_at: now,
                heartbeat_count: 0,
                heartbeats: VecDeque::new(),
                statuses: Vec::new(),
                errors: Vec::new(),
                replies: Vec::new(),
                radio: None,
            });
            if record.addr != from {
                self.by_addr.remove(&record.addr);
                record.addr = from;
            }
            self.by_addr.insert(from, mac);
            let answer = Command::HostIp(self.host.clone());
            return self.send_to(from, &answer);
        }
        let Some(record) = self.by_addr.get(&from).and_then(|m| self.robots.get_mut(m)) else {
            self.rejected += 1;
            return Ok(());
        };
        match report {
            Report::Heartbeat(h) => {
                record.heartbeat_count += 1;
                if record.heartbeats.len() == HEARTBEATS_KEPT {
                    record.heartbeats.pop_front();
                }
                record.heartbeats.push_back((now, h));
            }
            Report::Status(t) => record.statuses.push(t),
            Report::Error(t) => record.errors.push(t),
            Report::Radio(link) => record.radio = Some(link),
            r @ (Report::BattVolt { .. } | Report::BattEmpty { .. }) => record.replies.push(r),
            Report::Registration { .. } => {}
        }
        Ok(())
    }

    /// Sends `command` to the registered robot `mac`.
    pub fn send(&self, mac: &MacAddress, command: &Command) -> io::Result<()> {
        let addr = self.robots.get(mac).map(|r| r.addr).ok_or_else(|| {
            io::Error::new(
                ErrorKind::NotFound,
                format!("robot {mac} is not registered"),
            )
        })?;
        self.send_to(addr, command)
    }

    /// Sends `command` to every registered robot.
    pub fn send_all(&self, command: &Command) -> io::Result<()> {
        for r in self.robots.values() {
            self.send_to(r.addr, command)?;
        }
        Ok(())
    }

    /// Sends raw bytes to robot `mac` (for robustness tests).
    pub fn send_raw(&self, mac: &MacAddress, bytes: &[u8]) -> io::Result<()> {
        let addr = self.robots.get(mac).map(|r| r.addr).ok_or_else(|| {
            io::Error::new(
                ErrorKind::NotFound,
                format!("robot {mac} is not registered"),
            )
        })?;
        self.socket.send_to(bytes, addr).map(|_| ())
    }

    fn send_to(&self, addr: SocketAddr, command: &Command) -> io::Result<()> {
        let mut buf = [0u8; MAX_TX_LEN];
        let n = command
            .encode(&mut buf)
            .map_err(|e| io::Error::new(ErrorKind::InvalidInput, e))?;
        self.socket.send_to(&buf[..n], addr).map(|_| ())
    }
}
