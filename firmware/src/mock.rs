//! In-memory peripherals for tests: a radio with an inbox and an outbox, ideal
//! motors, a battery whose reading the test sets, and a clock the test moves.
//! No allocation, so they work in `no_std` test builds too.

use core::net::SocketAddrV4;

use heapless::{Deque, Vec};

use crate::hal::{
    Battery, BatteryReading, Board, ChargerStatus, Clock, Datagram, Destination, Leds, LinkInfo,
    MotorTelemetry, Motors, Network, Peripherals, Radio, RadioError, Rgb,
};
use crate::mac::MacAddress;
use crate::motor::WheelRps;
use crate::protocol::MAX_TX_LEN;
use crate::time::{Duration, Instant};

/// Longest datagram the mock radio stores; longer ones keep their true length but
/// only this prefix.
pub const MOCK_DATAGRAM_LEN: usize = 1024;
/// Datagrams the mock radio's inbox holds.
pub const MOCK_INBOX: usize = 16;
/// Datagrams the mock radio's outbox holds before it refuses to send.
pub const MOCK_OUTBOX: usize = 64;

/// The mock board's peripheral types.
pub struct MockBoard;

impl Board for MockBoard {
    type Radio = MockRadio;
    type Motors = MockMotors;
    type Battery = MockBattery;
    type Leds = MockLeds;
    type Clock = MockClock;
}

impl MockBoard {
    /// A full set of mock peripherals at time zero, with a charged battery.
    pub fn peripherals(mac: MacAddress) -> Peripherals<MockBoard> {
        Peripherals {
            radio: MockRadio::new(mac),
            motors: MockMotors::default(),
            battery: MockBattery {
                reading: BatteryReading {
                    v_bat_volts: 4.1,
                    i_bat_amps: 0.12,
                    v_boost_volts: 5.0,
                    charger: ChargerStatus::Unplugged,
                },
            },
            leds: MockLeds::default(),
            clock: MockClock::default(),
        }
    }
}

/// One datagram in the mock radio's inbox.
pub struct Incoming {
    from: SocketAddrV4,
    len: usize,
    bytes: Vec<u8, MOCK_DATAGRAM_LEN>,
}

/// A datagram the firmware sent.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sent {
    /// Where it went.
    pub to: Destination,
    /// Its bytes.
    pub bytes: Vec<u8, MAX_TX_LEN>,
}

/// A radio with an inbox the test fills and an outbox the test drains.
pub struct MockRadio {
    mac: MacAddress,
    inbox: Deque<Incoming, MOCK_INBOX>,
    outbox: Deque<Sent, MOCK_OUTBOX>,
    /// The network the firmware last joined.
    pub joined: Option<Network>,
    /// What [`Radio::link`] reports.
    pub link: LinkInfo,
    /// Make every send fail.
    pub fail_sends: bool,
}

impl MockRadio {
    /// An idle radio.
    pub fn new(mac: MacAddress) -> Self {
        let mut ssid = heapless::String::new();
        let _ = ssid.push_str("mock");
        Self {
            mac,
            inbox: Deque::new(),
            outbox: Deque::new(),
            joined: None,
            link: LinkInfo {
                channel: 6,
                phy_mode: 3,
                rssi_dbm: -42,
                ssid,
            },
            fail_sends: false,
        }
    }

    /// Queues a datagram for the firmware; `false` if the inbox is full.
    pub fn deliver(&mut self, from: SocketAddrV4, bytes: &[u8]) -> bool {
        let keep = &bytes[..bytes.len().min(MOCK_DATAGRAM_LEN)];
        let Ok(stored) = Vec::from_slice(keep) else {
            return false;
        };
        self.inbox
            .push_back(Incoming {
                from,
                len: bytes.len(),
                bytes: stored,
            })
            .is_ok()
    }

    /// Datagrams waiting for the firmware.
    pub fn pending(&self) -> usize {
        self.inbox.len()
    }

    /// Takes the oldest datagram the firmware sent.
    pub fn take_sent(&mut self) -> Option<Sent> {
        self.outbox.pop_front()
    }
}

impl Radio for MockRadio {
    fn mac(&self) -> MacAddress {
        self.mac
    }

    fn recv(&mut self, buf: &mut [u8]) -> Option<Datagram> {
        let d = self.inbox.pop_front()?;
        let n = d.bytes.len().min(buf.len());
        buf[..n].copy_from_slice(&d.bytes[..n]);
        Some(Datagram {
            from: d.from,
            len: d.len,
        })
    }

    fn send(&mut self, to: Destination, payload: &[u8]) -> Result<(), RadioError> {
        if self.fail_sends {
            return Err(RadioError);
        }
        let bytes = Vec::from_slice(payload).map_err(|_| RadioError)?;
        self.outbox
            .push_back(Sent { to, bytes })
            .map_err(|_| RadioError)
    }

    fn join(&mut self, network: &Network) -> Result<(), RadioError> {
        if let Some(c) = network.channel {
            self.link.channel = c;
        }
        if !network.ssid.is_empty() {
            self.link.ssid = network.ssid.clone();
        }
        self.joined = Some(network.clone());
        Ok(())
    }

    fn link(&self) -> LinkInfo {
        self.link.clone()
    }
}

/// Ideal motors: they run exactly what they are told.
#[derive(Debug, Default)]
pub struct MockMotors {
    /// The last command.
    pub commanded: WheelRps,
    /// How many commands arrived.
    pub writes: u32,
    /// Temperatures and currents to report (the speeds mirror the command).
    pub telemetry: MotorTelemetry,
}

impl Motors for MockMotors {
    fn set_wheel_rps(&mut self, rps: WheelRps) {
        self.commanded = rps;
        self.writes = self.writes.saturating_add(1);
    }

    fn telemetry(&mut self) -> MotorTelemetry {
        MotorTelemetry {
            rps: self.commanded,
            ..self.telemetry
        }
    }
}

/// A battery that reads whatever the test set.
#[derive(Debug, Default)]
pub struct MockBattery {
    /// The next reading.
    pub reading: BatteryReading,
}

impl Battery for MockBattery {
    fn read(&mut self) -> BatteryReading {
        self.reading
    }
}

/// LEDs that remember their colour.
#[derive(Debug, Default)]
pub struct MockLeds {
    /// The last colour.
    pub colour: Rgb,
}

impl Leds for MockLeds {
    fn set_rgb(&mut self, colour: Rgb) {
        self.colour = colour;
    }
}

/// A clock that only moves when the test moves it.
#[derive(Debug, Default)]
pub struct MockClock {
    /// The current time.
    pub now: Instant,
}

impl MockClock {
    /// Moves time forward.
    pub fn advance(&mut self, by: Duration) {
        self.now += by;
    }
}

impl Clock for MockClock {
    fn now(&self) -> Instant {
        self.now
    }
}
