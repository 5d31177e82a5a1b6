//! The dual active-set solver: one cluster's QP solved exactly by pivoting
//! on its rows, warm-started from the previous call's multipliers.
//!
//! The QP `min 1/2 |u - u_hat|^2 s.t. A u <= b` has the identity as its
//! Hessian; its dual is the bound-constrained least-squares problem
//!
//! ```text
//! min_{lambda >= 0}  D(lambda) = 1/2 |u_hat - A^T lambda|^2 + b^T lambda,   u = u_hat - A^T lambda,
//! ```
//!
//! whose gradient in `lambda_r` is the slack `b_r - a_r^T u`. For a set `P`
//! of rows its minimiser over `lambda_P` solves
//! `(A_P A_P^T) z = A_P u_hat - b_P` (the projection of `u_hat` onto the
//! rows of `P` held with equality), and `u` is the QP's optimum exactly
//! when the KKT conditions hold: `lambda >= 0`, every row `A u <= b`, the
//! rows of `P` tight (all to [`KKT_TOL`]).
//!
//! The method is Lawson and Hanson's active-set method on the dual, with
//! Goldfarb and Idnani's step for dependent rows:
//!
//! - start from `lambda` = the previous call's multipliers (any
//!   `lambda >= 0` is a valid start; robots move millimetres per step, so
//!   it is usually near the answer), `P` their support;
//! - **inner steps**: solve for `z` over `P`; if `z >= 0`, `lambda = z`;
//!   otherwise move from `lambda` towards `z` until a multiplier reaches
//!   zero, drop that row, and solve again;
//! - **outer steps**: add the most violated row `r` (in exact arithmetic its
//!   new multiplier is positive) and go back to the inner steps; stop when
//!   no row is violated. If `a_r` is a combination `A_P^T c` of the rows of
//!   `P` (duplicates, an over-braced contact graph), moving along
//!   `(e_r - c)` leaves `u` alone and lowers `D` at the rate of the slack,
//!   so the step goes as far as `lambda >= 0` allows and the row that
//!   reaches zero leaves `P`; if no row limits it, `y = e_r - c >= 0` is a
//!   Farkas certificate, `A^T y = 0` and `b^T y < 0`: no `u` satisfies every
//!   row (believed only if `b^T y` beats what the residual of `A^T y` could
//!   explain within the speed bound).
//!
//! `D` falls at every step, so no set repeats and the method ends.
//! `border` holds the linear algebra: a base set factored once
//! (`crate::ldl`), pivots bordering it.
//!
//! Where anything looks doubtful (a step cap, a singular border, an
//! equality residual that does not vanish, a certificate that does not
//! check, a new row whose multiplier comes out non-positive), the solver
//! gives up and the caller falls back to clarabel.

mod border;

use crate::ldl::SparseLdl;
use crate::output::ConstraintKind;
use crate::rows::{LimitRows, Row, dot};

/// Rows must hold to this (m/s) and multipliers be above minus this.
pub(crate) const KKT_TOL: f64 = 1e-10;
/// Squared distance of a row from the span of `P`, relative to `|a_r|^2`,
/// below which it counts as dependent.
const PIVOT_EPS: f64 = 1e-10;
/// Rows of `P` must hold with equality to this (m/s).
const EQUALITY_TOL: f64 = 1e-11;
/// Solves before giving up, beyond one per row.
const EXTRA_SOLVES: usize = 64;

const NONE: usize = usize::MAX;

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// The KKT conditions hold; it took `solves` linear solves and
    /// `factorizations` of the base. `changes` counts the rows whose
    /// membership in `P` differs between the warm start and the answer:
    /// a method that changes one row per solve needs at least that many.
    Solved {
        solves: usize,
        factorizations: usize,
        changes: usize,
    },
    /// A Farkas certificate proves that no `u` satisfies every row.
    Infeasible,
    /// The solver gave up (the caller falls back to clarabel).
    GaveUp(GiveUp),
}

