//! The emulator's settings, validated once before anything is bound.

use std::net::{Ipv4Addr, SocketAddr};
use std::str::FromStr;

use firmware::MacAddress;
use firmware::robot::DEFAULT_SERVER_PORT;

/// Most robots one emulator runs.
pub const MAX_ROBOTS: usize = 1000;
/// With `threads = 0`, one thread per this many robots (at most one per core).
pub const ROBOTS_PER_THREAD: usize = 50;

/// The paper's measured gap between commanded and observed motion:
/// `x' = 0.8645 v cos(theta)`, `y' = 0.8119 v sin(theta)`, `theta' = 0.4640 omega`.
pub const PAPER_GAP: [f64; 3] = [0.8645, 0.8119, 0.4640];

/// A pose in the arena frame (metres, radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2 {
    /// Metres.
    pub x_m: f64,
    /// Metres.
    pub y_m: f64,
    /// Radians.
    pub theta_rad: f64,
}

/// A wireless charging pad: a robot whose centre is within `radius_m` of `(x_m, y_m)`
/// charges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChargerPad {
    /// Metres.
    pub x_m: f64,
    /// Metres.
    pub y_m: f64,
    /// Metres.
    pub radius_m: f64,
    /// A broken pad: a robot on it gets power, and its charger reports a
    /// fault ("charging failed") instead of charging.
    pub faulty: bool,
}

/// How the simulated robot departs from the commanded motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantConfig {
    /// Multipliers on the unicycle's rates `[x', y', theta']` (the paper's alphas).
    pub gap: [f64; 3],
    /// Standard deviation of a wheel's relative slip over 5 ms of travel
    /// (dimensionless); scaled with `sqrt(5 ms / dt)` so that the accumulated error
    /// does not depend on the step size. Zero for no noise.
    pub slip_std: f64,
    /// Move the wheels in whole stepper steps (1/60 rev) rather than continuously.
    pub whole_steps: bool,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            gap: PAPER_GAP,
            slip_std: 0.02,
            whole_steps: true,
        }
    }
}

/// Everything [`Emulator::spawn`](crate::Emulator::spawn) needs.
#[derive(Clone, Debug, PartialEq)]
pub struct EmulatorConfig {
    /// How many robots.
    pub robots: usize,
    /// Where the robots' registration "broadcasts" go (on loopback there is no
    /// broadcast: this stands for the network's broadcast address).
    pub server: SocketAddr,
    /// Local IP the robots' sockets bind to (each on an ephemeral port).
    pub bind_ip: Ipv4Addr,
    /// Where the ground-truth stream goes, if anywhere.
    pub truth_to: Option<SocketAddr>,
    /// Ground-truth frames per second.
    pub truth_rate_hz: f64,
    /// Initial poses, one per robot; empty places them on a grid.
    pub poses: Vec<Pose2>,
    /// Seed of every noise draw (robot `i` uses stream `i`).
    pub seed: u64,
    /// The simulated robot's departure from the commanded motion.
    pub plant: PlantConfig,
    /// Simulation steps (and firmware polls) per second.
    pub tick_hz: f64,
    /// Initial battery state of charge, 0..=1.
    pub initial_soc: f64,
    /// Charging pads.
    pub chargers: Vec<ChargerPad>,
    /// Threads that run the robots, each a consecutive share of them; 0: one per
    /// [`ROBOTS_PER_THREAD`] robots, at most one per core (see
    /// [`threads_used`](Self::threads_used)).
    pub threads: usize,
}

impl Default for EmulatorConfig {
    fn default() -> Self {
        Self {
            robots: 1,
            server: SocketAddr::from((Ipv4Addr::LOCALHOST, DEFAULT_SERVER_PORT)),
            bind_ip: Ipv4Addr::LOCALHOST,
            truth_to: None,
            truth_rate_hz: 30.0,
            poses: Vec::new(),
            seed: 0,
            plant: PlantConfig::default(),
            tick_hz: 200.0,
            initial_soc: 1.0,
            chargers: Vec::new(),
            threads: 0,
        }
    }
}

