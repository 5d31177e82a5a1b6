//! Centralized mode, stages "rows" and "clusters": kept rows, then
//! independent clusters; `working_set` solves the violated ones.

use std::time::Instant;

use crate::config::BarrierConfig;
use crate::filter::Workspace;
use crate::rows::{self, Row};
use crate::working_set;

pub(crate) fn run(cfg: &BarrierConfig, ws: &mut Workspace) {
    let t = Instant::now();
    build_rows(cfg, ws);
    ws.stats.timings.rows_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let count = cluster(cfg, ws);
    ws.stats.timings.clusters_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    working_set::solve(cfg, ws, count);
    ws.stats.timings.solve_s = t.elapsed().as_secs_f64();
}

/// Stage "rows": pair rows from the grid (all pairs when not pruning),
/// wall and obstacle rows; braked robots enter as fixed at zero; rows the
/// speed bound implies are dropped.
fn build_rows(cfg: &BarrierConfig, ws: &mut Workspace) {
    ws.stats.rows_unpruned = ws.rows_unpruned(cfg);
    ws.rows.clear();
    ws.pairs.clear();
    let n = ws.n;
    if cfg.pruning {
        let state_ok = &ws.state_ok;
        ws.grid
            .build(&ws.points, |i| state_ok[i], cfg.prune_radius_m);
        ws.grid
            .pairs_within(&ws.points, cfg.prune_radius_m, &mut ws.pairs);
    } else {
        for i in 0..n {
            for j in i + 1..n {
                if ws.state_ok[i] && ws.state_ok[j] {
                    ws.pairs.push((i, j));
                }
            }
        }
    }
    for &(i, j) in &ws.pairs {
        if !ws.free[i] && !ws.free[j] {
            continue;
        }
        let (row, h) = rows::pair_row(cfg, i, j, &ws.points);
        if h < 0.0 {
            ws.stats.pairs_inside_safety_distance += 1;
        }
        ws.rows.push(fix_braked(row, &ws.free));
    }
    for i in 0..n {
        if ws.free[i] {
            ws.stats.margins_violated += rows::wall_rows(cfg, i, ws.points[i], &mut ws.rows)
                + rows::obstacle_rows(cfg, i, ws.points[i], &mut ws.rows);
        }
    }
    ws.rows.retain(|r| keep(cfg, r));
    ws.stats.rows_kept = ws.rows.len();
}

/// A braked robot's velocity is fixed at zero: its block leaves the row.
fn fix_braked(mut row: Row, free: &[bool]) -> Row {
    if let Some(j) = row.j {
        if !free[j] {
            row.j = None;
        } else if !free[row.i] {
            row = Row {
                i: j,
                a_i: row.a_j,
                j: None,
                ..row
            };
        }
    }
    row
}

/// Keep a row unless it is `0 <= b >= 0` or (pruning) the speed bound implies it.
pub(crate) fn keep(cfg: &BarrierConfig, r: &Row) -> bool {
    if r.is_zero() {
        r.b < 0.0
    } else {
        !cfg.pruning || !r.redundant(&cfg.speed_set)
    }
}

/// Stage "clusters": union-find over kept pair rows (one cluster when not
/// pruning), then rows bucketed per cluster. Returns the cluster count.
fn cluster(cfg: &BarrierConfig, ws: &mut Workspace) -> usize {
    let n = ws.n;
    ws.clusters.reset(n);
    if cfg.pruning {
        for r in &ws.rows {
            if let Some(j) = r.j {
                ws.clusters.union(r.i, j);
            }
        }
    } else if let Some(first) = ws.free.iter().position(|&f| f) {
        for i in first + 1..n {
            if ws.free[i] {
                ws.clusters.union(first, i);
            }
        }
    }
    let free = &ws.free;
    let count = ws.clusters.finish(|i| free[i]);
    ws.stats.clusters = count;
    ws.row_start.clear();
    ws.row_start.resize(count + 1, 0);
    for r in &ws.rows {
        ws.row_start[ws.clusters.of_robot[r.i] + 1] += 1;
    }
    for c in 0..count {
        ws.row_start[c + 1] += ws.row_start[c];
    }
    ws.row_order.clear();
    ws.row_order.resize(ws.rows.len(), 0);
    ws.row_fill.clear();
    ws.row_fill.extend_from_slice(&ws.row_start[..count]);
    for (k, r) in ws.rows.iter().enumerate() {
        let c = ws.clusters.of_robot[r.i];
        ws.row_order[ws.row_fill[c]] = k;
        ws.row_fill[c] += 1;
    }
    count
}
