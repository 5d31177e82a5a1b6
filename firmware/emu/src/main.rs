//! `gritsbot-emu`: runs N emulated GRITSBots on UDP. See firmware/README.md.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

use anyhow::Context;
use clap::Parser;
use gritsbot_emu::config::{PAPER_GAP, parse_triple};
use gritsbot_emu::{ChargerPad, Emulator, EmulatorConfig, PlantConfig, Pose2};

/// Emulated GRITSBots: real firmware logic, simulated bodies, ground truth over UDP.
#[derive(Parser, Debug)]
#[command(version)]
struct Args {
    /// How many robots.
    #[arg(long, default_value_t = 1)]
    robots: usize,
    /// Where registration broadcasts go: the server's discovery address.
    #[arg(long, default_value = "127.0.0.1:4999")]
    server: SocketAddr,
    /// Local IP the robots' sockets bind to (each on an ephemeral port).
    #[arg(long, default_value = "127.0.0.1")]
    bind: Ipv4Addr,
    /// Send ground truth to this UDP port on --truth-host.
    #[arg(long)]
    truth_port: Option<u16>,
    /// Host of the ground-truth receiver.
    #[arg(long, default_value = "127.0.0.1")]
    truth_host: IpAddr,
    /// Ground-truth frames per second.
    #[arg(long, default_value_t = 30.0)]
    truth_rate_hz: f64,
    /// Initial pose "x,y,theta" (m, m, rad); give it once per robot, or not at all for a grid.
    #[arg(long = "pose", allow_hyphen_values = true)]
    poses: Vec<Pose2>,
    /// Seed of all noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Gap multipliers "a1,a2,a3" on x', y', theta' (default: the paper's 0.8645,0.8119,0.4640).
    #[arg(long, value_parser = parse_triple)]
    gap: Option<[f64; 3]>,
    /// Relative wheel slip, standard deviation over 5 ms of travel.
    #[arg(long, default_value_t = 0.02)]
    slip_std: f64,
    /// Move wheels continuously instead of in whole stepper steps, at exactly the commanded speed.
    #[arg(long)]
    no_quantize: bool,
    /// Simulation steps (and firmware polls) per second.
    #[arg(long, default_value_t = 200.0)]
    tick_hz: f64,
    /// Initial battery state of charge, 0..=1.
    #[arg(long, default_value_t = 1.0)]
    soc: f64,
    /// A charging pad "x,y,radius" (m), "x,y,radius,faulty" for a broken one
    /// (its robot reports "charging failed"); repeatable.
    #[arg(long = "charger", allow_hyphen_values = true)]
    chargers: Vec<ChargerPad>,
    /// Threads that run the robots (0: one per 50 robots, at most one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Exit after this many seconds (default: run until killed).
    #[arg(long)]
    duration_secs: Option<f64>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let config = EmulatorConfig {
        robots: args.robots,
        server: args.server,
        bind_ip: args.bind,
        truth_to: args.truth_port.map(|p| SocketAddr::new(args.truth_host, p)),
        truth_rate_hz: args.truth_rate_hz,
        poses: args.poses,
        seed: args.seed,
        plant: PlantConfig {
            gap: args.gap.unwrap_or(PAPER_GAP),
            slip_std: args.slip_std,
            whole_steps: !args.no_quantize,
        },
        tick_hz: args.tick_hz,
        initial_soc: args.soc,
        chargers: args.chargers,
        threads: args.threads,
    };
    let truth_to = config.truth_to;
    let server = config.server;
    let emu = Emulator::spawn(config).context("starting the emulator")?;
    // One JSON line on stdout, so another process learns who is where.
    let robots: Vec<serde_json::Value> = emu
        .robots()
        .iter()
        .map(|r| serde_json::json!({"id": r.id, "mac": r.mac.to_string(), "addr": r.addr.to_string()}))
        .collect();
    let ready = serde_json::json!({
        "robots": robots,
        "server": server.to_string(),
        "truth": truth_to.map(|a| a.to_string()),
    });
    println!("{ready}");
    match args.duration_secs {
        Some(s) if s.is_finite() && s >= 0.0 => std::thread::sleep(Duration::from_secs_f64(s)),
        Some(s) => anyhow::bail!("--duration-secs: {s} is not a non-negative number"),
        None => loop {
            std::thread::sleep(Duration::from_secs(3600));
        },
    }
    let counters = emu.counters();
    let rejected: u32 = counters.iter().map(|c| c.rejected()).sum();
    let accepted: u32 = counters.iter().map(|c| c.accepted).sum();
    eprintln!("gritsbot-emu: done; {accepted} messages accepted, {rejected} rejected");
    emu.shutdown();
    Ok(())
}
