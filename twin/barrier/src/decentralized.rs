//! Decentralized mode: every robot solves its own 2-variable QP over the
//! neighbours the grid finds within the neighbour radius, taking half of
//! each pair row (see the crate docs for why the halves add up to safety).

use std::time::Instant;

use crate::centralized::keep;
use crate::config::BarrierConfig;
use crate::filter::Workspace;
use crate::output::ConstraintKind;
use crate::rows::{self, LimitRows, Row};

pub(crate) fn run(cfg: &BarrierConfig, ws: &mut Workspace) {
    let t = Instant::now();
    ws.stats.rows_unpruned = ws.rows_unpruned(cfg);
    let radius = cfg.neighbour_radius_m;
    let state_ok = &ws.state_ok;
    ws.grid.build(&ws.points, |i| state_ok[i], radius);
    ws.stats.timings.rows_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for i in 0..ws.n {
        if !ws.free[i] {
            continue;
        }
        ws.stats.clusters += 1;
        robot_rows(cfg, ws, i);
        ws.stats.rows_kept += ws.local_rows.len();
        ws.local_u_hat.clear();
        ws.local_u_hat.push(ws.u_hat[i]);
        ws.local_limits.clear();
        ws.local_limits.push(LimitRows::new(cfg, ws.poses[i][2]));
        ws.local_limit_bits.clear();
        ws.local_limit_bits.push(u16::MAX);
        let nominal_ok = cfg.pruning
            && ws
                .local_rows
                .iter()
                .all(|r| r.excess(&ws.local_u_hat) <= 0.0)
            && ws.local_limits[0].hold(ws.u_hat[i]);
        if nominal_ok {
            continue;
        }
        ws.stats.clusters_solved += 1;
        ws.local_members.clear();
        ws.local_members.push(i);
        let outcome = ws.solve_local(true, cfg.relax_infeasible);
        ws.apply_local(outcome);
    }
    ws.stats.timings.solve_s = t.elapsed().as_secs_f64();
}

/// Robot `i`'s rows (local index 0) into `ws.local_rows`: its share
/// `-2 e^T u_i <= rate(h) / 2` of each pair row with a neighbour, and its
/// full wall and obstacle rows.
fn robot_rows(cfg: &BarrierConfig, ws: &mut Workspace, i: usize) {
    let Workspace {
        grid,
        points,
        local_rows,
        stats,
        ..
    } = ws;
    local_rows.clear();
    grid.for_each_neighbour(i, points, cfg.neighbour_radius_m, |j| {
        let (pair, h) = rows::pair_row(cfg, i, j, points);
        if h < 0.0 && i < j {
            stats.pairs_inside_safety_distance += 1;
        }
        local_rows.push(Row {
            kind: ConstraintKind::Pair {
                i: i.min(j),
                j: i.max(j),
            },
            i: 0,
            a_i: pair.a_i,
            j: None,
            a_j: [0.0; 2],
            b: 0.5 * pair.b,
        });
    });
    let start = local_rows.len();
    stats.margins_violated += rows::wall_rows(cfg, i, points[i], local_rows)
        + rows::obstacle_rows(cfg, i, points[i], local_rows);
    for r in &mut local_rows[start..] {
        r.i = 0;
    }
    local_rows.retain(|r| keep(cfg, r));
    // The grid returns neighbours unsorted: sort for a deterministic row order.
    local_rows.sort_by_key(|r| r.kind);
}