/// Why the solver gave up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum GiveUp {
    /// The solve cap was reached.
    Cap,
    /// The border was singular, or a residual did not vanish.
    Numerical,
    /// A row added to `P` came out with a non-positive multiplier, or a
    /// certificate did not check.
    Degenerate,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    /// Not in `P`.
    Out,
    /// In the base `P0` and in `P`.
    Base,
    /// In `P0`, not in `P` (a border row holds its multiplier at 0).
    Removed,
    /// In `P`, not in `P0` (a border row).
    Added,
}

/// Reusable buffers of the solver.
#[derive(Clone, Debug, Default)]
pub(crate) struct ActiveSetQp {
    /// The problem's rows, then each robot's limit rows (one-robot rows).
    rows: Vec<Row>,
    nv: usize,
    /// Robot `k`'s limit rows are `limit_start[k]..limit_start[k + 1]`.
    limit_start: Vec<usize>,
    /// Largest speed every limit row of robot `k` allows in any direction.
    inradius: Vec<f64>,
    /// Elimination rank of each robot (empty: the row order).
    rank: Vec<usize>,
    state: Vec<State>,
    /// Whether each row started in `P` (a positive warm multiplier).
    warm_in: Vec<bool>,
    lambda: Vec<f64>,
    /// `a_r^T u_hat - b_r`: the right side of the solve.
    rhs: Vec<f64>,
    /// Slack of each row at `u` (limit rows of robots well inside their
    /// limits: a positive lower bound).
    slack: Vec<f64>,
    u: Vec<[f64; 2]>,
    /// The last solve's multipliers (rows of `P`).
    z: Vec<f64>,
    /// Rows of `P`, unsorted, and each row's place in it.
    p_list: Vec<usize>,
    p_pos: Vec<usize>,
    /// Combination coefficients of a dependent candidate (rows of `P`).
    c: Vec<f64>,
    /// Robots whose speed is well inside all their limit rows.
    inside: Vec<bool>,
    /// Rows whose multiplier reached 0 in a step.
    leaving: Vec<usize>,
    resid: Vec<[f64; 2]>,
    border: border::Border,
    ldl: SparseLdl,
    factorizations: usize,
}

