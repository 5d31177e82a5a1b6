//! Command latency of the bridge: N emulated GRITSBots (default 100) at 30 Hz over
//! loopback, against a raw UDP round trip measured in the same run.
//!
//! ```sh
//! cargo bench -p hwbridge --bench latency                  # 100 robots, 10 s per row
//! cargo bench -p hwbridge --bench latency -- --robots 20 --secs 5
//! ```
//!
//! Every step, each robot gets its velocity command. The command's latency is
//! measured one way: from the moment the step's commands were handed to the bridge
//! to the moment each robot's firmware took its new command (its drive changed: the
//! bench's speed alternates by 1 mm/s from step to step), on this host's clock (the
//! emulator's robots run in this process).
//!
//! The probes (msgType 22, which the firmware answers) follow the commands
//! [`hwbridge::PROBES_AFTER_COMMANDS`] later, from the bridge's I/O thread; their
//! round trip, timed from each probe's send, is the link's health (at the command
//! rate here: a probe follows every step). It ends when the reply reaches this host
//! (the kernel's receive timestamp, as `ping` measures); how long replies then
//! wait for the I/O thread to read them is its own row. Losses compare what the
//! bridge sent each robot with what the robot's firmware counted as received.
//!
//! The emulator's robots react when a datagram arrives and also poll at their tick
//! rate; a row per tick rate shows what the ticks still cost. One run has the
//! bridge at `realtime_priority = 20` (its caller and I/O thread under
//! `SCHED_FIFO`; the emulator stays at normal priority), or says why it was
//! refused. A last run has the probes at the bridge's default rate (10 Hz: one
//! step in three), as a run outside this bench sends them.
//!
//! Two more baselines bound the `command()` call from below: the step's commands
//! (one datagram a robot) through the bridge's own batched send with nothing else
//! in the process, read after the batch or by a thread as they arrive (on loopback
//! the sender also does the receiving side's kernel work).
//!
//! After the table, each thread's CPU time and run-queue wait per step (Linux
//! `schedstat`), over the measured seconds: on a shared machine the wait is where
//! a long tail comes from.

use std::collections::BTreeMap;
use std::net::UdpSocket;
use std::time::{Duration, Instant};

use gritsbot_emu::{Emulator, EmulatorConfig};
use hwbridge::latency::{Histogram, LatencySummary};
use hwbridge::{Bridge, BridgeConfig, PoseSettings, Registry};

const DT_S: f64 = 1.0 / 30.0;

struct Row {
    name: String,
    latency: LatencySummary,
    sent: u64,
    lost: u64,
    note: String,
}

/// Each thread's time on a CPU and waiting for one (ns), by role; empty where
/// `/proc/self/task/*/schedstat` cannot be read.
#[derive(Default)]
struct ThreadTimes(BTreeMap<&'static str, (u64, u64)>);

impl ThreadTimes {
    fn now() -> ThreadTimes {
        let mut times = ThreadTimes::default();
        let pid = std::process::id().to_string();
        let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
            return times;
        };
        for task in tasks.flatten() {
            let dir = task.path();
            let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
            let role = match comm.trim() {
                "hwbridge-io" => "bridge I/O thread",
                "gritsbot-emu" => "emulator (all robots)",
                _ if task.file_name() == pid.as_str() => "caller (observe, command)",
                _ => "other",
            };
            let stat = std::fs::read_to_string(dir.join("schedstat")).unwrap_or_default();
            let mut fields = stat
                .split_whitespace()
                .map(|f| f.parse::<u64>().unwrap_or(0));
            let (cpu, wait) = (fields.next().unwrap_or(0), fields.next().unwrap_or(0));
            let t = times.0.entry(role).or_default();
            t.0 += cpu;
            t.1 += wait;
        }
        times
    }

    /// Per step (ms) since `earlier`, by role: `(role, cpu_ms, wait_ms)`.
    fn per_step_since(&self, earlier: &ThreadTimes, steps: u64) -> Vec<(&'static str, f64, f64)> {
        self.0
            .iter()
            .map(|(role, &(cpu, wait))| {
                let (cpu0, wait0) = earlier.0.get(role).copied().unwrap_or_default();
                let per_step_ms = |ns: u64| ns as f64 * 1e-6 / steps.max(1) as f64;
                (
                    *role,
                    per_step_ms(cpu.saturating_sub(cpu0)),
                    per_step_ms(wait.saturating_sub(wait0)),
                )
            })
            .collect()
    }
}

