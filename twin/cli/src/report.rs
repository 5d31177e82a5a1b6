//! The human-readable run summary.

use std::fmt::Write;

use twin_core::pipeline::RunSummary;
use twin_core::scene::RobotKind;

/// The summary as text, one section per concern.
pub fn text(s: &RunSummary) -> String {
    let mut o = String::new();
    let w = &mut o;
    let _ = writeln!(
        w,
        "twin run: {} ({}), seed {}",
        s.scene, s.scene_file, s.seed
    );
    let _ = writeln!(
        w,
        "  {} steps, {:.2} s simulated in {:.3} s wall ({:.0}x real time)",
        s.steps, s.sim_time_s, s.wall_time_s, s.real_time_factor
    );
    let statuses: Vec<String> = s
        .safety
        .status_steps
        .iter()
        .map(|(k, v)| format!("{} {v}", k.name()))
        .collect();
    let _ = writeln!(
        w,
        "  safety filter: {} ({:?}, {:?}); steps by status: {}",
        if s.safety.enabled {
            "barriers on"
        } else {
            "barriers off"
        },
        s.safety.profile,
        s.safety.mode,
        statuses.join(", ")
    );
    if let Some(e) = &s.safety.settings {
        let _ = writeln!(
            w,
            "  barrier settings: D_s {} m, gain {}, speed limit {} m/s, projection {} m, wheel limits {}",
            e.safety_distance_m,
            e.gain,
            e.speed_limit_mps,
            e.projection_distance_m,
            if e.wheel_limits { "on" } else { "off" }
        );
        for warning in &e.warnings {
            let _ = writeln!(w, "    warning: {warning}");
        }
    }
    let _ = writeln!(
        w,
        "\n  robot  kind      damage (J)   s_i      modified  braked  mean|du| (m/s)  max|du| (m/s)"
    );
    for r in &s.robots {
        let kind = match r.kind {
            RobotKind::Virtual => "virtual",
            RobotKind::Physical => "physical",
        };
        let _ = writeln!(
            w,
            "  {:>5}  {:<8}  {:>10.6}  {:>7.3}  {:>8}  {:>6}  {:>14.5}  {:>13.5}",
            r.id,
            kind,
            r.damage_j,
            r.safety_score,
            r.modified_steps,
            r.braked_steps,
            r.mean_deviation_mps,
            r.max_deviation_mps
        );
    }
    let _ = writeln!(
        w,
        "\n  damage D = {:.6} J, safety score S = {:.3}",
        s.damage_j, s.safety_score
    );
    let _ = writeln!(
        w,
        "  {}",
        if s.may_run_without_barriers {
            "may run without online barriers (S > 0 and every s_i > 0)"
        } else {
            "may NOT run without online barriers (S <= 0 or some s_i <= 0)"
        }
    );
    match s.min_pair_distance_m {
        Some(d) => {
            let _ = writeln!(
                w,
                "  closest approach of two robots: {d:.4} m between centres"
            );
        }
        None => {
            let _ = writeln!(w, "  closest approach: (one robot)");
        }
    }
    let c = &s.checks;
    let _ = writeln!(
        w,
        "\n  end-of-run checks: {} steps outside boundaries, {} steps too close, {} steps over actuator limits",
        c.outside_boundaries_steps, c.too_close_steps, c.actuator_limit_steps
    );
    for e in &s.verdict.errors {
        let _ = writeln!(w, "    error: {e}");
    }
    for e in &s.verdict.warnings {
        let _ = writeln!(w, "    warning: {e}");
    }
    let _ = writeln!(w, "  {}", s.verdict.message);
    let t = &s.stage_time_s;
    let total = t.total().max(1e-12);
    let _ = writeln!(w, "\n  time per stage (ms per step, share):");
    for stage in twin_core::pipeline::Stage::ALL {
        let (name, v) = (stage.name(), t.get(stage));
        let _ = writeln!(
            w,
            "    {name:<8} {:>9.4} ms  {:>5.1} %",
            1e3 * v / s.steps.max(1) as f64,
            100.0 * v / total
        );
    }
    o
}