impl ActiveSetQp {
    /// Solve over local robots `0..u_hat.len()` (`rows` in local indices,
    /// `limits[k]` robot `k`'s speed and drive rows). `warm[r]` is a starting
    /// multiplier per row in [`Self::lambda`]'s order; `rank` orders the
    /// robots for elimination (empty: as given); `speed_bound_mps` bounds
    /// `|u_k|` within each robot's limit rows (to check certificates). On
    /// [`Outcome::Solved`], `out` holds `u*` and [`Self::lambda`] the multipliers.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        u_hat: &[[f64; 2]],
        rows: &[Row],
        limits: &[LimitRows],
        warm: &[f64],
        rank: &[usize],
        speed_bound_mps: f64,
        out: &mut Vec<[f64; 2]>,
    ) -> Outcome {
        // A zero row `0 <= b < 0` holds for no `u` (the pivots skip zero rows).
        if rows.iter().any(|r| r.is_zero() && r.b < 0.0) {
            return Outcome::Infeasible;
        }
        self.load(u_hat, rows, limits, warm, rank);
        self.factorizations = 0;
        match self.run(u_hat, speed_bound_mps) {
            Ok(outcome) => {
                if let Outcome::Solved { .. } = outcome {
                    out.clear();
                    out.extend_from_slice(&self.u);
                }
                outcome
            }
            Err(e) => Outcome::GaveUp(e),
        }
    }

    /// Rows in `P` at the start or at the end, not both.
    fn changes(&self) -> usize {
        self.warm_in
            .iter()
            .zip(&self.lambda)
            .filter(|&(&w, &l)| w != (l > 0.0))
            .count()
    }

    /// The multipliers of the last solve, one per row: the problem rows,
    /// then each robot's limit rows in order.
    pub(crate) fn lambda(&self) -> &[f64] {
        &self.lambda
    }

    fn run(&mut self, u_hat: &[[f64; 2]], speed_bound_mps: f64) -> Result<Outcome, GiveUp> {
        let cap = self.rows.len() + EXTRA_SOLVES;
        let mut solves = 0;
        self.refactor()?;
        loop {
            // Inner steps: lambda becomes the optimum over P, staying >= 0.
            loop {
                solves += 1;
                if solves > cap {
                    return Err(GiveUp::Cap);
                }
                self.solve_z()?;
                let mut alpha: f64 = 1.0;
                let mut blocking = NONE;
                for &r in &self.p_list {
                    let z = self.z[r];
                    if z <= 0.0 {
                        let l = self.lambda[r];
                        if l <= 0.0 {
                            return Err(GiveUp::Degenerate);
                        }
                        let step = l / (l - z);
                        if step < alpha {
                            alpha = step;
                            blocking = r;
                        }
                    }
                }
                if blocking == NONE {
                    for &r in &self.p_list {
                        self.lambda[r] = self.z[r];
                    }
                    break;
                }
                self.leaving.clear();
                for &r in &self.p_list {
                    let l = self.lambda[r] + alpha * (self.z[r] - self.lambda[r]);
                    self.lambda[r] = if r == blocking { 0.0 } else { l.max(0.0) };
                    if self.lambda[r] == 0.0 {
                        self.leaving.push(r);
                    }
                }
                for k in 0..self.leaving.len() {
                    let r = self.leaving[k];
                    if self.in_p(r) {
                        self.remove(r)?;
                    }
                }
            }
            self.u_from_lambda(u_hat);
            let mut worst = self.compute_slack();
            // Rounding in a long run of pivots on an ill-conditioned set:
            // refine (and refactor if that is not enough).
            for attempt in 0..3 {
                if self.equality_residual() <= 0.1 * EQUALITY_TOL {
                    break;
                }
                if attempt == 1 {
                    self.refactor()?;
                    self.solve_z()?;
                    for &r in &self.p_list {
                        self.lambda[r] = self.z[r];
                    }
                } else {
                    self.refine()?;
                }
                self.u_from_lambda(u_hat);
                worst = self.compute_slack();
            }
            if worst == NONE {
                return if self.tight() {
                    Ok(Outcome::Solved {
                        solves,
                        factorizations: self.factorizations,
                        changes: self.changes(),
                    })
                } else {
                    Err(GiveUp::Numerical)
                };
            }
            let r = worst;
            // Outer step: r is independent of P, or a combination of it.
            if self.candidate(r, false)? > PIVOT_EPS * self.rows[r].norm2() {
                self.add(r)?;
                continue;
            }
            self.candidate(r, true)?;
            // Dependent: move along e_r - c as far as lambda >= 0 allows.
            let mut t = f64::INFINITY;
            let mut leaving = NONE;
            for &k in &self.p_list {
                if self.c[k] > 1e-12 {
                    let step = self.lambda[k] / self.c[k];
                    if step < t {
                        t = step;
                        leaving = k;
                    }
                }
            }
            if leaving == NONE {
                return if self.certificate_checks(r, speed_bound_mps) {
                    Ok(Outcome::Infeasible)
                } else {
                    Err(GiveUp::Degenerate)
                };
            }
            for &k in &self.p_list {
                self.lambda[k] = if k == leaving {
                    0.0
                } else {
                    (self.lambda[k] - t * self.c[k]).max(0.0)
                };
            }
            self.remove(leaving)?;
            self.lambda[r] = t;
            if self.candidate(r, false)? <= PIVOT_EPS * self.rows[r].norm2() {
                return Err(GiveUp::Degenerate);
            }
            self.add(r)?;
        }
    }

    fn in_p(&self, r: usize) -> bool {
        self.p_pos[r] != NONE
    }

    fn p_insert(&mut self, r: usize) {
        if self.p_pos[r] == NONE {
            self.p_pos[r] = self.p_list.len();
            self.p_list.push(r);
        }
    }

    fn p_erase(&mut self, r: usize) {
        let k = self.p_pos[r];
        if k != NONE {
            let last = self.p_list.pop().expect("r is in the list");
            if last != r {
                self.p_list[k] = last;
                self.p_pos[last] = k;
            }
            self.p_pos[r] = NONE;
        }
    }

    /// Flatten the rows; `lambda` from the warm start; `P` its support.
    fn load(
        &mut self,
        u_hat: &[[f64; 2]],
        rows: &[Row],
        limits: &[LimitRows],
        warm: &[f64],
        rank: &[usize],
    ) {
        self.nv = u_hat.len();
        self.rows.clear();
        self.rows.extend_from_slice(rows);
        self.limit_start.clear();
        self.inradius.clear();
        for (k, l) in limits.iter().enumerate() {
            self.limit_start.push(self.rows.len());
            let mut inradius = f64::INFINITY;
            for &(a_i, b, drive) in l.rows() {
                let kind = if drive {
                    ConstraintKind::Drive { robot: k }
                } else {
                    ConstraintKind::Speed { robot: k }
                };
                self.rows.push(Row {
                    kind,
                    i: k,
                    a_i,
                    j: None,
                    a_j: [0.0; 2],
                    b,
                });
                // Unit normals: a^T u <= |u| < b whenever |u| < b.
                inradius = inradius.min(b / dot(a_i, a_i).sqrt().max(1e-300));
            }
            self.inradius.push(inradius.max(0.0));
        }
        self.limit_start.push(self.rows.len());
        self.rank.clear();
        self.rank.extend_from_slice(rank);
        let m = self.rows.len();
        self.lambda.clear();
        self.lambda.extend((0..m).map(|r| {
            let l = warm.get(r).copied().unwrap_or(0.0);
            if l > 0.0 && l.is_finite() && !self.rows[r].is_zero() {
                l
            } else {
                0.0
            }
        }));
        self.state.clear();
        self.state.resize(m, State::Out);
        self.p_list.clear();
        self.p_pos.clear();
        self.p_pos.resize(m, NONE);
        self.warm_in.clear();
        for r in 0..m {
            let warm = self.lambda[r] > 0.0;
            self.warm_in.push(warm);
            if warm {
                self.state[r] = State::Added;
                self.p_insert(r);
            }
        }
        self.rhs.clear();
        self.rhs.extend(self.rows.iter().map(|r| r.excess(u_hat)));
        self.slack.clear();
        self.slack.resize(m, 0.0);
        self.z.clear();
        self.z.resize(m, 0.0);
        self.c.clear();
        self.c.resize(m, 0.0);
        self.border.reset(m);
    }

    /// Slack of the rows at `u`, and the most violated row outside `P`
    /// (beyond [`KKT_TOL`]; `NONE` if none). Robots well inside all their
    /// limit rows are skipped (`inside`): those rows have slack at least
    /// `inradius - |u|`.
    fn compute_slack(&mut self) -> usize {
        let first_limit = self.limit_start.first().copied().unwrap_or(self.rows.len());
        let (mut worst, mut worst_slack) = (NONE, -KKT_TOL);
        let mut consider = |r: usize, slack: f64, in_p: bool, zero: bool| {
            if !in_p && slack < worst_slack && !zero {
                worst = r;
                worst_slack = slack;
            }
        };
        for r in 0..first_limit {
            let s = -self.rows[r].excess(&self.u);
            self.slack[r] = s;
            if s < -KKT_TOL {
                consider(r, s, self.p_pos[r] != NONE, self.rows[r].is_zero());
            }
        }
        self.inside.clear();
        for k in 0..self.nv {
            let speed = dot(self.u[k], self.u[k]).sqrt();
            let inside = self.inradius[k] - speed > 1e-9;
            self.inside.push(inside);
            if !inside {
                for r in self.limit_start[k]..self.limit_start[k + 1] {
                    let row = &self.rows[r];
                    let s = row.b - dot(row.a_i, self.u[k]);
                    self.slack[r] = s;
                    if s < -KKT_TOL {
                        consider(r, s, self.p_pos[r] != NONE, row.is_zero());
                    }
                }
            }
        }
        worst
    }

    /// The KKT conditions at the current point (after [`Self::compute_slack`]).
    fn tight(&self) -> bool {
        let first_limit = self.limit_start.first().copied().unwrap_or(self.rows.len());
        let slack = |r: usize| {
            if r >= first_limit && self.inside[self.rows[r].i] {
                // Inside all its limits: never tight (see compute_slack).
                f64::INFINITY
            } else {
                self.slack[r]
            }
        };
        self.p_list
            .iter()
            .all(|&r| slack(r).abs() <= EQUALITY_TOL && self.lambda[r] >= -KKT_TOL)
            && (0..first_limit).all(|r| self.slack[r] >= -KKT_TOL)
            && (0..self.nv).all(|k| {
                self.inside[k]
                    || (self.limit_start[k]..self.limit_start[k + 1])
                        .all(|r| self.slack[r] >= -KKT_TOL)
            })
    }

    /// Largest `|slack|` over the rows of `P` (0 when solved exactly).
    fn equality_residual(&self) -> f64 {
        let first_limit = self.limit_start.first().copied().unwrap_or(self.rows.len());
        self.p_list
            .iter()
            .map(|&r| {
                if r >= first_limit && self.inside[self.rows[r].i] {
                    f64::INFINITY
                } else {
                    self.slack[r].abs()
                }
            })
            .fold(0.0, f64::max)
    }

    /// `u = u_hat - A^T lambda`.
    fn u_from_lambda(&mut self, u_hat: &[[f64; 2]]) {
        self.u.clear();
        self.u.extend_from_slice(u_hat);
        for &r in &self.p_list {
            let (row, l) = (&self.rows[r], self.lambda[r]);
            add(&mut self.u[row.i], row.a_i, -l);
            if let Some(j) = row.j {
                add(&mut self.u[j], row.a_j, -l);
            }
        }
    }

    /// `y = e_r - c` (over `P`) proves infeasibility: `y >= 0`, and
    /// `b^T y < 0` by more than `|A^T y|` can explain for speeds within
    /// `speed_bound_mps` (`y^T A u >= -|A^T y|_1 s` for every `u` allowed).
    fn certificate_checks(&mut self, r: usize, speed_bound_mps: f64) -> bool {
        let mut by = self.rows[r].b;
        self.resid.clear();
        self.resid.resize(self.nv, [0.0; 2]);
        let row = self.rows[r];
        add(&mut self.resid[row.i], row.a_i, 1.0);
        if let Some(j) = row.j {
            add(&mut self.resid[j], row.a_j, 1.0);
        }
        for &k in &self.p_list {
            let c = self.c[k];
            if c > 1e-12 {
                return false;
            }
            let row = self.rows[k];
            by -= c * row.b;
            add(&mut self.resid[row.i], row.a_i, -c);
            if let Some(j) = row.j {
                add(&mut self.resid[j], row.a_j, -c);
            }
        }
        let spill: f64 = self.resid.iter().map(|e| e[0].hypot(e[1])).sum::<f64>() * speed_bound_mps;
        by < -(spill + KKT_TOL)
    }
}

fn add(u: &mut [f64; 2], a: [f64; 2], s: f64) {
    u[0] += s * a[0];
    u[1] += s * a[1];
}

#[cfg(test)]
pub(crate) mod tests;
