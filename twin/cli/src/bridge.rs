//! `twin run <scene|script> --bridge <config>`: a mixed experiment. The scene's
//! robots of kind `physical` (a script's: those `--physical` names, default all)
//! are driven through an `hwbridge` bridge (real GRITSBots, or
//! emulated ones when the config has an `[emulator]` table) and followed in the
//! twin as kinematic bodies; the virtual ones are simulated as always. The bridge
//! paces the run in real time. `<out>/bridge.json` holds the bridge's final report
//! (every robot's link and counters) and its events (registrations, losses,
//! failsafe stops and why).

use std::path::{Path, PathBuf};

use hwbridge::{Bridge, BridgeConfig, BridgeHandle};
use twin_core::pipeline::Twin;
use twin_core::scene::{Charger, RobotKind, RobotSpec, Scene};

use crate::Failure;

/// Attaches the bridge named by `config` (if any) to `twin`: registers and waits
/// for every physical robot of `scene`, then hands the bridge to the twin.
pub fn attach(
    twin: Twin,
    scene: &Scene,
    config: Option<&Path>,
) -> Result<(Twin, Option<BridgeHandle>), Failure> {
    let Some(path) = config else {
        return Ok((twin, None));
    };
    let (bridge, handle) = ready(scene, path)?;
    Ok((twin.with_fleet(Box::new(bridge)), Some(handle)))
}

/// The bridge of the config at `path`, started for `scene`'s physical robots
/// (emulated ones boot at their scene poses), each attached, registered and
/// tracked; with its handle for the report.
pub fn ready(scene: &Scene, path: &Path) -> Result<(Bridge, BridgeHandle), Failure> {
    let config = BridgeConfig::load(path).map_err(Failure::input)?;
    let physical = physical(scene, &|r| r.pose)?;
    let mut bridge = start(config, &scene.chargers, &physical)?;
    let ids: Vec<u32> = physical.iter().map(|r| r.0).collect();
    bridge.attach(&ids).map_err(Failure::input)?;
    eprintln!(
        "bridge: listening on {}, waiting for {} physical robot(s)",
        bridge.local_addr(),
        ids.len()
    );
    bridge.wait_ready(None).map_err(Failure::run)?;
    let handle = bridge.handle();
    Ok((bridge, handle))
}

/// The scene's physical robots: `(id, where an emulated one boots)`, the id
/// as the bridge knows the robot (a physical robot's scene id is its own);
/// an error when there are none.
pub fn physical(
    scene: &Scene,
    boot_at: &dyn Fn(&RobotSpec) -> [f64; 3],
) -> Result<Vec<(u32, [f64; 3])>, Failure> {
    let physical: Vec<(u32, [f64; 3])> = scene
        .robots
        .iter()
        .filter(|r| r.kind == RobotKind::Physical)
        .map(|r| (r.id.get(), boot_at(r)))
        .collect();
    if physical.is_empty() {
        return Err(Failure::input(format!(
            "{}: --bridge needs robots of kind \"physical\"; the scene has none",
            scene.file.display()
        )));
    }
    Ok(physical)
}

/// Starts the bridge of `config` for the `physical` robots (emulated ones
/// boot where `physical` says, in an arena with the charging `pads`),
/// attaching none yet.
pub fn start(
    mut config: BridgeConfig,
    pads: &[Charger],
    physical: &[(u32, [f64; 3])],
) -> Result<Bridge, Failure> {
    // The emulated arena is the twin's: its pads charge the emulated robots
    // unless the config names pads of its own.
    if let Some(e) = &mut config.emulator
        && e.chargers.is_empty()
    {
        e.chargers = pads
            .iter()
            .map(|c| hwbridge::config::EmulatedPad {
                position: c.position,
                radius_m: c.tolerance_m,
                faulty: c.faulty,
            })
            .collect();
    }
    let bridge = if config.emulator.is_some() {
        Bridge::start_emulated(&config, physical)
    } else {
        Bridge::start(&config)
    };
    bridge.map_err(Failure::run)
}

/// Writes `<out>/bridge.json` (report and events) for a bridged run.
pub fn write_report(handle: Option<&BridgeHandle>, out: &Path) -> Result<Option<PathBuf>, Failure> {
    let Some(handle) = handle else {
        return Ok(None);
    };
    let json = serde_json::json!({
        "report": handle.report(),
        "events": handle.events(),
    });
    let path = out.join("bridge.json");
    let text = serde_json::to_string_pretty(&json).expect("reports serialize");
    std::fs::write(&path, text)
        .map_err(|e| Failure::run(format!("cannot write {}: {e}", path.display())))?;
    Ok(Some(path))
}
