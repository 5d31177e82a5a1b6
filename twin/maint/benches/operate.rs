//! Continuous operation at scale (issue 15): a fleet of 20 robots on the
//! arena's 20 reachable charger slots, 24 simulated hours of 6-minute
//! cycles (3 minutes of experiment), faults on (freeze 1 %, pad 0.5 %, miss
//! 2 % per robot and experiment). Two experiments: the paper's 3-robot one
//! (`scenes/operate3.toml`) and the 10-robot crossing swap
//! (`scenes/swap10.toml`, barriers on throughout). Target: <= 60 s of wall
//! time for the 24 hours.
//!
//! The baseline, in the same run: the same number of experiments simulated
//! alone (a fresh twin each, `experiment_s` of steps, no drive-in, docking
//! or charging), what the experiments cost without maintenance.
//!
//! `cargo bench -p twin-maint --bench operate [-- HOURS]`

use std::path::Path;
use std::time::Instant;

use twin_core::control::ControllerRegistry;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;
use twin_maint::operate::{FaultRates, OperateSettings, operate};

fn scene(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn main() {
    let hours: f64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(24.0);
    let registry = ControllerRegistry::builtin();
    println!(
        "twin operate: 20 robots, {hours} h simulated, 6-minute cycles of 180 s experiments, faults on\n"
    );
    println!(
        "  experiment            cycles  experiments  skipped  success  steps (M)  wall s  experiments alone s  ratio"
    );
    for file in ["operate3.toml", "swap10.toml"] {
        let s = scene(file);
        let settings = OperateSettings {
            robots: 20,
            chargers: 20,
            duration_s: hours * 3600.0,
            experiment_s: 180.0,
            cycle_s: 360.0,
            faults: FaultRates {
                freeze: 0.01,
                pad: 0.005,
                miss: 0.02,
            },
            seed: 1,
            ..OperateSettings::default()
        };
        let mut steps = 0u64;
        let t = Instant::now();
        let r = operate(
            &s,
            &mut |seed| Ok(registry.build_seeded(&s, seed)?),
            &settings,
            &mut |_| steps += 1,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let wall = t.elapsed().as_secs_f64();

        // The baseline: the experiments alone.
        let experiment_steps = (settings.experiment_s / s.dt_s).round() as u64;
        let t = Instant::now();
        for k in 0..r.experiments {
            let mut twin = Twin::new(&s, &registry, u64::from(k)).unwrap();
            for _ in 0..experiment_steps {
                let _ = twin.step();
            }
        }
        let alone = t.elapsed().as_secs_f64();
        println!(
            "  {:<20}  {:>6}  {:>11}  {:>7}  {:>6.1}%  {:>9.2}  {:>6.1}  {:>19.1}  {:>5.2}",
            format!("{} ({} robots)", s.name, s.robots.len()),
            r.cycles,
            r.experiments,
            r.skipped,
            100.0 * r.success_rate,
            steps as f64 / 1e6,
            wall,
            alone,
            wall / alone.max(1e-9)
        );
    }
}
