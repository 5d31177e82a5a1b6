//! [`SafetyFilter`]: the entry point, its reusable buffers and the stages
//! prepare -> rows -> clusters -> solve -> finish.

use std::time::Instant;

use twin_control::mapping::projection_point;

use crate::active_set::ActiveSetQp;
use crate::cluster::Clusters;
use crate::config::{BarrierConfig, Dynamics, Mode};
use crate::grid::Grid;
use crate::interior::InteriorPointQp;
use crate::output::ConstraintKind;
use crate::output::{
    ActiveConstraint, BrakeReason, Counters, FilterOutput, FilterStats, FilterStatus, RobotTally,
};
use crate::planar::{self, Planar};
use crate::qp::{ClarabelQp, QpOutcome};
use crate::rows::{LimitRows, Row, dot};
use crate::{centralized, decentralized};

/// A robot counts as `modified` when `|u* - u_hat|` exceeds this (m/s);
/// below it the user's command is returned bit for bit.
pub const MODIFIED_TOL_MPS: f64 = 1e-9;
/// A row is reported active when its slack `b - a^T u*` is below this (m/s).
pub const ACTIVE_TOL_MPS: f64 = 1e-7;

/// A call whose inputs do not fit together (a bug in the caller).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InputError {
    /// One state per command is needed.
    #[error("{states} states but {commands} commands")]
    LengthMismatch {
        /// Number of states given.
        states: usize,
        /// Number of commands given.
        commands: usize,
    },
    /// [`SafetyFilter::filter_positions`] with unicycle dynamics.
    #[error("unicycle dynamics need headings: call `filter` with [x, y, theta] poses")]
    HeadingsRequired,
}

/// The safety filter. Owns its buffers: call it every step with the same
/// object; it allocates only when the number of robots or rows grows.
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    config: BarrierConfig,
    ws: Workspace,
    output: FilterOutput,
    counters: Counters,
    tallies: Vec<RobotTally>,
}

/// Per-call buffers shared by the centralized and decentralized stages.
#[derive(Clone, Debug, Default)]
pub(crate) struct Workspace {
    pub n: usize,
    pub poses: Vec<[f64; 3]>,
    /// Certified points: positions, or projection points for unicycles.
    pub points: Vec<[f64; 2]>,
    /// Nominal single-integrator velocities of the points.
    pub u_hat: Vec<[f64; 2]>,
    pub state_ok: Vec<bool>,
    /// Has a variable: finite state and finite command.
    pub free: Vec<bool>,
    /// Result velocities of the points.
    pub u: Vec<[f64; 2]>,
    /// `u` came out of a solve (else it is `u_hat`, or zero when braked).
    pub solved: Vec<bool>,
    pub brake: Vec<Option<BrakeReason>>,
    pub status: FilterStatus,
    pub stats: FilterStats,
    pub active: Vec<ActiveConstraint>,
    pub rows: Vec<Row>,
    pub pairs: Vec<(usize, usize)>,
    pub grid: Grid,
    pub clusters: Clusters,
    pub row_start: Vec<usize>,
    pub row_order: Vec<usize>,
    pub row_fill: Vec<usize>,
    pub qp: ClarabelQp,
    pub local_of: Vec<usize>,
    pub local_members: Vec<usize>,
    /// Centralized working set: rows in it, limit rows in it per robot.
    pub in_w: Vec<bool>,
    pub limit_mask: Vec<u16>,
    /// Clusters solved together in one clarabel problem.
    pub batch: Vec<usize>,
    /// Last call's active rows, sorted: they start in the next working set.
    pub prev_active: Vec<ConstraintKind>,
    /// Last call's result velocities (same robot count), a guess of this
    /// call's: rows they violate start in the working set.
    pub prev_u: Vec<[f64; 2]>,
    pub local_u_hat: Vec<[f64; 2]>,
    pub local_rows: Vec<Row>,
    pub local_limits: Vec<LimitRows>,
    /// Which of the robot's limit rows `local_limits[k]` holds (bit per
    /// row of [`LimitRows::new`]): the mask it was made with.
    pub local_limit_bits: Vec<u16>,
    pub local_u: Vec<[f64; 2]>,
    pub planar_rows: Vec<([f64; 2], f64)>,
    pub active_qp: ActiveSetQp,
    pub interior_qp: InteriorPointQp,
    /// Which solver's multipliers the last cluster solve left.
    pub lambda_of: LambdaOf,
    /// A guess of a cluster's answer (the last call's), local robots.
    pub local_u_start: Vec<[f64; 2]>,
    /// This call's active limit rows per robot (bits as `local_limit_bits`).
    pub active_limit_mask: Vec<u16>,
    /// Last call's, to warm-start the active-set method.
    pub prev_limit_mask: Vec<u16>,
    /// Starting multipliers of the active-set solve, one per flattened row.
    pub warm: Vec<f64>,
    /// Positive multipliers of this call's active-set solves:
    /// `(row kind, limit row index, lambda)`; sorted at the end of the call.
    pub active_lambda: Vec<(ConstraintKind, u8, f64)>,
    /// Last call's, sorted: the next call's warm start.
    pub prev_lambda: Vec<(ConstraintKind, u8, f64)>,
    /// A cluster's certified points and their elimination ranks.
    pub planar_points: Vec<[f64; 2]>,
    pub rank: Vec<usize>,
}

