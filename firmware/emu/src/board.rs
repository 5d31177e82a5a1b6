//! The emulated board: the firmware's hardware traits over a UDP socket, a stepper
//! model, the LiPo model and a clock the emulator sets.

use std::io::ErrorKind;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};

use mio::net::UdpSocket;

use firmware::MacAddress;
use firmware::battery::{LipoModel, load};
use firmware::hal::{
    Battery, BatteryReading, Board, Clock, Datagram, Destination, Leds, LinkInfo, MotorTelemetry,
    Motors, Network, Radio, RadioError, Rgb,
};
use firmware::motor::{WheelRps, stepper};
use firmware::time::{Duration, Instant};

use crate::rx::{RX_BATCH, RxQueue};

/// The emulated board's peripheral types.
pub struct EmuBoard;

impl Board for EmuBoard {
    type Radio = UdpRadio;
    type Motors = EmuMotors;
    type Battery = EmuBattery;
    type Leds = EmuLeds;
    type Clock = EmuClock;
}

/// The WiFi radio as a non-blocking UDP socket on an ephemeral port (a `mio` socket,
/// so the emulator can wait on every robot's radio at once). Datagrams are read a
/// batch per system call ([`crate::rx`]).
///
/// On loopback every robot shares one IP, so a robot cannot listen on the port that
/// msgType 44 names (`receive_on`, 4998 by default) as real robots do: each keeps its
/// ephemeral port, and servers answer the source address of the robot's datagrams.
/// "Broadcasts" go to the configured discovery address.
pub struct UdpRadio {
    socket: UdpSocket,
    mac: MacAddress,
    discovery: SocketAddr,
    link: LinkInfo,
    rx: RxQueue,
    /// The last read left the socket empty.
    drained: bool,
    /// Registered with the emulator's poller, which says when a datagram arrives:
    /// once drained, receives do not ask the socket again until
    /// [`readable`](Self::readable) is called.
    registered: bool,
    /// Receive errors other than "nothing pending".
    pub recv_errors: u64,
}

impl UdpRadio {
    /// Binds `ip:0` and points broadcasts at `discovery`.
    pub fn bind(ip: Ipv4Addr, mac: MacAddress, discovery: SocketAddr) -> std::io::Result<Self> {
        let socket = std::net::UdpSocket::bind(SocketAddrV4::new(ip, 0))?;
        socket.set_nonblocking(true)?;
        let socket = UdpSocket::from_std(socket);
        let mut ssid = heapless::String::new();
        let _ = ssid.push_str("loopback");
        Ok(Self {
            socket,
            mac,
            discovery,
            link: LinkInfo {
                channel: 1,
                phy_mode: 3,
                rssi_dbm: -40,
                ssid,
            },
            rx: RxQueue::default(),
            drained: false,
            registered: false,
            recv_errors: 0,
        })
    }

    /// The socket's local address (what the server sees as the robot's address).
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Throws away everything pending (a robot without power hears nothing).
    pub fn drain(&mut self) {
        while self.rx.fill(&self.socket).is_ok() {}
        self.rx.clear();
        self.drained = true;
    }

    /// Whether nothing is left to read: false after a poll that stopped at its
    /// datagram limit, with more perhaps waiting.
    pub fn drained(&self) -> bool {
        self.drained && self.rx.is_empty()
    }

    /// The poller says a datagram arrived: the next receive reads the socket.
    pub fn readable(&mut self) {
        self.drained = false;
    }

    /// Wakes `registry`'s poll with `token` when a datagram arrives; from then on a
    /// drained radio answers "nothing pending" without a system call until
    /// [`readable`](Self::readable) (the poller's readiness is edge-triggered).
    pub(crate) fn register(
        &mut self,
        registry: &mio::Registry,
        token: mio::Token,
    ) -> std::io::Result<()> {
        registry.register(&mut self.socket, token, mio::Interest::READABLE)?;
        self.registered = true;
        Ok(())
    }
}

impl Radio for UdpRadio {
    fn mac(&self) -> MacAddress {
        self.mac
    }

