//! Centralized stage "solve": the clusters whose nominal command violates a
//! row, each solved exactly by the dual active-set method (`active_set`)
//! over all its rows (clusters of [`INTERIOR_MIN_ROBOTS`] or more first by
//! the interior-point method, `interior`); clusters it gives up on (and every cluster with
//! [`active_set(false)`](crate::BarrierConfigBuilder::active_set)) are solved
//! lazily over a working set of rows with clarabel.
//!
//! The QP over the clusters clarabel gets is solved over a working set `W`:
//! first the rows `u_hat` violates or nearly meets, plus those active in the
//! previous call or nearly met by its answer (robots move little in 1/30 s,
//! so this usually is the final set), over only the robots they touch (the
//! others keep `u_hat`). If that relaxed optimum satisfies every kept row it is the
//! optimum (the relaxation's feasible set contains the true one, and the
//! point lies in it); otherwise the rows it violates join `W` and it is
//! solved again. `W` only grows, so this ends. Independent clusters are
//! stacked into one block-diagonal clarabel problem, since a solve costs
//! tens of microseconds however small it is; if that problem fails, each
//! cluster is solved on its own so a failure brakes only its cluster.

use std::ops::Range;

use crate::active_set::Outcome;
use crate::config::BarrierConfig;
use crate::filter::{LambdaOf, Workspace};
use crate::interior;
use crate::output::{ConstraintKind, FilterStatus};
use crate::qp::QpOutcome;
use crate::rows::{LimitRows, Row, dot};

/// Rows whose slack at `u_hat` is below this (m/s) start in the working
/// set. Any value is exact; this one trades re-solves against QP size.
const NEAR_ACTIVE_MPS: f64 = 0.01;
/// Clusters of at least this many robots go to the interior-point method
/// first (smaller ones to the active-set method, fast there).
const INTERIOR_MIN_ROBOTS: usize = 40;

pub(crate) fn solve(cfg: &BarrierConfig, ws: &mut Workspace, count: usize) {
    ws.in_w.clear();
    ws.in_w.resize(ws.rows.len(), false);
    ws.limit_mask.resize(ws.n, 0);
    let mut batch = std::mem::take(&mut ws.batch);
    batch.clear();
    for c in 0..count {
        if start_working_set(cfg, ws, c) {
            ws.stats.clusters_solved += 1;
            let single = ws.clusters.start[c + 1] - ws.clusters.start[c] == 1;
            if single && cfg.pruning && cfg.planar_singletons {
                solve_clusters(cfg, ws, &[c], true);
            } else if cfg.pruning && cfg.active_set {
                if !solve_active(cfg, ws, c) {
                    ws.stats.active_set_fallbacks += 1;
                    batch.push(c);
                }
            } else {
                batch.push(c);
            }
        }
    }
    if batch.len() == 1 || (batch.len() > 1 && !solve_clusters(cfg, ws, &batch, false)) {
        for &c in &batch {
            solve_clusters(cfg, ws, &[c], true);
        }
    }
    ws.batch = batch;
}