/// A setting that cannot work, named.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConfigError {
    /// `robots` is zero or above [`MAX_ROBOTS`].
    #[error("robots: {0} is not in 1..={MAX_ROBOTS}")]
    Robots(usize),
    /// `poses` has the wrong length.
    #[error("poses: {got} given for {robots} robots (give one per robot, or none for a grid)")]
    PoseCount {
        /// Poses given.
        got: usize,
        /// Robots configured.
        robots: usize,
    },
    /// A number that must be finite and in a range is not.
    #[error("{field}: {value} is out of range ({expected})")]
    OutOfRange {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), ConfigError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field,
            value,
            expected,
        })
    }
}

impl EmulatorConfig {
    /// Checks every setting; the first bad one is named.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.robots == 0 || self.robots > MAX_ROBOTS {
            return Err(ConfigError::Robots(self.robots));
        }
        if !self.poses.is_empty() && self.poses.len() != self.robots {
            return Err(ConfigError::PoseCount {
                got: self.poses.len(),
                robots: self.robots,
            });
        }
        for p in &self.poses {
            for v in [p.x_m, p.y_m, p.theta_rad] {
                check("poses", v, true, "finite")?;
            }
        }
        let r = self.truth_rate_hz;
        check("truth_rate_hz", r, r > 0.0 && r <= 1000.0, "0 < hz <= 1000")?;
        let t = self.tick_hz;
        check(
            "tick_hz",
            t,
            (10.0..=10_000.0).contains(&t),
            "10..=10000 Hz",
        )?;
        let s = self.initial_soc;
        check("initial_soc", s, (0.0..=1.0).contains(&s), "0..=1")?;
        for g in self.plant.gap {
            check("gap", g, (0.0..=2.0).contains(&g), "0..=2 per rate")?;
        }
        let n = self.plant.slip_std;
        check("slip_std", n, (0.0..=1.0).contains(&n), "0..=1")?;
        for c in &self.chargers {
            check("chargers", c.x_m, true, "finite")?;
            check("chargers", c.y_m, true, "finite")?;
            check("chargers", c.radius_m, c.radius_m > 0.0, "radius > 0")?;
        }
        Ok(())
    }

    /// How many threads run the robots: `threads`, or with 0 one per
    /// [`ROBOTS_PER_THREAD`] robots and at most one per core; never more than
    /// there are robots, at least one.
    pub fn threads_used(&self) -> usize {
        let wanted = match self.threads {
            0 => {
                let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
                self.robots.div_ceil(ROBOTS_PER_THREAD).min(cores)
            }
            n => n,
        };
        wanted.clamp(1, self.robots.max(1))
    }

    /// Robot `i`'s initial pose: the configured one, or its place on the grid.
    pub fn initial_pose(&self, i: usize) -> Pose2 {
        self.poses.get(i).copied().unwrap_or_else(|| grid_pose(i))
    }
}

/// The default layout: rows of 10 robots, 0.3 m apart, facing +x, filling the
/// 3.2 x 2.0 m arena from its lower left (x from -1.35 m, y from -0.75 m); 60 robots
/// fit inside the arena, more continue the rows beyond it.
pub fn grid_pose(i: usize) -> Pose2 {
    let col = (i % 10) as f64;
    let row = (i / 10) as f64;
    Pose2 {
        x_m: -1.35 + 0.3 * col,
        y_m: -0.75 + 0.3 * row,
        theta_rad: 0.0,
    }
}

/// Robot `i`'s MAC: `02:47:52` (locally administered, "GR") then `i` in 24 bits.
pub fn mac_for_index(i: usize) -> MacAddress {
    let i = i as u32;
    MacAddress([0x02, 0x47, 0x52, (i >> 16) as u8, (i >> 8) as u8, i as u8])
}

/// Parses `a,b,c` into three finite numbers (for CLI flags).
pub fn parse_triple(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected three comma-separated numbers, got {s:?}"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = f64::from_str(p).map_err(|_| format!("{p:?} is not a number"))?;
        if !o.is_finite() {
            return Err(format!("{p:?} is not finite"));
        }
    }
    Ok(out)
}

