//! `hwbridge`: the bridge on its own, without the twin.
//!
//! ```sh
//! hwbridge check  --config bridge.toml                 # validate config and registry
//! hwbridge status --registry robots.toml --secs 3      # who is out there, how are the links
//! hwbridge serve  --config bridge.toml --commands 127.0.0.1:6000
//! ```
//!
//! `serve` relays command batches that another process sends as UDP JSON
//! (`{"step": k, "commands": {"<id>": [v, w]}}`, see `hwbridge::replay`) with every
//! failsafe of a twin run: if the sender goes quiet for `failsafe.twin_stall_s`, every
//! robot is stopped; stale poses and dead links stop their robot.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use hwbridge::replay::CommandInput;
use hwbridge::{Bridge, BridgeConfig, BridgeReport, PoseSettings, Registry};

#[derive(Parser)]
#[command(
    name = "hwbridge",
    about = "Mirror the twin onto GRITSBots: registry, links, failsafes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a config (and its registry) and print what it sets.
    Check(Source),
    /// Register the robots that show up, watch them for a while, print their links.
    Status {
        #[command(flatten)]
        source: Source,
        /// How long to listen (s).
        #[arg(long, default_value_t = 3.0)]
        secs: f64,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Relay command batches from another process to the robots.
    Serve {
        #[command(flatten)]
        source: Source,
        /// Where command batches arrive.
        #[arg(long, default_value = "127.0.0.1:6000")]
        commands: SocketAddr,
        /// Stop after this many seconds (default: run until killed).
        #[arg(long)]
        duration_secs: Option<f64>,
        /// Print a status line this often (s).
        #[arg(long, default_value_t = 5.0)]
        status_every_s: f64,
    },
}

#[derive(Args)]
struct Source {
    /// The bridge config file.
    #[arg(long, conflicts_with = "registry")]
    config: Option<PathBuf>,
    /// A registry file alone (every other setting at its default).
    #[arg(long)]
    registry: Option<PathBuf>,
    /// Override the robot socket's address.
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// Override the tracker feed's address.
    #[arg(long)]
    pose_listen: Option<SocketAddr>,
}

impl Source {
    fn config(&self) -> Result<BridgeConfig> {
        let mut config = match (&self.config, &self.registry) {
            (Some(c), _) => BridgeConfig::load(c)?,
            (None, Some(r)) => BridgeConfig {
                registry: Registry::load(r)?,
                ..BridgeConfig::default()
            },
            (None, None) => bail!("give --config FILE or --registry FILE"),
        };
        if let Some(l) = self.listen {
            config.listen = l;
        }
        if let Some(l) = self.pose_listen {
            config.pose = PoseSettings::Tracker { listen: l };
        }
        if config.emulator.is_some() {
            bail!(
                "hwbridge runs real robots; run emulated ones with gritsbot-emu --server <listen>"
            );
        }
        Ok(config)
    }
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Check(source) => {
            let c = source.config()?;
            println!("listen {}, pose {:?}, pace {}", c.listen, c.pose, c.pace);
            println!("limits {:?}", c.limits);
            println!("failsafe {:?}", c.failsafe);
            for e in c.registry.entries() {
                let send_to = e.send_to_port.map_or("bridge".into(), |p| p.to_string());
                println!(
                    "robot {:>3}  {}  send_to {send_to}  receive_on {}",
                    e.id, e.mac, e.receive_on_port
                );
            }
            Ok(())
        }
        Command::Status { source, secs, json } => {
            let bridge = Bridge::start(&source.config()?).context("starting the bridge")?;
            let poses = bridge.pose_addr().map_or("-".into(), |a| a.to_string());
            eprintln!(
                "robots on {}, poses on {poses}, listening {secs} s",
                bridge.local_addr()
            );
            std::thread::sleep(Duration::from_secs_f64(secs.max(0.0)));
            let report = bridge.report();
            if json {
                let all = serde_json::json!({"report": report, "events": bridge.events()});
                println!("{}", serde_json::to_string_pretty(&all)?);
            } else {
                print!("{}", table(&report));
            }
            Ok(())
        }
        Command::Serve {
            source,
            commands,
            duration_secs,
            status_every_s,
        } => serve(&source.config()?, commands, duration_secs, status_every_s),
    }
}

fn serve(
    config: &BridgeConfig,
    commands: SocketAddr,
    duration_secs: Option<f64>,
    every_s: f64,
) -> Result<()> {
    let mut bridge = Bridge::start(config).context("starting the bridge")?;
    let mut input = CommandInput::bind(commands).with_context(|| format!("binding {commands}"))?;
    let poses = bridge.pose_addr().map_or("-".into(), |a| a.to_string());
    eprintln!(
        "robots on {}, poses on {poses}, commands on {}",
        bridge.local_addr(),
        input.local_addr()?
    );
    let started = Instant::now();
    let mut next_status = started;
    while duration_secs.is_none_or(|d| started.elapsed().as_secs_f64() < d) {
        if let Some(batch) = input.recv(Duration::from_millis(20))? {
            bridge.command_ids(batch.step, &batch.commands);
        }
        if Instant::now() >= next_status {
            let r = bridge.report();
            let tracked = r.robots.iter().filter(|x| x.condition.is_tracked()).count();
            eprintln!(
                "{:.0} s: {tracked}/{} tracked, stalled {}, {} malformed and {} stale batches",
                r.at_s,
                r.robots.len(),
                r.stalled,
                input.malformed,
                input.stale
            );
            next_status += Duration::from_secs_f64(every_s.max(0.1));
        }
    }
    bridge.finish();
    Ok(())
}

fn table(r: &BridgeReport) -> String {
    let mut out = format!(
        "{:>4}  {:<17}  {:<21}  {:<12}  {:>4}  {:>5}  {:>6}  {:>8}  {:>6}  {:>8}\n",
        "id", "mac", "addr", "condition", "reg", "hb", "vBat", "rtt ms", "loss", "msg/s"
    );
    let opt = |v: Option<f64>, scale: f64, digits: usize| {
        v.map_or("-".to_string(), |x| format!("{:.*}", digits, x * scale))
    };
    for x in &r.robots {
        let l = &x.link;
        out += &format!(
            "{:>4}  {:<17}  {:<21}  {:<12}  {:>4}  {:>5}  {:>6}  {:>8}  {:>6}  {:>8}\n",
            x.id,
            x.mac,
            x.addr.as_deref().unwrap_or("-"),
            serde_json::to_string(&x.condition)
                .unwrap_or_default()
                .trim_matches('"'),
            l.registrations,
            l.heartbeats,
            opt(l.battery_volts, 1.0, 2),
            opt(l.rtt_last_s, 1e3, 2),
            opt(l.loss_rate, 1.0, 2),
            opt(l.msg_rec_rate_hz, 1.0, 1),
        );
    }
    let c = &r.counters;
    out += &format!(
        "datagrams {} (malformed {}, unknown sender {}, unknown MAC {}); pose frames {} (malformed {})\n",
        c.datagrams,
        c.malformed,
        c.unknown_sender,
        c.unknown_mac,
        r.pose_source.frames,
        r.pose_source.malformed
    );
    out
}