/// Solve cluster `c` with the active-set method over all its rows, warm
/// started from the multipliers of the last call; apply the answer (or the
/// braking of a proven infeasible cluster, or its relaxation) and return
/// `true`, or leave everything as it was and return `false` when it gives
/// up (then clarabel solves the cluster).
fn solve_active(cfg: &BarrierConfig, ws: &mut Workspace, c: usize) -> bool {
    const NONE: usize = usize::MAX;
    ws.local_of.resize(ws.n, NONE);
    ws.local_members.clear();
    ws.local_u_hat.clear();
    ws.local_limits.clear();
    ws.local_limit_bits.clear();
    for idx in members_of(ws, c) {
        let i = ws.clusters.members[idx];
        ws.local_of[i] = ws.local_members.len();
        ws.local_members.push(i);
        ws.local_u_hat.push(ws.u_hat[i]);
        ws.local_limits.push(LimitRows::new(cfg, ws.poses[i][2]));
        ws.local_limit_bits.push(u16::MAX);
    }
    ws.local_rows.clear();
    ws.warm.clear();
    let mut zero_infeasible = false;
    for idx in rows_of(ws, c) {
        let r = ws.rows[ws.row_order[idx]];
        // `0 <= b < 0`: no relaxation helps a row that does not move.
        zero_infeasible |= r.is_zero() && r.b < 0.0;
        let (i, j) = (ws.local_of[r.i], r.j.map(|j| ws.local_of[j]));
        ws.local_rows.push(Row { i, j, ..r });
        ws.warm.push(prev_lambda(ws, r.kind, 0));
    }
    for &i in &ws.local_members {
        ws.local_of[i] = NONE;
    }
    for (k, &i) in ws.local_members.iter().enumerate() {
        // The robot's entries, found once (most robots have none).
        let speed = prev_entries(ws, limit_kind(i, false));
        let drive = prev_entries(ws, limit_kind(i, true));
        for (l, &(_, _, is_drive)) in ws.local_limits[k].rows().iter().enumerate() {
            let entries = if is_drive { &drive } else { &speed };
            let lambda = ws.prev_lambda[entries.clone()]
                .iter()
                .find(|e| e.1 == l as u8)
                .map_or(0.0, |e| e.2);
            ws.warm.push(lambda);
        }
    }
    let bound = cfg.speed_set.max_norm_mps();
    ws.planar_points.clear();
    ws.planar_points
        .extend(ws.local_members.iter().map(|&i| ws.points[i]));
    let interior = cfg.interior_point && ws.local_members.len() >= INTERIOR_MIN_ROBOTS;
    if interior {
        ws.local_u_start.clear();
        if ws.prev_u.len() == ws.n {
            let start = ws.local_members.iter().map(|&i| ws.prev_u[i]);
            ws.local_u_start.extend(start);
        }
    }
    let mut outcome = solve_qp(ws, interior, bound, cfg.prune_radius_m);
    let mut relaxed = false;
    if outcome == Outcome::Infeasible {
        // As `Workspace::solve_local`: relax the violated rows if allowed.
        let relaxable =
            cfg.relax_infeasible && !zero_infeasible && ws.local_rows.iter().any(|r| r.b < 0.0);
        if !relaxable {
            ws.stats.infeasible_problems += 1;
            ws.apply_local(QpOutcome::Infeasible);
            return true;
        }
        for r in &mut ws.local_rows {
            r.b = r.b.max(0.0);
        }
        relaxed = true;
        outcome = solve_qp(ws, interior, bound, cfg.prune_radius_m);
    }
    match outcome {
        Outcome::Solved { .. } => {
            if relaxed {
                ws.stats.relaxed_problems += 1;
                ws.status = ws.status.worst(FilterStatus::Relaxed);
            }
            record_lambda(ws);
            ws.apply_local(QpOutcome::Solved);
            true
        }
        // Gave up, or the relaxed problem is still infeasible: clarabel.
        Outcome::GaveUp(_) | Outcome::Infeasible => false,
    }
}

/// Solve the localized cluster: with `interior`, by the interior-point
/// method, finished by the active-set method from its multipliers if its
/// crossover does not settle, and by the active-set method alone from the
/// last call's multipliers if it does not converge; otherwise by the
/// active-set method alone (its ordering, nested dissection with the band
/// `band_m`, found only then). Counts into the stats; on `Solved`,
/// `ws.lambda_of` says whose multipliers to keep.
fn solve_qp(ws: &mut Workspace, interior: bool, bound: f64, band_m: f64) -> Outcome {
    ws.lambda_of = LambdaOf::ActiveSet;
    if interior {
        let outcome = ws.interior_qp.solve(
            &ws.local_u_hat,
            &ws.local_rows,
            &ws.local_limits,
            &ws.local_u_start,
            &ws.warm,
            &ws.planar_points,
            &mut ws.local_u,
        );
        let t = ws.interior_qp.take_timings();
        ws.stats.interior_point_timings.add(&t);
        match outcome {
            interior::Outcome::Solved {
                iterations,
                factorizations,
            } => {
                ws.stats.interior_point_solves += 1;
                ws.stats.interior_point_iterations += iterations;
                ws.stats.interior_point_factorizations += factorizations;
                ws.lambda_of = LambdaOf::Interior;
                return Outcome::Solved {
                    solves: 0,
                    factorizations: 0,
                    changes: 0,
                };
            }
            interior::Outcome::Unpolished { iterations } => {
                ws.stats.interior_point_iterations += iterations;
                ws.stats.interior_point_finishes += 1;
                ws.warm.clear();
                ws.warm.extend_from_slice(ws.interior_qp.multipliers());
            }
            interior::Outcome::Failed(_) => ws.stats.interior_point_failures += 1,
        }
    }
    crate::ldl::nested_dissection(&ws.planar_points, band_m, &mut ws.rank);
    let outcome = ws.active_qp.solve(
        &ws.local_u_hat,
        &ws.local_rows,
        &ws.local_limits,
        &ws.warm,
        &ws.rank,
        bound,
        &mut ws.local_u,
    );
    if let Outcome::Solved {
        solves,
        factorizations,
        changes,
    } = outcome
    {
        ws.stats.active_set_solves += 1;
        ws.stats.active_set_pivots += solves;
        ws.stats.active_set_factorizations += factorizations;
        ws.stats.active_set_changes += changes;
    }
    outcome
}