impl FromStr for Pose2 {
    type Err = String;
    /// `x,y,theta` in metres and radians.
    fn from_str(s: &str) -> Result<Self, String> {
        let [x_m, y_m, theta_rad] = parse_triple(s)?;
        Ok(Pose2 {
            x_m,
            y_m,
            theta_rad,
        })
    }
}

impl FromStr for ChargerPad {
    type Err = String;
    /// `x,y,radius` in metres, then `,faulty` for a broken pad.
    fn from_str(s: &str) -> Result<Self, String> {
        let (numbers, faulty) = match s.rsplit_once(',') {
            Some((rest, last)) if last.trim() == "faulty" => (rest, true),
            _ => (s, false),
        };
        let [x_m, y_m, radius_m] = parse_triple(numbers)?;
        Ok(ChargerPad {
            x_m,
            y_m,
            radius_m,
            faulty,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pad_is_three_numbers_then_maybe_faulty() {
        let good: ChargerPad = "-1.2, 0.8, 0.02".parse().unwrap();
        assert_eq!(
            good,
            ChargerPad {
                x_m: -1.2,
                y_m: 0.8,
                radius_m: 0.02,
                faulty: false
            }
        );
        let broken: ChargerPad = "-1.2,0.8,0.02, faulty".parse().unwrap();
        assert!(broken.faulty && broken.x_m == -1.2);
        assert!("-1.2,0.8,0.02,broken".parse::<ChargerPad>().is_err());
        assert!("-1.2,0.8".parse::<ChargerPad>().is_err());
    }

    #[test]
    fn macs_are_deterministic_and_distinct() {
        assert_eq!(mac_for_index(0).to_string(), "02:47:52:00:00:00");
        assert_eq!(mac_for_index(19).to_string(), "02:47:52:00:00:13");
        assert_eq!(mac_for_index(0x1_0203).to_string(), "02:47:52:01:02:03");
    }

    #[test]
    fn threads_follow_the_robots_and_the_cores() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let with = |robots, threads| {
            EmulatorConfig {
                robots,
                threads,
                ..EmulatorConfig::default()
            }
            .threads_used()
        };
        assert_eq!(with(1, 0), 1);
        assert_eq!(with(100, 0), 2.min(cores));
        assert_eq!(with(1000, 0), 20.min(cores));
        assert_eq!(with(10, 4), 4);
        assert_eq!(with(3, 8), 3);
    }

    #[test]
    fn validation_names_the_field() {
        let ok = EmulatorConfig::default();
        assert_eq!(ok.validate(), Ok(()));
        let bad = EmulatorConfig {
            robots: 0,
            ..ok.clone()
        };
        assert_eq!(bad.validate(), Err(ConfigError::Robots(0)));
        let bad = EmulatorConfig {
            robots: 2,
            poses: vec![Pose2::default()],
            ..ok.clone()
        };
        assert!(matches!(
            bad.validate(),
            Err(ConfigError::PoseCount { got: 1, robots: 2 })
        ));
        let bad = EmulatorConfig {
            tick_hz: f64::NAN,
            ..ok.clone()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("tick_hz")
        );
        let bad = EmulatorConfig {
            initial_soc: 1.5,
            ..ok
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("initial_soc")
        );
    }

    #[test]
    fn parses_cli_triples() {
        let p: Pose2 = "0.5, -0.25,1.57".parse().unwrap();
        assert_eq!(
            p,
            Pose2 {
                x_m: 0.5,
                y_m: -0.25,
                theta_rad: 1.57
            }
        );
        assert!("1,2".parse::<Pose2>().is_err());
        assert!("1,2,x".parse::<Pose2>().is_err());
        assert!("1,2,inf".parse::<ChargerPad>().is_err());
    }

    #[test]
    fn grid_fits_the_arena() {
        for i in 0..60 {
            let p = grid_pose(i);
            assert!(p.x_m.abs() < 1.6 && p.y_m.abs() < 1.0, "{i}: {p:?}");
        }
    }
}