/// The solver whose multipliers belong to the last cluster solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) enum LambdaOf {
    #[default]
    ActiveSet,
    Interior,
}

impl Workspace {
    /// Stop robot `i` for `reason`; the call's status records it.
    pub(crate) fn brake(&mut self, i: usize, reason: BrakeReason) {
        self.brake[i] = Some(reason);
        self.u[i] = [0.0; 2];
        self.solved[i] = false;
        let status = match reason {
            BrakeReason::NonFiniteState | BrakeReason::NonFiniteCommand => {
                FilterStatus::NonFiniteInput
            }
            BrakeReason::Infeasible => FilterStatus::Infeasible,
            BrakeReason::SolverFailed(f) => FilterStatus::SolverFailed(f),
        };
        self.status = self.status.worst(status);
    }

    /// Solve the QP of the robots in `local_members` with `local_rows`
    /// (local indices; `local_u_hat` and `local_limits` filled). Uses the exact
    /// planar projection for one robot when `planar` (clarabel if it fails),
    /// clarabel otherwise. On success `local_u` holds `u*`.
    ///
    /// With `relax`, an infeasible problem with violated rows (`b < 0`, none
    /// of them a zero row) is solved again with those rows at `b = 0`: `u = 0`
    /// meets every relaxed row and the speed and wheel rows, so it is
    /// feasible; it then counts as relaxed, not infeasible.
    pub(crate) fn solve_local(&mut self, planar: bool, relax: bool) -> QpOutcome {
        let outcome = self.solve_local_once(planar);
        let relaxable = relax
            && outcome == QpOutcome::Infeasible
            && self.local_rows.iter().any(|r| r.b < 0.0)
            && !self.local_rows.iter().any(|r| r.is_zero() && r.b < 0.0);
        if !relaxable {
            return outcome;
        }
        for r in &mut self.local_rows {
            r.b = r.b.max(0.0);
        }
        let outcome = self.solve_local_once(planar);
        if outcome == QpOutcome::Solved {
            self.stats.infeasible_problems -= 1;
            self.stats.relaxed_problems += 1;
            self.status = self.status.worst(FilterStatus::Relaxed);
        }
        outcome
    }

