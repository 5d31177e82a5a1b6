//! Hardware traits: what the state machine needs from a board.
//!
//! A real GRITSBot implements these over the ESP8266's WiFi stack, the I2C link to the
//! motor board, the battery ADC and the charger's status pins; the host emulator
//! implements them over UDP sockets and a simulated plant; [`crate::mock`] implements
//! them in memory for tests. All calls are non-blocking.

use core::net::SocketAddrV4;

use crate::mac::MacAddress;
use crate::motor::WheelRps;
use crate::time::Instant;

/// Reads the current time. Injected, so tests decide what "now" is.
pub trait Clock {
    /// The current time; must never go backwards.
    fn now(&self) -> Instant;
}

/// One received datagram, as reported by [`Radio::recv`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Datagram {
    /// Who sent it.
    pub from: SocketAddrV4,
    /// Its full length in bytes. May exceed the buffer passed to `recv`, in which case
    /// only the first `buf.len()` bytes were copied and the firmware rejects it as
    /// oversized.
    pub len: usize,
}

/// Where a datagram goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Destination {
    /// Everyone on the network segment (registration), at this UDP port.
    Broadcast {
        /// Destination port (the firmware's default server port is 4999).
        port: u16,
    },
    /// One host.
    Unicast(SocketAddrV4),
}

/// The radio could not send (buffer full, link down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RadioError;

/// The network the server told the robot to use (from msgType 44).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Network {
    /// Access point name ("ap"); empty means "stay on the current network".
    pub ssid: heapless::String<32>,
    /// WPA passphrase ("pass"); empty for an open network.
    pub passphrase: heapless::String<64>,
    /// WiFi channel ("cha"), 1..=14; `None` keeps the current one.
    pub channel: Option<u8>,
    /// The local UDP port to receive commands on ("receive_on").
    pub receive_on_port: u16,
}

/// What the radio reports about its link (msgType 92).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LinkInfo {
    /// WiFi channel in use.
    pub channel: u8,
    /// ESP8266 `WiFiPhyMode`: 1 = 802.11b, 2 = 802.11g, 3 = 802.11n.
    pub phy_mode: u8,
    /// Received signal strength in dBm.
    pub rssi_dbm: i8,
    /// Name of the access point.
    pub ssid: heapless::String<32>,
}

/// The WiFi radio: UDP datagrams in and out.
pub trait Radio {
    /// The radio's MAC address: the robot's identity.
    fn mac(&self) -> MacAddress;
    /// Takes the next pending datagram, copying at most `buf.len()` bytes into `buf`.
    /// `None` when nothing is pending.
    fn recv(&mut self, buf: &mut [u8]) -> Option<Datagram>;
    /// Queues one datagram for sending.
    fn send(&mut self, to: Destination, payload: &[u8]) -> Result<(), RadioError>;
    /// Switches to the network the server named (msgType 44).
    fn join(&mut self, network: &Network) -> Result<(), RadioError>;
    /// The current link's channel, mode, signal strength and access point.
    fn link(&self) -> LinkInfo;
}

/// What the motor board reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorTelemetry {
    /// Wheel speeds the steppers actually run, in revolutions per second (after the
    /// motor board's step-rate quantization).
    pub rps: WheelRps,
    /// Left motor temperature in degrees Celsius.
    pub temp_l_degc: f32,
    /// Right motor temperature in degrees Celsius.
    pub temp_r_degc: f32,
    /// Left motor current in amperes.
    pub current_l_amps: f32,
    /// Right motor current in amperes.
    pub current_r_amps: f32,
}

/// The stepper-motor board.
pub trait Motors {
    /// Commands both wheels, in revolutions per second (positive drives forward).
    /// The caller has already applied the speed limits.
    fn set_wheel_rps(&mut self, rps: WheelRps);
    /// The motor board's latest report.
    fn telemetry(&mut self) -> MotorTelemetry;
}

/// What the charger's status pins say.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ChargerStatus {
    /// No wireless power coming in.
    #[default]
    Unplugged,
    /// Power coming in, battery charging.
    Charging,
    /// Power coming in, battery full.
    Charged,
    /// Power coming in, but the charger reports a fault or timed out.
    Fault,
}

/// One battery measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryReading {
    /// Battery terminal voltage in volts.
    pub v_bat_volts: f32,
    /// Battery current in amperes: positive while discharging, negative while charging.
    pub i_bat_amps: f32,
    /// Output of the boost converter that feeds the motors, in volts.
    pub v_boost_volts: f32,
    /// The charger's state.
    pub charger: ChargerStatus,
}

/// The battery gauge and charger.
pub trait Battery {
    /// Takes a measurement.
    fn read(&mut self) -> BatteryReading;
}

/// An RGB colour, 0..=255 per channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rgb {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
}

/// The robot's RGB LEDs.
pub trait Leds {
    /// Shows one colour.
    fn set_rgb(&mut self, colour: Rgb);
}

/// A board: the set of peripheral types one platform provides.
pub trait Board {
    /// WiFi radio.
    type Radio: Radio;
    /// Motor board.
    type Motors: Motors;
    /// Battery gauge and charger.
    type Battery: Battery;
    /// LEDs.
    type Leds: Leds;
    /// Time source.
    type Clock: Clock;
}

/// The peripherals of one board, owned by the [`Robot`](crate::Robot).
pub struct Peripherals<B: Board> {
    /// WiFi radio.
    pub radio: B::Radio,
    /// Motor board.
    pub motors: B::Motors,
    /// Battery gauge and charger.
    pub battery: B::Battery,
    /// LEDs.
    pub leds: B::Leds,
    /// Time source.
    pub clock: B::Clock,
}