fn limit_kind(robot: usize, drive: bool) -> ConstraintKind {
    if drive {
        ConstraintKind::Drive { robot }
    } else {
        ConstraintKind::Speed { robot }
    }
}

/// The last call's multiplier of a row (`bit`: which limit row of the robot).
fn prev_lambda(ws: &Workspace, kind: ConstraintKind, bit: u8) -> f64 {
    ws.prev_lambda
        .binary_search_by(|e| (e.0, e.1).cmp(&(kind, bit)))
        .map_or(0.0, |k| ws.prev_lambda[k].2)
}

/// The last call's multipliers of rows of `kind` (all bits): a range of
/// `prev_lambda`.
fn prev_entries(ws: &Workspace, kind: ConstraintKind) -> Range<usize> {
    let start = ws.prev_lambda.partition_point(|e| e.0 < kind);
    let len = ws.prev_lambda[start..].partition_point(|e| e.0 == kind);
    start..start + len
}

/// Keep the positive multipliers of the solve just made for the next call.
fn record_lambda(ws: &mut Workspace) {
    let lambda = match ws.lambda_of {
        LambdaOf::ActiveSet => ws.active_qp.lambda(),
        LambdaOf::Interior => ws.interior_qp.multipliers(),
    };
    let m = ws.local_rows.len();
    for (r, &l) in lambda[..m].iter().enumerate() {
        if l > 0.0 {
            ws.active_lambda.push((ws.local_rows[r].kind, 0, l));
        }
    }
    let mut k = m;
    for (lim, &i) in ws.local_limits.iter().zip(&ws.local_members) {
        for (l, &(_, _, drive)) in lim.rows().iter().enumerate() {
            if lambda[k] > 0.0 {
                ws.active_lambda
                    .push((limit_kind(i, drive), l as u8, lambda[k]));
            }
            k += 1;
        }
    }
}

fn rows_of(ws: &Workspace, c: usize) -> Range<usize> {
    ws.row_start[c]..ws.row_start[c + 1]
}

fn members_of(ws: &Workspace, c: usize) -> Range<usize> {
    ws.clusters.start[c]..ws.clusters.start[c + 1]
}

/// Put cluster `c`'s likely rows in `W`; returns whether `u_hat` violates
/// any of its rows (without pruning: `W` is every row, and `true`). Robot
/// indices are taken to name the same robots as in the last call; if they
/// do not, only speed suffers.
fn start_working_set(cfg: &BarrierConfig, ws: &mut Workspace, c: usize) -> bool {
    let was_active = |ws: &Workspace, kind| ws.prev_active.binary_search(&kind).is_ok();
    let mut violated = !cfg.pruning;
    let guess = ws.prev_u.len() == ws.n;
    for idx in rows_of(ws, c) {
        let k = ws.row_order[idx];
        let row = &ws.rows[k];
        let excess = row.excess(&ws.u_hat);
        violated |= excess > 0.0;
        ws.in_w[k] = !cfg.pruning
            || excess > -NEAR_ACTIVE_MPS
            || was_active(ws, row.kind)
            || (guess && row.excess(&ws.prev_u) > -NEAR_ACTIVE_MPS);
    }
    for idx in members_of(ws, c) {
        let i = ws.clusters.members[idx];
        let lim = LimitRows::new(cfg, ws.poses[i][2]);
        let speed = crate::output::ConstraintKind::Speed { robot: i };
        let drive = crate::output::ConstraintKind::Drive { robot: i };
        let (speed, drive) = (was_active(ws, speed), was_active(ws, drive));
        let mut mask = 0u16;
        for (l, &(a, b, is_drive)) in lim.rows().iter().enumerate() {
            let excess = dot(a, ws.u_hat[i]) - b;
            violated |= excess > 0.0;
            let before = if is_drive { drive } else { speed };
            if !cfg.pruning || excess > -NEAR_ACTIVE_MPS || before {
                mask |= 1 << l;
            }
        }
        ws.limit_mask[i] = mask;
    }
    violated
}