    fn solve_local_once(&mut self, planar: bool) -> QpOutcome {
        if self.local_rows.iter().any(|r| r.is_zero() && r.b < 0.0) {
            self.stats.infeasible_problems += 1;
            return QpOutcome::Infeasible;
        }
        let mut outcome = None;
        if planar && self.local_members.len() == 1 {
            self.planar_rows.clear();
            self.planar_rows
                .extend(self.local_rows.iter().map(|r| (r.a_i, r.b)));
            self.planar_rows
                .extend(self.local_limits[0].rows().iter().map(|&(a, b, _)| (a, b)));
            self.stats.planar_solves += 1;
            match planar::project(self.local_u_hat[0], &self.planar_rows) {
                Planar::Solved(u) => {
                    self.local_u.clear();
                    self.local_u.push(u);
                    outcome = Some(QpOutcome::Solved);
                }
                Planar::Infeasible => outcome = Some(QpOutcome::Infeasible),
                Planar::Failed => {}
            }
        }
        let outcome = outcome.unwrap_or_else(|| {
            self.stats.clarabel_solves += 1;
            self.qp.solve(
                &self.local_u_hat,
                &self.local_rows,
                &self.local_limits,
                &mut self.local_u,
            )
        });
        match outcome {
            QpOutcome::Solved => {}
            QpOutcome::Infeasible => self.stats.infeasible_problems += 1,
            QpOutcome::Failed(_) => self.stats.failed_solves += 1,
        }
        outcome
    }

    fn record_active(&mut self) {
        for r in &self.local_rows {
            let slack_mps = -r.excess(&self.local_u);
            if slack_mps <= ACTIVE_TOL_MPS {
                self.active.push(ActiveConstraint {
                    kind: r.kind,
                    slack_mps,
                });
            }
        }
        for (k, (lim, &u)) in self.local_limits.iter().zip(&self.local_u).enumerate() {
            let robot = self.local_members[k];
            let mut bits = self.local_limit_bits[k];
            for &(a, b, drive) in lim.rows() {
                let bit = 1u16 << bits.trailing_zeros();
                bits &= bits.wrapping_sub(1);
                let slack_mps = b - dot(a, u);
                if slack_mps <= ACTIVE_TOL_MPS {
                    self.active_limit_mask[robot] |= bit;
                    let kind = if drive {
                        ConstraintKind::Drive { robot }
                    } else {
                        ConstraintKind::Speed { robot }
                    };
                    self.active.push(ActiveConstraint { kind, slack_mps });
                }
            }
        }
    }

    /// Apply the outcome of [`Self::solve_local`] to the robots it covered.
    pub(crate) fn apply_local(&mut self, outcome: QpOutcome) {
        if outcome == QpOutcome::Solved {
            self.record_active();
        }
        for k in 0..self.local_members.len() {
            let i = self.local_members[k];
            match outcome {
                QpOutcome::Solved => {
                    self.u[i] = self.local_u[k];
                    self.solved[i] = true;
                }
                QpOutcome::Infeasible => self.brake(i, BrakeReason::Infeasible),
                QpOutcome::Failed(f) => self.brake(i, BrakeReason::SolverFailed(f)),
            }
        }
    }

    /// Dense row count: pairs with a free robot, walls and obstacles per free robot.
    pub(crate) fn rows_unpruned(&self, cfg: &BarrierConfig) -> usize {
        let valid = self.state_ok.iter().filter(|&&v| v).count();
        let free = self.free.iter().filter(|&&v| v).count();
        let fixed = valid - free;
        let pairs = valid * valid.saturating_sub(1) / 2 - fixed * fixed.saturating_sub(1) / 2;
        let walls = if cfg.boundary.is_some() { 4 * free } else { 0 };
        pairs + walls + cfg.obstacles.len() * free
    }
}

impl SafetyFilter {
    /// A filter for `config`.
    #[must_use]
    pub fn new(config: BarrierConfig) -> Self {
        Self {
            config,
            ws: Workspace::default(),
            output: FilterOutput::default(),
            counters: Counters::default(),
            tallies: Vec::new(),
        }
    }

    /// The frozen settings.
    #[must_use]
    pub fn config(&self) -> &BarrierConfig {
        &self.config
    }

    /// Totals since the filter was made.
    #[must_use]
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Per-robot totals since the filter was made (one per robot index seen).
    #[must_use]
    pub fn tallies(&self) -> &[RobotTally] {
        &self.tallies
    }