fn raw_udp_round_trip(samples: usize) -> Row {
    let a = UdpSocket::bind("127.0.0.1:0").unwrap();
    let b = UdpSocket::bind("127.0.0.1:0").unwrap();
    let to_b = b.local_addr().unwrap();
    b.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    a.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let echo = std::thread::spawn(move || {
        let mut buf = [0u8; 600];
        while let Ok((n, from)) = b.recv_from(&mut buf) {
            if n == 0 {
                return;
            }
            let _ = b.send_to(&buf[..n], from);
        }
    });
    let payload = br#"{"msgType":3,"v":0.1,"w":0.5}"#;
    let mut h = Histogram::default();
    let mut buf = [0u8; 600];
    let mut lost = 0;
    for _ in 0..samples {
        let t0 = Instant::now();
        a.send_to(payload, to_b).unwrap();
        match a.recv_from(&mut buf) {
            Ok(_) => h.record(t0.elapsed().as_secs_f64()),
            Err(_) => lost += 1,
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    a.send_to(&[], to_b).unwrap();
    let _ = echo.join();
    Row {
        name: "raw UDP round trip (baseline)".into(),
        latency: h.summary(),
        sent: samples as u64,
        lost,
        note: "one socket pair, blocking echo thread".into(),
    }
}

/// The floor of a `command()` call: the step's datagrams (a command for each of
/// `robots` sockets) through the bridge's own batched send, without the bridge's
/// state, encoding or lock; `reader`: a thread takes them in as they arrive (as the
/// emulator does), else nobody reads until the batch is out.
fn send_floor(robots: usize, steps: usize, reader: bool) -> Row {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let sockets: Vec<UdpSocket> = (0..robots)
        .map(|_| {
            let s = UdpSocket::bind("127.0.0.1:0").unwrap();
            s.set_nonblocking(true).unwrap();
            s
        })
        .collect();
    let addrs: Vec<_> = sockets.iter().map(|s| s.local_addr().unwrap()).collect();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let command = br#"{"msgType":3,"v":0.05,"w":0.5}"#;
    let batch: Vec<(std::net::SocketAddr, &[u8])> =
        addrs.iter().map(|a| (*a, &command[..])).collect();
    let drain = |sockets: &[UdpSocket]| {
        let mut buf = [0u8; 600];
        let mut n = 0u64;
        for s in sockets {
            while s.recv_from(&mut buf).is_ok() {
                n += 1;
            }
        }
        n
    };
    let stop = Arc::new(AtomicBool::new(false));
    let taker = reader.then(|| {
        let sockets: Vec<UdpSocket> = sockets.iter().map(|s| s.try_clone().unwrap()).collect();
        let stop = Arc::clone(&stop);
        std::thread::spawn(move || {
            use rustix::event::{PollFd, PollFlags, Timespec, poll};
            let timeout = Timespec {
                tv_sec: 0,
                tv_nsec: 50_000_000,
            };
            let mut got = 0;
            while !stop.load(Ordering::Relaxed) {
                let mut fds: Vec<PollFd<'_>> = sockets
                    .iter()
                    .map(|s| PollFd::new(s, PollFlags::IN))
                    .collect();
                let _ = poll(&mut fds, Some(&timeout));
                let ready: Vec<bool> = fds.iter().map(|f| !f.revents().is_empty()).collect();
                for (s, _) in sockets.iter().zip(ready).filter(|(_, r)| *r) {
                    got += drain(std::slice::from_ref(s));
                }
            }
            got
        })
    });
    let mut h = Histogram::default();
    let mut refused = 0;
    let mut received = 0;
    for _ in 0..steps {
        let t0 = Instant::now();
        refused += hwbridge::send_datagrams(&tx, &batch);
        h.record(t0.elapsed().as_secs_f64());
        std::thread::sleep(Duration::from_millis(10));
        if !reader {
            received += drain(&sockets);
        }
    }
    stop.store(true, Ordering::Relaxed);
    if let Some(t) = taker {
        received += t.join().unwrap();
    }
    let sent = (steps * batch.len()) as u64;
    Row {
        name: format!(
            "floor: {} datagrams to {robots} sockets, {}",
            batch.len(),
            if reader {
                "read as they arrive"
            } else {
                "read after"
            }
        ),
        latency: h.summary(),
        sent,
        lost: sent.saturating_sub(received) + refused,
        note: "the bridge's send alone (no state, lock or encoding); cf. command() call".into(),
    }
}

fn bridge_run(
    robots: usize,
    secs: f64,
    tick_hz: f64,
    realtime: Option<u8>,
    probe_hz: f64,
) -> (Vec<Row>, Vec<(&'static str, f64, f64)>) {
    let config = BridgeConfig {
        registry: Registry::for_emulator(&(0..robots as u32).collect::<Vec<_>>()).unwrap(),
        listen: "127.0.0.1:0".parse().unwrap(),
        pose: PoseSettings::Tracker {
            listen: "127.0.0.1:0".parse().unwrap(),
        },
        failsafe: hwbridge::FailsafeLimits {
            // At the command rate (30 Hz), a probe follows every step.
            probe_hz,
            link_timeout_s: 1.0,
            ready_timeout_s: 30.0,
            ..Default::default()
        },
        realtime_priority: realtime,
        ..BridgeConfig::default()
    };
    let mut bridge = Bridge::start(&config).unwrap();
    let priority = match (realtime, realtime_refused(&bridge)) {
        (None, _) => String::new(),
        (Some(p), None) => format!(", bridge SCHED_FIFO {p}"),
        (Some(p), Some(why)) => format!(", real-time priority {p} refused ({why})"),
    };
    let emu = Emulator::spawn(EmulatorConfig {
        robots,
        server: bridge.local_addr(),
        truth_to: bridge.pose_addr(),
        tick_hz,
        seed: 1,
        ..EmulatorConfig::default()
    })
    .unwrap();
    bridge.wait_ready(None).unwrap();
    // One second of warm-up, then measure.
    let steps = ((secs + 1.0) / DT_S) as u64;
    let warm_up = (1.0 / DT_S) as u64;
    let mut call = Histogram::default();
    // A new command every step (the speed alternates by 1 mm/s), so that each
    // step's command changes every robot's drive.
    let commands = |step: u64| -> Vec<[f64; 2]> {
        let v = if step.is_multiple_of(2) { 0.05 } else { 0.051 };
        (0..robots)
            .map(|i| [v, if i % 2 == 0 { 0.5 } else { -0.5 }])
            .collect()
    };
    let mut threads_at_warm_up = ThreadTimes::default();
    // One way: from the moment the step's commands were handed to the bridge to
    // the moment each robot's firmware took its new command (its drive changed),
    // read on this host's clock from the emulator a step later; a robot whose drive
    // has not changed since is counted missed.
    let mut one_way = Histogram::default();
    let mut missed = 0u64;
    let mut handed: Option<Instant> = None;
    for step in 0..steps {
        if step == warm_up {
            bridge.reset_rtt();
            threads_at_warm_up = ThreadTimes::now();
        }
        bridge.observe(step as f64 * DT_S);
        if let Some(t0) = handed {
            for at in emu.drive_change_times() {
                match at.and_then(|at| at.checked_duration_since(t0)) {
                    Some(latency) => one_way.record(latency.as_secs_f64()),
                    None => missed += 1,
                }
            }
        }
        let t0 = Instant::now();
        bridge.command(step, &commands(step));
        if step >= warm_up {
            call.record(t0.elapsed().as_secs_f64());
            handed = Some(t0);
        }
    }
    let threads = ThreadTimes::now().per_step_since(&threads_at_warm_up, steps - warm_up);
    bridge.finish();
    // Let the last datagrams land before counting.
    std::thread::sleep(Duration::from_millis(300));
    let report = bridge.report();
    let received: u64 = emu.counters().iter().map(|c| u64::from(c.datagrams)).sum();
    let sent: u64 = report.robots.iter().map(|r| r.link.datagrams_sent).sum();
    let probes_sent: u64 = report.robots.iter().map(|r| r.link.probes_sent).sum();
    let answered: u64 = report.robots.iter().map(|r| r.link.probes_answered).sum();
    let lost_probes = probes_sent.saturating_sub(answered);
    let probes = if probe_hz >= 30.0 {
        String::new()
    } else {
        format!(", probes {probe_hz} Hz")
    };
    let priority = format!("{probes}{priority}");
    let rtt = Row {
        name: format!("probe -> robot -> reply, {robots} robots, emulator {tick_hz} Hz{priority}"),
        latency: report.rtt,
        sent,
        lost: sent.saturating_sub(received),
        note: format!(
            "{lost_probes} probe replies missing; emulator fell behind {} times",
            emu.long_steps()
        ),
    };
    let applied = Row {
        name: format!("command -> applied by the robot, one way ({tick_hz} Hz{priority})"),
        latency: one_way.summary(),
        sent: one_way.summary().count + missed,
        lost: missed,
        note: "robot clock = this host's; lost: drive unchanged a step later".into(),
    };
    let read_delay = Row {
        name: format!("reply arrived -> read by the bridge ({tick_hz} Hz{priority})"),
        latency: report.reply_read_delay,
        sent: report.reply_read_delay.count,
        lost: 0,
        note: "not in the round trip above".into(),
    };
    let send = Row {
        name: format!("command() call, {robots} robots ({tick_hz} Hz{priority})"),
        latency: call.summary(),
        sent: call.summary().count,
        lost: 0,
        note: format!(
            "{robots} datagrams per call; {:.1} a step in all with the I/O thread's",
            sent as f64 / steps as f64
        ),
    };
    (vec![applied, rtt, read_delay, send], threads)
}

/// Why the bridge's threads were not raised to real-time priority, if they were not.
fn realtime_refused(bridge: &Bridge) -> Option<String> {
    bridge.events().iter().find_map(|e| match &e.kind {
        hwbridge::EventKind::Realtime {
            refused: Some(why), ..
        } => Some(why.clone()),
        _ => None,
    })
}

fn arg(args: &[String], name: &str, default: f64) -> f64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let robots = arg(&args, "--robots", 100.0) as usize;
    let secs = arg(&args, "--secs", 10.0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let load = load.split_whitespace().next().unwrap_or("?").to_string();
    println!(
        "hwbridge latency: {robots} robots at 30 Hz, {secs} s per row, loopback, \
         {cores} cores, load average {load}"
    );
    let mut rows = vec![
        raw_udp_round_trip(3000),
        send_floor(robots, 300, false),
        send_floor(robots, 300, true),
    ];
    let mut threads = Vec::new();
    let default_probes = hwbridge::FailsafeLimits::default().probe_hz;
    for (tick_hz, realtime, probe_hz) in [
        (2000.0, None, 30.0),
        (200.0, None, 30.0),
        (200.0, Some(20), 30.0),
        (200.0, None, default_probes),
    ] {
        let (run_rows, t) = bridge_run(robots, secs, tick_hz, realtime, probe_hz);
        rows.extend(run_rows);
        threads.push((tick_hz, realtime, probe_hz, t));
    }
    println!();
    println!(
        "{:<78} {:>9} {:>9} {:>9} {:>8} {:>6}  note",
        "path", "p50 ms", "p99 ms", "max ms", "sent", "lost"
    );
    for r in &rows {
        println!(
            "{:<78} {:>9.3} {:>9.3} {:>9.3} {:>8} {:>6}  {}",
            r.name,
            r.latency.p50_s * 1e3,
            r.latency.p99_s * 1e3,
            r.latency.max_s * 1e3,
            r.sent,
            r.lost,
            r.note
        );
    }
    for (tick_hz, realtime, probe_hz, t) in &threads {
        println!();
        let priority = realtime.map_or(String::new(), |p| format!(", realtime_priority {p}"));
        let priority = format!("{priority}, probes {probe_hz} Hz");
        println!(
            "{:<60} {:>9} {:>9}",
            format!("per step, emulator {tick_hz} Hz{priority}"),
            "CPU ms",
            "wait ms"
        );
        for (role, cpu_ms, wait_ms) in t {
            println!("{role:<60} {cpu_ms:>9.3} {wait_ms:>9.3}");
        }
    }
}