/// Solve the QP of `clusters` over the working set until no kept row is
/// violated. With `last`, the result (or the braking) is applied whatever
/// happens; without, a failure leaves `u` at `u_hat` and returns `false`.
fn solve_clusters(cfg: &BarrierConfig, ws: &mut Workspace, clusters: &[usize], last: bool) -> bool {
    let mut everything = !cfg.pruning;
    loop {
        localize(cfg, ws, clusters);
        let planar = cfg.pruning && cfg.planar_singletons;
        let outcome = ws.solve_local(planar, cfg.relax_infeasible);
        if outcome == QpOutcome::Solved && !everything {
            for (k, &i) in ws.local_members.iter().enumerate() {
                ws.u[i] = ws.local_u[k];
            }
            if grow(cfg, ws, clusters) {
                continue;
            }
        }
        if outcome != QpOutcome::Solved {
            for &c in clusters {
                for idx in members_of(ws, c) {
                    let i = ws.clusters.members[idx];
                    ws.u[i] = ws.u_hat[i];
                }
            }
            if !last {
                return false;
            }
            if !everything {
                // A relaxation is infeasible only if the cluster is, but a
                // solver failure may be local to it: retry with every row.
                everything = true;
                for &c in clusters {
                    for idx in rows_of(ws, c) {
                        let k = ws.row_order[idx];
                        ws.in_w[k] = true;
                    }
                    for idx in members_of(ws, c) {
                        ws.limit_mask[ws.clusters.members[idx]] = u16::MAX;
                    }
                }
                continue;
            }
        }
        ws.apply_local(outcome);
        return outcome == QpOutcome::Solved;
    }
}

/// Add every row of `clusters` that the current `u` violates to `W`;
/// returns whether any was added.
fn grow(cfg: &BarrierConfig, ws: &mut Workspace, clusters: &[usize]) -> bool {
    let mut grown = false;
    for &c in clusters {
        for idx in rows_of(ws, c) {
            let k = ws.row_order[idx];
            if !ws.in_w[k] && ws.rows[k].excess(&ws.u) > 0.0 {
                ws.in_w[k] = true;
                grown = true;
            }
        }
        for idx in members_of(ws, c) {
            let i = ws.clusters.members[idx];
            let lim = LimitRows::new(cfg, ws.poses[i][2]);
            for (l, &(a, b, _)) in lim.rows().iter().enumerate() {
                if ws.limit_mask[i] & (1 << l) == 0 && dot(a, ws.u[i]) > b {
                    ws.limit_mask[i] |= 1 << l;
                    grown = true;
                }
            }
        }
    }
    grown
}

/// The working set's QP in local indices, over the robots it touches.
fn localize(cfg: &BarrierConfig, ws: &mut Workspace, clusters: &[usize]) {
    const NONE: usize = usize::MAX;
    const TOUCHED: usize = usize::MAX - 1;
    ws.local_of.resize(ws.n, NONE);
    for &c in clusters {
        for idx in rows_of(ws, c) {
            let k = ws.row_order[idx];
            if ws.in_w[k] {
                let r = ws.rows[k];
                for i in std::iter::once(r.i).chain(r.j) {
                    ws.local_of[i] = TOUCHED;
                }
            }
        }
    }
    ws.local_members.clear();
    ws.local_u_hat.clear();
    ws.local_limits.clear();
    ws.local_limit_bits.clear();
    for &c in clusters {
        for idx in members_of(ws, c) {
            let i = ws.clusters.members[idx];
            if ws.local_of[i] == TOUCHED || ws.limit_mask[i] != 0 {
                ws.local_of[i] = ws.local_members.len();
                ws.local_members.push(i);
                ws.local_u_hat.push(ws.u_hat[i]);
                let lim = LimitRows::new(cfg, ws.poses[i][2]);
                ws.local_limits.push(lim.masked(ws.limit_mask[i]));
                ws.local_limit_bits.push(ws.limit_mask[i]);
            }
        }
    }
    ws.local_rows.clear();
    for &c in clusters {
        for idx in rows_of(ws, c) {
            let k = ws.row_order[idx];
            if ws.in_w[k] {
                let r = ws.rows[k];
                let (i, j) = (ws.local_of[r.i], r.j.map(|j| ws.local_of[j]));
                ws.local_rows.push(Row { i, j, ..r });
            }
        }
    }
    for &i in &ws.local_members {
        ws.local_of[i] = NONE;
    }
}