    /// The last call's output.
    #[must_use]
    pub fn output(&self) -> &FilterOutput {
        &self.output
    }

    /// Filter one step. `poses` are `[x_m, y_m, theta_rad]` (theta unused for
    /// single integrators); `commands` are `[ux_mps, uy_mps]` or
    /// `[v_mps, omega_radps]` per the configured dynamics.
    ///
    /// # Errors
    /// [`InputError::LengthMismatch`] when the slices differ in length.
    pub fn filter(
        &mut self,
        poses: &[[f64; 3]],
        commands: &[[f64; 2]],
    ) -> Result<&FilterOutput, InputError> {
        if poses.len() != commands.len() {
            return Err(InputError::LengthMismatch {
                states: poses.len(),
                commands: commands.len(),
            });
        }
        Ok(self.run(|i| poses[i], commands))
    }

    /// Filter one step of single integrators at `positions_m`.
    ///
    /// # Errors
    /// [`InputError::HeadingsRequired`] for unicycle dynamics,
    /// [`InputError::LengthMismatch`] when the slices differ in length.
    pub fn filter_positions(
        &mut self,
        positions_m: &[[f64; 2]],
        commands: &[[f64; 2]],
    ) -> Result<&FilterOutput, InputError> {
        if matches!(self.config.dynamics, Dynamics::Unicycle { .. }) {
            return Err(InputError::HeadingsRequired);
        }
        if positions_m.len() != commands.len() {
            return Err(InputError::LengthMismatch {
                states: positions_m.len(),
                commands: commands.len(),
            });
        }
        Ok(self.run(|i| [positions_m[i][0], positions_m[i][1], 0.0], commands))
    }

    fn run(&mut self, pose_of: impl Fn(usize) -> [f64; 3], commands: &[[f64; 2]]) -> &FilterOutput {
        let t0 = Instant::now();
        self.prepare(pose_of, commands);
        self.ws.stats.timings.prepare_s = t0.elapsed().as_secs_f64();
        match self.config.mode {
            Mode::Centralized => centralized::run(&self.config, &mut self.ws),
            Mode::Decentralized => decentralized::run(&self.config, &mut self.ws),
        }
        self.finish(commands);
        self.output.stats.timings.total_s = t0.elapsed().as_secs_f64();
        &self.output
    }

    /// Stage "prepare": the single-integrator view, and braking of robots
    /// whose state or command is not finite.
    fn prepare(&mut self, pose_of: impl Fn(usize) -> [f64; 3], commands: &[[f64; 2]]) {
        let n = commands.len();
        let ws = &mut self.ws;
        ws.n = n;
        ws.status = FilterStatus::Solved;
        ws.stats = FilterStats::default();
        ws.active.clear();
        for v in [&mut ws.points, &mut ws.u_hat, &mut ws.u] {
            v.clear();
            v.resize(n, [0.0; 2]);
        }
        ws.poses.clear();
        ws.state_ok.clear();
        ws.free.clear();
        ws.solved.clear();
        ws.solved.resize(n, false);
        ws.brake.clear();
        ws.brake.resize(n, None);
        ws.active_limit_mask.clear();
        ws.active_limit_mask.resize(n, 0);
        ws.active_lambda.clear();
        let d = self.config.projection_distance_m();
        let motion = self.config.motion();
        for (i, &cmd) in commands.iter().enumerate() {
            let pose = pose_of(i);
            let (p, u_hat, heading_ok) = match self.config.dynamics {
                Dynamics::SingleIntegrator => ([pose[0], pose[1]], cmd, true),
                Dynamics::Unicycle { .. } => (
                    projection_point(pose, d),
                    motion.forward(cmd, pose),
                    pose[2].is_finite(),
                ),
            };
            let state_ok = heading_ok && finite2(p) && finite2([pose[0], pose[1]]);
            let command_ok = finite2(cmd) && finite2(u_hat);
            ws.poses.push(pose);
            ws.points[i] = if state_ok { p } else { [0.0; 2] };
            ws.u_hat[i] = if command_ok { u_hat } else { [0.0; 2] };
            ws.state_ok.push(state_ok);
            ws.free.push(state_ok && command_ok);
            ws.u[i] = ws.u_hat[i];
            if !state_ok {
                ws.brake(i, BrakeReason::NonFiniteState);
            } else if !command_ok {
                ws.brake(i, BrakeReason::NonFiniteCommand);
            }
        }
    }