    fn recv(&mut self, buf: &mut [u8]) -> Option<Datagram> {
        if self.rx.is_empty() {
            if self.registered && self.drained {
                return None;
            }
            match self.rx.fill(&self.socket) {
                Ok(read) => self.drained = read < RX_BATCH,
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    self.drained = true;
                    return None;
                }
                // The next receive tries again.
                Err(e) if e.kind() == ErrorKind::Interrupted => return None,
                Err(_) => {
                    self.recv_errors += 1;
                    return None;
                }
            }
        }
        self.rx.pop(buf)
    }

    fn send(&mut self, to: Destination, payload: &[u8]) -> Result<(), RadioError> {
        let addr = match to {
            Destination::Broadcast { .. } => self.discovery,
            Destination::Unicast(a) => SocketAddr::V4(a),
        };
        match self.socket.send_to(payload, addr) {
            Ok(n) if n == payload.len() => Ok(()),
            _ => Err(RadioError),
        }
    }

    fn join(&mut self, network: &Network) -> Result<(), RadioError> {
        if let Some(c) = network.channel {
            self.link.channel = c;
        }
        if !network.ssid.is_empty() {
            self.link.ssid = network.ssid.clone();
        }
        Ok(())
    }

    fn link(&self) -> LinkInfo {
        self.link.clone()
    }
}

/// Ambient temperature of the motors, in degrees Celsius.
pub const AMBIENT_DEGC: f32 = 25.0;
/// Steady-state temperature rise per ampere of motor current, in kelvin per ampere.
pub const HEATING_K_PER_AMP: f32 = 40.0;
/// Thermal time constant of a motor, in seconds.
pub const THERMAL_TAU_SECS: f32 = 120.0;

/// The stepper board: runs the nearest speed its step timer can make, warms up with
/// current.
pub struct EmuMotors {
    running: WheelRps,
    temps_degc: [f32; 2],
    /// Run every command at exactly the commanded speed instead of quantizing it.
    pub exact: bool,
}

impl EmuMotors {
    /// Cold motors, stopped.
    pub fn new(exact: bool) -> Self {
        Self {
            running: WheelRps::STOP,
            temps_degc: [AMBIENT_DEGC; 2],
            exact,
        }
    }

    /// The speeds the wheels run, rev/s.
    pub fn running(&self) -> WheelRps {
        self.running
    }

    /// Advances the motors' temperatures by `dt`.
    pub fn step_thermal(&mut self, dt: Duration) {
        let k = (dt.as_secs_f32() / THERMAL_TAU_SECS).min(1.0);
        for (t, rps) in self
            .temps_degc
            .iter_mut()
            .zip([self.running.left, self.running.right])
        {
            let target = AMBIENT_DEGC + HEATING_K_PER_AMP * load::motor_amps(rps);
            *t += (target - *t) * k;
        }
    }
}

impl Motors for EmuMotors {
    fn set_wheel_rps(&mut self, rps: WheelRps) {
        self.running = if self.exact {
            rps
        } else {
            WheelRps {
                left: stepper::quantize(rps.left),
                right: stepper::quantize(rps.right),
            }
        };
    }

    fn telemetry(&mut self) -> MotorTelemetry {
        MotorTelemetry {
            rps: self.running,
            temp_l_degc: self.temps_degc[0],
            temp_r_degc: self.temps_degc[1],
            current_l_amps: load::motor_amps(self.running.left),
            current_r_amps: load::motor_amps(self.running.right),
        }
    }
}

/// The battery gauge over the LiPo model.
pub struct EmuBattery {
    /// The cell and charger.
    pub model: LipoModel,
    /// The robot's load during the last step, in amperes.
    pub load_amps: f32,
}

impl Battery for EmuBattery {
    fn read(&mut self) -> BatteryReading {
        self.model.reading(self.load_amps)
    }
}

/// LEDs that remember their colour (part of the emulator's state output).
#[derive(Default)]
pub struct EmuLeds {
    /// The colour shown.
    pub colour: Rgb,
}

impl Leds for EmuLeds {
    fn set_rgb(&mut self, colour: Rgb) {
        self.colour = colour;
    }
}

/// The emulator's simulated time, set before every poll.
#[derive(Default)]
pub struct EmuClock {
    /// The current time.
    pub now: Instant,
}

impl Clock for EmuClock {
    fn now(&self) -> Instant {
        self.now
    }
}