    /// Stage "finish": map back to the input's command space, flags, counters.
    fn finish(&mut self, commands: &[[f64; 2]]) {
        let (ws, out, cfg) = (&mut self.ws, &mut self.output, &self.config);
        let motion = cfg.motion();
        out.commands.clear();
        out.modified.clear();
        out.deviation_mps.clear();
        out.braked.clear();
        for (i, &command) in commands.iter().enumerate() {
            let u = ws.u[i];
            let dev = (u[0] - ws.u_hat[i][0]).hypot(u[1] - ws.u_hat[i][1]);
            let (cmd, modified, dev) = if ws.brake[i].is_some() {
                ([0.0; 2], true, if ws.free[i] { dev } else { 0.0 })
            } else if ws.solved[i] && dev > MODIFIED_TOL_MPS {
                let cmd = match cfg.dynamics {
                    Dynamics::SingleIntegrator => u,
                    Dynamics::Unicycle { .. } => motion.inverse(u, ws.poses[i], cfg.drive_limits),
                };
                (cmd, true, dev)
            } else {
                (command, false, 0.0)
            };
            out.commands.push(cmd);
            out.modified.push(modified);
            out.deviation_mps.push(dev);
            out.braked.push(ws.brake[i]);
        }
        ws.active.sort_by_key(|a| a.kind);
        ws.active.dedup_by_key(|a| a.kind);
        ws.prev_active.clear();
        ws.prev_active.extend(ws.active.iter().map(|a| a.kind));
        ws.prev_u.clear();
        ws.prev_u.extend_from_slice(&ws.u);
        std::mem::swap(&mut ws.prev_limit_mask, &mut ws.active_limit_mask);
        ws.active_lambda.sort_unstable_by_key(|a| (a.0, a.1));
        std::mem::swap(&mut ws.prev_lambda, &mut ws.active_lambda);
        out.active.clear();
        out.active.extend_from_slice(&ws.active);
        out.status = ws.status;
        ws.stats.braked_robots = ws.brake.iter().filter(|b| b.is_some()).count();
        out.stats = ws.stats;

        let c = &mut self.counters;
        c.calls += 1;
        c.modified_robot_steps += out.modified.iter().filter(|&&m| m).count() as u64;
        c.braked_robot_steps += out.stats.braked_robots as u64;
        for b in ws.brake.iter().flatten() {
            match b {
                BrakeReason::NonFiniteCommand => c.non_finite_commands += 1,
                BrakeReason::NonFiniteState => c.non_finite_states += 1,
                _ => {}
            }
        }
        c.clarabel_solves += out.stats.clarabel_solves as u64;
        c.active_set_solves += out.stats.active_set_solves as u64;
        c.active_set_fallbacks += out.stats.active_set_fallbacks as u64;
        if self.tallies.len() < ws.n {
            self.tallies.resize(ws.n, RobotTally::default());
        }
        for (i, t) in self.tallies.iter_mut().take(ws.n).enumerate() {
            let dev = out.deviation_mps[i];
            t.steps += 1;
            t.modified_steps += u64::from(out.modified[i]);
            t.braked_steps += u64::from(out.braked[i].is_some());
            t.deviation_sum_mps += dev;
            t.deviation_max_mps = t.deviation_max_mps.max(dev);
        }
        c.infeasible_problems += out.stats.infeasible_problems as u64;
        c.relaxed_problems += out.stats.relaxed_problems as u64;
        c.solver_failures += out.stats.failed_solves as u64;
    }
}

fn finite2(v: [f64; 2]) -> bool {
    v[0].is_finite() && v[1].is_finite()
}
