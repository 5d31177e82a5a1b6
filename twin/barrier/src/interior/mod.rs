//! The interior-point solver: one cluster's QP solved by a sparse
//! primal-dual method (Mehrotra's predictor-corrector), then finished
//! exactly on the active set it identifies.
//!
//! # The problem and its central path
//! `min 1/2 |u - u_hat|^2 s.t. A u <= b` with slacks `s = b - A u >= 0` and
//! multipliers `lambda >= 0` has the KKT conditions
//!
//! ```text
//! r_d = u - u_hat + A^T lambda = 0,   r_p = A u + s - b = 0,   s o lambda = 0,
//! ```
//!
//! (`o` the elementwise product). The method follows `s o lambda = sigma mu 1`,
//! `mu = s^T lambda / m`, towards `mu = 0` from a start with `s, lambda > 0`
//! (it need not satisfy `r_p = 0`). Newton's step on the conditions with
//! `s o lambda = r_c` as the target,
//!
//! ```text
//! du + A^T dl = -r_d,   A du + ds = -r_p,   lambda o ds + s o dl = -r_c,
//! ```
//!
//! reduces, with `W = diag(lambda / s)`, to the normal equations over the
//! `2 n` velocity unknowns
//!
//! ```text
//! (I + A^T W A) du = -r_d - A^T S^{-1} (lambda o r_p - r_c),
//! ds = -r_p - A du,   dl = -(r_c + lambda o ds) / s.
//! ```
//!
//! `K = I + A^T W A` has the pattern of the contact graph for every `W`
//! (`normal`): 2 x 2 blocks, one per robot; the ordering (minimum degree
//! on the robot graph, `crate::ldl::minimum_degree`; nested dissection
//! for clusters of more than [`MIN_DEGREE_MAX_ROBOTS`]) and the
//! elimination tree are found once per working set (the minimum-degree
//! ordering is kept from the last working set, of this call or the last,
//! while the robot graph it was found for holds the new one and has at
//! most a third more pairs), and each iteration
//! refactors the values (`block_ldl`). Each iteration factors `K` once and
//! solves twice: the *predictor* (affine) step with `r_c = s o lambda`, the
//! step length `alpha_aff` to the boundary and `mu_aff` there give
//! `sigma = (mu_aff / mu)^3`; the *corrector* takes
//! `r_c = s o lambda + ds_aff o dl_aff - sigma mu`; while `mu` is above
//! [`CORRECTOR_MU`], one Gondzio centrality corrector follows (one more
//! solve: the products `s o lambda` at a longer trial step are pulled into
//! `[sigma mu / 10, 10 sigma mu]`; kept if it lengthens the step). The step goes
//! [`STEP_FRACTION`] of the way to the boundary (one length for `s` and
//! `lambda`, as the Hessian couples them), capped at 1.
//!
//! Many rows change between active and inactive in one factorisation: the
//! crossing crowd's jam changes 40-230 rows a step, which a method of one
//! row per pivot (`active_set`) pays for pivot by pivot.
//!
//! # Working set
//! Every kept row within reach (`r*`) enters the QP, but most are far from
//! binding, and each pair row adds a block to `K`: all of them make `K`
//! several times denser than the active rows do. The iterations run over a
//! working set `W`: rows with a warm multiplier, or whose slack at the
//! start or at `u_hat` is below a margin (one for pair rows, one for
//! one-robot rows, each adapted from solve to solve, see
//! [`NEAR_ACTIVE_MPS`]). The optimum over `W` is the optimum over all rows
//! when it satisfies them (it minimises over a larger set); otherwise the
//! rows it violates join `W` and the iterations restart from it, at most
//! [`WORKING_SET_ROUNDS`] times.
//!
//! # Start
//! From the previous call's answer (robots move millimetres per step) and
//! its multipliers, pushed into the interior: `s = max(b - A u, theta_s)`,
//! `lambda = max(lambda_warm, theta_l)` ([`START_SLACK`], [`START_MULTIPLIER`]).
//!
//! # Stop
//! When the residuals are below [`IPM_TOL`] and `mu` below [`MU_TOL`]; or,
//! once `mu` is below [`LOOSE_MU_TOL`], as soon as the residuals grow
//! (with `W` near `1e13` the normal equations lose digits, which one step
//! of iterative refinement per direction below [`REFINE_MU`] delays); or when a
//! factorisation is refused with `mu` below [`CROSSOVER_MU`]. The
//! crossover makes the answer exact in every case, or hands over. Before
//! that, from `mu` below [`EARLY_CROSSOVER_MU`] on, its first try (the
//! projection onto the rows with `lambda > 1e3 s`, accepted on the same
//! KKT test) is made early, once per hundredfold fall of `mu`: where the
//! active set is already plain it settles, and the last iterations
//! (`mu` falls about tenfold per iteration there) are saved; where it does
//! not, the iterations go on from the same iterate.
//!
//! # Finish (crossover)
//! The rows with `lambda > 1e3 s` are taken as the active set `S` (then, if
//! that does not settle, `1e6 s` and `s`: [`ACTIVE_RATIOS`]), and `u` is
//! recomputed as the exact projection of `u_hat` onto `{a_r^T u = b_r, r in S}`
//! by the method of multipliers with a fixed penalty `rho` ([`RHO`]):
//! `(I + rho A_S^T A_S) u = u_hat - A_S^T (z - rho b_S)`, `z <- z + rho (A_S u - b_S)`,
//! from `u` and `z = lambda_S` of the last iterate, each step solved for
//! the correction of `u` so that rounding scales with the residual rather
//! than with `rho b` (one factorisation; the error in `z` shrinks by
//! `1 / (1 + rho sigma_min^2)` a step, and dependent but consistent rows
//! are no obstacle). The answer is accepted when the KKT conditions hold to
//! [`crate::active_set::KKT_TOL`] (every row of `W`, `z >= 0`, the rows of
//! `S` tight to [`EQUALITY_TOL`]); rows that break them join or leave `S`
//! for up to [`CROSSOVER_ROUNDS`] rounds. Where the equalities stall short of
//! [`EQUALITY_TOL`] (no `u` holds them all: in the jammed crowd some of
//! the ~785 rows taken for 800 unknowns have a slack of `1e-9`-`1e-8` at
//! the optimum, and with `mu ~ 1e-12` their `lambda / s` is above `1e3`),
//! the residual `e = A_S u - b_S` of the least-squares point certifies
//! that a row with `e_r < 0` has slack at the optimum: the one with the
//! smallest `lambda / s` leaves `S` and the projection starts again (up
//! to [`CROSSOVER_DROPS`] times). Last, the method of multipliers
//! for the inequalities, `z <- max(0, z + rho (A u - b))` with `u`
//! minimising the augmented Lagrangian over the rows it holds (one
//! factorisation per change of those rows, at most
//! [`CROSSOVER_FACTORIZATIONS`]), accepted on the same KKT test plus
//! `|u - u_hat + A^T z| <=` [`STATIONARITY_TOL`]. If none settles, the
//! solve reports [`Outcome::Unpolished`], and the caller finishes with the
//! active-set method warm-started from these multipliers (the rows with
//! `lambda > 1e3 s`). The multipliers carry the penalty's rounding,
//! `rho ulp(b)`, about `1e-10`; `u` does not.
//!
//! # Failure
//! An infeasible QP has no central path: `lambda` grows without bound. Past
//! [`LAMBDA_MAX`], or after [`MAX_ITERATIONS`], or on a failed
//! factorisation farther out (after one retry with the weights capped at
//! [`W_RETRY_CAP`]), the solve reports [`Outcome::Failed`] and the caller
//! falls back as before (the active-set method, which proves infeasibility
//! with a Farkas certificate, then clarabel).

mod block_ldl;
mod normal;

use std::time::Instant;

use crate::active_set::KKT_TOL;
use crate::output::{ConstraintKind, InteriorPointTimings};
use crate::rows::{LimitRows, Row, dot};

/// Dual and primal residuals (m/s) below which the iterates are converged.
const IPM_TOL: f64 = 1e-9;
/// `mu` (m^2/s^2) below which the iterates are converged.
const MU_TOL: f64 = 1e-12;
/// `mu` below which growing residuals stop the iterations (rounding).
const LOOSE_MU_TOL: f64 = 1e-10;
/// `mu` below which a failed factorisation hands over to the crossover.
const CROSSOVER_MU: f64 = 1e-8;
/// The weights' cap when a factorisation fails farther out.
const W_RETRY_CAP: f64 = 1e8;
/// The smallest slack and the smallest multiplier of the start. Pushed
/// this far in, the warm start is central enough that the first steps are
/// not cut short at the boundary (from `1e-3` for both, the crowd's jams
/// spent their first three to five iterations on steps of a few tenths).
const START_SLACK: f64 = 1e-2;
const START_MULTIPLIER: f64 = 0.1;
/// Once `mu` is below this and the residuals below
/// [`EARLY_CROSSOVER_RESIDUAL`], the crossover's projection (rows with
/// `lambda > 1e3 s`) is tried before iterating on; if it does not settle,
/// the iterations go on from where they were, and it is tried again once
/// `mu` has shrunk by [`EARLY_CROSSOVER_RETRY`].
const EARLY_CROSSOVER_MU: f64 = 1e-8;
const EARLY_CROSSOVER_RESIDUAL: f64 = 1e-7;
const EARLY_CROSSOVER_RETRY: f64 = 0.01;
/// Iterations before giving up.
pub(crate) const MAX_ITERATIONS: usize = 50;
/// A multiplier this large means no central path (infeasible, in practice).
pub(crate) const LAMBDA_MAX: f64 = 1e6;
/// The crossover takes the rows with `lambda > ratio s` as active, for
/// each ratio in turn until one settles. At the last iterate a strictly
/// active row has `lambda / s ~ 1e9` and an inactive one `~ 1e-9`; rows
/// near `1` are weakly active (both near 0 at the optimum, as the third
/// row of three nearly collinear robots), and holding them with equality
/// can make the projection ill-posed, so they are left out first (the
/// rounds add back those the answer violates).
const ACTIVE_RATIOS: [f64; 3] = [1e3, 1e6, 1.0];
/// The penalty of the crossover's method of multipliers.
const RHO: f64 = 1e6;
/// Multiplier steps of the crossover's projection.
const AL_STEPS: usize = 15;
/// Active-set corrections of the crossover's projection.
const CROSSOVER_ROUNDS: usize = 4;
/// Rows the crossover's last projections may drop where the equalities
/// are inconsistent (per active ratio; see
/// [`InteriorPointQp::drop_inconsistent`]). The early tries drop none:
/// there they cost a factorisation each and saved no iteration.
const CROSSOVER_DROPS: usize = 3;
/// Multiplier steps (solves) of the crossover's method of multipliers.
const CROSSOVER_STEPS: usize = 20;
/// Factorisations of the crossover (one per change of `S`).
const CROSSOVER_FACTORIZATIONS: usize = 4;
/// `u - u_hat + A^T z` must vanish to this (m/s) at the crossover's answer.
const STATIONARITY_TOL: f64 = 1e-9;
/// Rows of `S` must hold with equality to this (m/s).
const EQUALITY_TOL: f64 = 1e-10;
/// Rows whose slack at the start or at `u_hat` is below a margin (m/s)
/// start in the working set; one margin for one-robot rows and one for
/// pair rows, each this at first, then adapted between the two bounds
/// (doubled after a solve in which rows of its kind had to join `W`,
/// shrunk by a tenth after one in which none did).
const NEAR_ACTIVE_MPS: f64 = 0.01;
const NEAR_MIN_MPS: f64 = 0.005;
const NEAR_MAX_MPS: f64 = 0.2;
/// Working sets tried before handing over to the active-set method.
const WORKING_SET_ROUNDS: usize = 4;
/// Clusters up to this many robots are ordered by minimum degree, larger
/// ones by nested dissection.
const MIN_DEGREE_MAX_ROBOTS: usize = 2000;
/// `mu` below which each direction gets a step of iterative refinement.
const REFINE_MU: f64 = 1e-8;
/// Gondzio's centrality correctors per iteration while `mu` is above
/// [`CORRECTOR_MU`] (below, they made the crossover settle less often);
/// each aims at a step [`CORRECTOR_REACH`] longer and is kept if it gains
/// [`CORRECTOR_GAIN`] of that.
const CORRECTORS: usize = 1;
const CORRECTOR_MU: f64 = 1e-5;
const CORRECTOR_REACH: f64 = 0.2;
const CORRECTOR_GAIN: f64 = 0.1;
/// Fraction of the way to the boundary a step goes.
const STEP_FRACTION: f64 = 0.99;

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// The KKT conditions hold exactly (to [`KKT_TOL`]) on the identified
    /// set: `u` is the optimum.
    Solved {
        iterations: usize,
        factorizations: usize,
    },
    /// The iterates converged but the crossover did not settle;
    /// [`InteriorPointQp::multipliers`] holds the interior multipliers of the
    /// rows with `lambda > 1e3 s` (0 elsewhere), a warm start for the
    /// active-set method.
    Unpolished { iterations: usize },
    /// No convergence.
    Failed(Stall),
}

/// Why the iterations stopped without converging.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stall {
    /// [`MAX_ITERATIONS`] reached.
    MaxIterations,
    /// A multiplier passed [`LAMBDA_MAX`] (likely infeasible).
    Diverged,
    /// A factorisation failed, or a value is not finite.
    Numerical,
}

/// Reusable buffers.
#[derive(Clone, Debug, Default)]
pub(crate) struct InteriorPointQp {
    /// The problem's rows, then each robot's limit rows.
    all: Vec<Row>,
    /// Multipliers of `all`.
    lambda_all: Vec<f64>,
    /// Which rows of `all` are in the working set `W`, and `W` in order.
    in_w: Vec<bool>,
    sel: Vec<usize>,
    warm_w: Vec<f64>,
    /// The working set's current margins (m/s): one-robot rows, pair rows.
    near_mps: [f64; 2],
    /// Elimination ranks of the robots, and the ordering's work space.
    rank: Vec<usize>,
    md_work: Vec<u64>,
    /// The robot pairs of `W` (sorted), and those the minimum-degree
    /// `rank` was found for, over `ordered_nv` robots.
    pairs: Vec<(usize, usize)>,
    ordered_pairs: Vec<(usize, usize)>,
    ordered_nv: usize,
    /// The rows of `W`; the iterates below are over them.
    rows: Vec<Row>,
    u_hat: Vec<[f64; 2]>,
    u: Vec<[f64; 2]>,
    s: Vec<f64>,
    lambda: Vec<f64>,
    w: Vec<f64>,
    /// `1 / s` and `1 / lambda` of the current iterate (divisions are the
    /// row loops' main cost: one of each per row and iteration), and the
    /// complementarity target `r_c` of the direction being found.
    inv_s: Vec<f64>,
    inv_l: Vec<f64>,
    rc: Vec<f64>,
    rp: Vec<f64>,
    rd: Vec<[f64; 2]>,
    rhs: Vec<[f64; 2]>,
    du: Vec<[f64; 2]>,
    ds: Vec<f64>,
    dl: Vec<f64>,
    ds_aff: Vec<f64>,
    dl_aff: Vec<f64>,
    in_s: Vec<bool>,
    z: Vec<f64>,
    /// The residual of a direction, refined.
    resid: Vec<[f64; 2]>,
    /// The last iterate's `u`, kept while the crossover tries.
    u_iterate: Vec<[f64; 2]>,
    /// The centrality corrector's complementarity change and its combined
    /// direction.
    dv: Vec<f64>,
    ds_c: Vec<f64>,
    dl_c: Vec<f64>,
    normal: normal::Normal,
    /// Whether the iterations ended with an early crossover that settled
    /// (`u` the optimum over `W`, `lambda` its multipliers).
    settled: bool,
    factorizations: usize,
    timings: InteriorPointTimings,
}

impl InteriorPointQp {
    /// Solve over local robots `0..u_hat.len()` (`rows` in local indices,
    /// `limits[k]` robot `k`'s speed and drive rows, `points[k]` its
    /// certified point, for the ordering). `u_start` is a guess of the
    /// answer (empty: `u_hat`), `warm[r]` a starting multiplier per row in
    /// [`Self::multipliers`]'s order. On [`Outcome::Solved`], `out` holds `u*`
    /// and [`Self::multipliers`] its multipliers.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn solve(
        &mut self,
        u_hat: &[[f64; 2]],
        rows: &[Row],
        limits: &[LimitRows],
        u_start: &[[f64; 2]],
        warm: &[f64],
        points: &[[f64; 2]],
        out: &mut Vec<[f64; 2]>,
    ) -> Outcome {
        self.load(u_hat, rows, limits);
        self.factorizations = 0;
        self.u.clear();
        if u_start.len() == u_hat.len() {
            self.u.extend_from_slice(u_start);
        } else {
            self.u.extend_from_slice(u_hat);
        }
        let m = self.all.len();
        self.lambda_all.clear();
        self.lambda_all.extend((0..m).map(|r| {
            let l = warm.get(r).copied().unwrap_or(0.0);
            if l.is_finite() && l > 0.0 { l } else { 0.0 }
        }));
        // The working set: rows with a multiplier, or nearly met at the
        // start or at u_hat.
        self.in_w.clear();
        for margin in &mut self.near_mps {
            if *margin < NEAR_MIN_MPS {
                *margin = NEAR_ACTIVE_MPS;
            }
        }
        let near_mps = self.near_mps;
        for (r, row) in self.all.iter().enumerate() {
            // Pair rows and one-robot rows (limits, walls, obstacles: most
            // rows, none adding to K's pattern) by margins of their own.
            let margin = near_mps[usize::from(row.j.is_some())];
            let near = row.excess(&self.u) > -margin || row.excess(u_hat) > -margin;
            self.in_w.push(near || self.lambda_all[r] > 0.0);
        }
        let mut joined = [false; 2];
        let mut iterations = 0;
        for _ in 0..WORKING_SET_ROUNDS {
            self.gather(points);
            let outcome = self.solve_working_set();
            let its = match outcome {
                Ok(its) => its,
                Err(stall) => {
                    self.flush_timings();
                    return Outcome::Failed(stall);
                }
            };
            iterations += its;
            let polished = self.settled || self.crossover();
            for (k, &r) in self.sel.iter().enumerate() {
                self.lambda_all[r] = self.lambda[k];
            }
            if !polished {
                self.flush_timings();
                return Outcome::Unpolished { iterations };
            }
            // Rows outside W the answer violates join it.
            let mut grown = false;
            for (r, row) in self.all.iter().enumerate() {
                if !self.in_w[r] && row.excess(&self.u) > KKT_TOL {
                    self.in_w[r] = true;
                    grown = true;
                    joined[usize::from(row.j.is_some())] = true;
                }
            }
            if !grown {
                // Adapt each margin: grow it when rows of its kind had to
                // join W, else shrink it (a smaller W, a sparser K), within
                // [NEAR_MIN_MPS, NEAR_MAX_MPS].
                for (margin, joined) in self.near_mps.iter_mut().zip(joined) {
                    *margin = if joined {
                        (2.0 * *margin).min(NEAR_MAX_MPS)
                    } else {
                        (0.9 * *margin).max(NEAR_MIN_MPS)
                    };
                }
                out.clear();
                out.extend_from_slice(&self.u);
                self.flush_timings();
                return Outcome::Solved {
                    iterations,
                    factorizations: self.factorizations,
                };
            }
        }
        self.flush_timings();
        Outcome::Unpolished { iterations }
    }

    /// The multipliers, one per row: the problem rows, then each robot's
    /// limit rows in order.
    pub(crate) fn multipliers(&self) -> &[f64] {
        &self.lambda_all
    }

    /// The time spent so far, and zero it.
    pub(crate) fn take_timings(&mut self) -> InteriorPointTimings {
        std::mem::take(&mut self.timings)
    }

    fn flush_timings(&mut self) {
        self.timings.factor_s += self.normal.factor_s;
        self.timings.solve_s += self.normal.solve_s;
        self.normal.factor_s = 0.0;
        self.normal.solve_s = 0.0;
    }

    fn load(&mut self, u_hat: &[[f64; 2]], rows: &[Row], limits: &[LimitRows]) {
        self.u_hat.clear();
        self.u_hat.extend_from_slice(u_hat);
        self.all.clear();
        self.all.extend_from_slice(rows);
        for (k, l) in limits.iter().enumerate() {
            for &(a_i, b, drive) in l.rows() {
                let kind = if drive {
                    ConstraintKind::Drive { robot: k }
                } else {
                    ConstraintKind::Speed { robot: k }
                };
                self.all.push(Row {
                    kind,
                    i: k,
                    a_i,
                    j: None,
                    a_j: [0.0; 2],
                    b,
                });
            }
        }
    }

    /// The rows of `W` into `rows`, and the ordering of `K` for them:
    /// minimum degree (kept from the last graph that holds this one), or
    /// nested dissection with the band the longest pair row of `W` spans.
    fn gather(&mut self, points: &[[f64; 2]]) {
        let t = Instant::now();
        self.sel.clear();
        self.rows.clear();
        let mut band: f64 = 0.0;
        for (r, row) in self.all.iter().enumerate() {
            if self.in_w[r] {
                self.sel.push(r);
                self.rows.push(*row);
                if let (Some(j), true) = (row.j, points.len() == self.u_hat.len()) {
                    let (p, q) = (points[row.i], points[j]);
                    band = band.max((p[0] - q[0]).hypot(p[1] - q[1]));
                }
            }
        }
        let nv = self.u_hat.len();
        if nv <= MIN_DEGREE_MAX_ROBOTS {
            // The robot graph of W; the last ordering serves again if it was
            // found for a graph that holds this one (the fill of a subgraph
            // in the same order is a subset) and not much larger.
            self.pairs.clear();
            self.pairs.extend(
                self.rows
                    .iter()
                    .filter_map(|r| r.j.filter(|&j| j != r.i).map(|j| (r.i.min(j), r.i.max(j)))),
            );
            self.pairs.sort_unstable();
            self.pairs.dedup();
            let reuse = self.rank.len() == nv
                && self.ordered_nv == nv
                && 4 * self.pairs.len() >= 3 * self.ordered_pairs.len()
                && is_sorted_subset(&self.pairs, &self.ordered_pairs);
            if !reuse {
                let pairs = self.pairs.iter().copied();
                crate::ldl::minimum_degree(nv, pairs, &mut self.md_work, &mut self.rank);
                self.ordered_nv = nv;
                self.ordered_pairs.clone_from(&self.pairs);
            }
        } else if points.len() == nv {
            crate::ldl::nested_dissection(points, band * (1.0 + 1e-9), &mut self.rank);
        } else {
            self.rank.clear();
        }
        self.normal
            .analyse(self.u_hat.len(), &self.rows, &self.rank);
        self.timings.analyse_s += t.elapsed().as_secs_f64();
    }

    /// The iterations over `W` from the current `u` and `lambda_all`.
    fn solve_working_set(&mut self) -> Result<usize, Stall> {
        self.warm_w.clear();
        self.warm_w
            .extend(self.sel.iter().map(|&r| self.lambda_all[r]));
        let warm = std::mem::take(&mut self.warm_w);
        self.start(&warm);
        self.warm_w = warm;
        self.iterate()
    }

    /// The warm start pushed into the interior (see the module docs), from
    /// the current `u`.
    fn start(&mut self, warm: &[f64]) {
        let m = self.rows.len();
        self.s.clear();
        self.lambda.clear();
        for (r, row) in self.rows.iter().enumerate() {
            self.s.push((-row.excess(&self.u)).max(START_SLACK));
            self.lambda.push(warm[r].max(START_MULTIPLIER));
        }
        for v in [
            &mut self.w,
            &mut self.inv_s,
            &mut self.inv_l,
            &mut self.rc,
            &mut self.rp,
            &mut self.ds,
            &mut self.dl,
        ] {
            v.clear();
            v.resize(m, 0.0);
        }
        for v in [&mut self.ds_aff, &mut self.dl_aff] {
            v.clear();
            v.resize(m, 0.0);
        }
        let nv = self.u_hat.len();
        for v in [&mut self.rd, &mut self.rhs, &mut self.du] {
            v.clear();
            v.resize(nv, [0.0; 2]);
        }
    }

    /// Mehrotra's predictor-corrector until converged; the iteration count.
    fn iterate(&mut self) -> Result<usize, Stall> {
        let m = self.rows.len().max(1) as f64;
        let mut last_residual = f64::INFINITY;
        self.settled = false;
        let mut early_mu = EARLY_CROSSOVER_MU;
        for it in 0..MAX_ITERATIONS {
            let t = Instant::now();
            // Residuals.
            let mut rp_max: f64 = 0.0;
            let mut gap = 0.0;
            let mut l_max: f64 = 0.0;
            self.rd.clear();
            for (u, uh) in self.u.iter().zip(&self.u_hat) {
                self.rd.push([u[0] - uh[0], u[1] - uh[1]]);
            }
            for (r, row) in self.rows.iter().enumerate() {
                let (s, l) = (self.s[r], self.lambda[r]);
                let rp = row.excess(&self.u) + s;
                self.rp[r] = rp;
                rp_max = rp_max.max(rp.abs());
                gap += s * l;
                l_max = l_max.max(l);
                add(&mut self.rd[row.i], row.a_i, l);
                if let Some(j) = row.j {
                    add(&mut self.rd[j], row.a_j, l);
                }
                let inv_s = 1.0 / s;
                self.inv_s[r] = inv_s;
                self.inv_l[r] = 1.0 / l;
                self.w[r] = (l * inv_s).min(1e13);
            }
            let rd_max = self
                .rd
                .iter()
                .map(|v| v[0].abs().max(v[1].abs()))
                .fold(0.0, f64::max);
            let mu = gap / m;
            self.timings.rows_s += t.elapsed().as_secs_f64();
            if !(rd_max.is_finite() && rp_max.is_finite() && mu.is_finite()) {
                return Err(Stall::Numerical);
            }
            // Converged; or close, with rounding now growing the residuals
            // (W is huge): the crossover finishes either way.
            let done = rd_max <= IPM_TOL && rp_max <= IPM_TOL && mu <= MU_TOL;
            let worsening = mu <= LOOSE_MU_TOL && rd_max.max(rp_max) > last_residual;
            if done || worsening {
                return Ok(it);
            }
            if mu <= early_mu && rd_max.max(rp_max) <= EARLY_CROSSOVER_RESIDUAL {
                // Try the crossover now: settled, it is the same answer as
                // at the end (the same KKT test), iterations earlier.
                early_mu = mu * EARLY_CROSSOVER_RETRY;
                self.u_iterate.clear();
                self.u_iterate.extend_from_slice(&self.u);
                if self.crossover_equality(ACTIVE_RATIOS[0], 0) {
                    self.settled = true;
                    return Ok(it);
                }
                // It left lambda alone; restore u and the weights it used.
                self.u.copy_from_slice(&self.u_iterate);
                for r in 0..self.rows.len() {
                    self.w[r] = (self.lambda[r] * self.inv_s[r]).min(1e13);
                }
            }
            last_residual = rd_max.max(rp_max);
            if l_max > LAMBDA_MAX {
                return Err(Stall::Diverged);
            }
            self.factorizations += 1;
            if !self.normal.factor(&self.rows, &self.w) {
                // Rounding in K's huge entries: close enough, the crossover
                // finishes; else retry with the weights capped.
                if mu <= CROSSOVER_MU {
                    return Ok(it);
                }
                for w in &mut self.w {
                    *w = w.min(W_RETRY_CAP);
                }
                self.factorizations += 1;
                if !self.normal.factor(&self.rows, &self.w) {
                    return Err(Stall::Numerical);
                }
            }
            // Predictor: r_c = s o lambda.
            let refine = mu <= REFINE_MU;
            let alpha = self.direction(None, refine);
            let t = Instant::now();
            std::mem::swap(&mut self.ds, &mut self.ds_aff);
            std::mem::swap(&mut self.dl, &mut self.dl_aff);
            let mut gap_aff = 0.0;
            for r in 0..self.rows.len() {
                gap_aff += (self.s[r] + alpha * self.ds_aff[r])
                    * (self.lambda[r] + alpha * self.dl_aff[r]);
            }
            let sigma = (gap_aff / gap).powi(3).clamp(0.0, 1.0);
            self.timings.rows_s += t.elapsed().as_secs_f64();
            // Corrector.
            let mut alpha_max = self.direction(Some(sigma * mu), refine);
            let correctors = if mu > CORRECTOR_MU { CORRECTORS } else { 0 };
            for _ in 0..correctors {
                if alpha_max * STEP_FRACTION >= 1.0 {
                    break;
                }
                match self.centrality_corrector(alpha_max, sigma * mu) {
                    Some(a) => alpha_max = a,
                    None => break,
                }
            }
            let alpha = (STEP_FRACTION * alpha_max).min(1.0);
            let t = Instant::now();
            for (u, du) in self.u.iter_mut().zip(&self.du) {
                add(u, *du, alpha);
            }
            for r in 0..self.rows.len() {
                self.s[r] += alpha * self.ds[r];
                self.lambda[r] += alpha * self.dl[r];
            }
            self.timings.rows_s += t.elapsed().as_secs_f64();
        }
        Err(Stall::MaxIterations)
    }

    /// The Newton direction into `du, ds, dl`: the predictor (`target`
    /// `None`, `r_c = s o lambda`) or the corrector (`r_c = s o lambda +
    /// ds_aff o dl_aff - target`), with `rp`, `rd` and `w` current. Returns
    /// the largest step keeping `s` and `lambda` nonnegative along it, capped
    /// at `1 / STEP_FRACTION` (the caller caps the step at 1).
    fn direction(&mut self, target: Option<f64>, refine: bool) -> f64 {
        let t = Instant::now();
        // rhs = -r_d - A^T ((lambda o r_p - r_c) / s).
        for (h, d) in self.rhs.iter_mut().zip(&self.rd) {
            *h = [-d[0], -d[1]];
        }
        match target {
            None => {
                for (rc, (s, l)) in self.rc.iter_mut().zip(self.s.iter().zip(&self.lambda)) {
                    *rc = s * l;
                }
            }
            Some(target_mu) => {
                let aff = self.ds_aff.iter().zip(&self.dl_aff);
                for ((rc, (s, l)), (ds, dl)) in self
                    .rc
                    .iter_mut()
                    .zip(self.s.iter().zip(&self.lambda))
                    .zip(aff)
                {
                    *rc = s * l + ds * dl - target_mu;
                }
            }
        }
        for (r, row) in self.rows.iter().enumerate() {
            let y = (self.lambda[r] * self.rp[r] - self.rc[r]) * self.inv_s[r];
            add(&mut self.rhs[row.i], row.a_i, -y);
            if let Some(j) = row.j {
                add(&mut self.rhs[j], row.a_j, -y);
            }
        }
        self.timings.rows_s += t.elapsed().as_secs_f64();
        self.du.copy_from_slice(&self.rhs);
        self.normal.solve(&mut self.du);
        if refine {
            self.refine_direction();
        }
        let t = Instant::now();
        // The step to the boundary as its inverse, the largest of
        // -ds / s and -dl / lambda (no division per row).
        let mut ratio = STEP_FRACTION;
        for (r, row) in self.rows.iter().enumerate() {
            let mut adu = dot(row.a_i, self.du[row.i]);
            if let Some(j) = row.j {
                adu += dot(row.a_j, self.du[j]);
            }
            let l = self.lambda[r];
            let inv_s = self.inv_s[r];
            let ds = -self.rp[r] - adu;
            let dl = -(self.rc[r] + l * ds) * inv_s;
            self.ds[r] = ds;
            self.dl[r] = dl;
            ratio = ratio.max(-ds * inv_s).max(-dl * self.inv_l[r]);
        }
        self.timings.rows_s += t.elapsed().as_secs_f64();
        1.0 / ratio
    }

    /// One step of iterative refinement of `du` against `K du = rhs`:
    /// `du += K^{-1} (rhs - du - A^T W A du)` (near the end `W` reaches
    /// `1e13` and the factorisation alone loses digits).
    fn refine_direction(&mut self) {
        let t = Instant::now();
        self.resid.clear();
        for (h, d) in self.rhs.iter().zip(&self.du) {
            self.resid.push([h[0] - d[0], h[1] - d[1]]);
        }
        for (r, row) in self.rows.iter().enumerate() {
            let w = self.w[r];
            if w == 0.0 {
                continue;
            }
            let mut adu = dot(row.a_i, self.du[row.i]);
            if let Some(j) = row.j {
                adu += dot(row.a_j, self.du[j]);
            }
            add(&mut self.resid[row.i], row.a_i, -w * adu);
            if let Some(j) = row.j {
                add(&mut self.resid[j], row.a_j, -w * adu);
            }
        }
        self.timings.rows_s += t.elapsed().as_secs_f64();
        self.normal.solve(&mut self.resid);
        for (d, e) in self.du.iter_mut().zip(&self.resid) {
            add(d, *e, 1.0);
        }
    }

    /// Gondzio's centrality corrector on the direction `du, ds, dl` (whose
    /// step to the boundary is `alpha`), for the target `s o lambda = t`:
    /// the complementarity products at a longer trial step are pulled into
    /// `[t / 10, 10 t]` by a direction with zero residuals on the same
    /// factorisation, added to the direction if that lengthens its step
    /// enough. Returns the new step to the boundary, or `None` (the
    /// direction unchanged).
    fn centrality_corrector(&mut self, alpha: f64, target: f64) -> Option<f64> {
        let t0 = Instant::now();
        let trial = (alpha + CORRECTOR_REACH).min(1.0);
        let (lo, hi) = (0.1 * target, 10.0 * target);
        self.rhs.fill([0.0; 2]);
        self.dv.clear();
        for (r, row) in self.rows.iter().enumerate() {
            let v = (self.s[r] + trial * self.ds[r]) * (self.lambda[r] + trial * self.dl[r]);
            let dv = if v < lo {
                lo - v
            } else if v > hi {
                (hi - v).max(-hi)
            } else {
                0.0
            };
            self.dv.push(dv);
            if dv != 0.0 {
                let y = dv * self.inv_s[r];
                add(&mut self.rhs[row.i], row.a_i, -y);
                if let Some(j) = row.j {
                    add(&mut self.rhs[j], row.a_j, -y);
                }
            }
        }
        self.timings.rows_s += t0.elapsed().as_secs_f64();
        self.normal.solve(&mut self.rhs);
        let t0 = Instant::now();
        // The combined direction's step: ds' = ds - A du_c,
        // dl' = dl + (dv - lambda o (ds' - ds)) / s.
        let mut ratio = STEP_FRACTION;
        self.ds_c.clear();
        self.dl_c.clear();
        for (r, row) in self.rows.iter().enumerate() {
            let mut adu = dot(row.a_i, self.rhs[row.i]);
            if let Some(j) = row.j {
                adu += dot(row.a_j, self.rhs[j]);
            }
            let inv_s = self.inv_s[r];
            let dsc = -adu;
            let dlc = (self.dv[r] - self.lambda[r] * dsc) * inv_s;
            let (ds, dl) = (self.ds[r] + dsc, self.dl[r] + dlc);
            self.ds_c.push(ds);
            self.dl_c.push(dl);
            ratio = ratio.max(-ds * inv_s).max(-dl * self.inv_l[r]);
        }
        let alpha_new = 1.0 / ratio;
        let accepted = alpha_new >= alpha + CORRECTOR_GAIN * CORRECTOR_REACH;
        if accepted {
            std::mem::swap(&mut self.ds, &mut self.ds_c);
            std::mem::swap(&mut self.dl, &mut self.dl_c);
            for (d, c) in self.du.iter_mut().zip(&self.rhs) {
                add(d, *c, 1.0);
            }
        }
        self.timings.rows_s += t0.elapsed().as_secs_f64();
        accepted.then_some(alpha_new)
    }

    /// The exact finish (see the module docs); on success `u` is the
    /// optimum and `lambda` its multipliers. Otherwise `lambda` keeps the
    /// interior multipliers of the rows with `lambda > 1e3 s` (0 elsewhere).
    fn crossover(&mut self) -> bool {
        self.u_iterate.clear();
        self.u_iterate.extend_from_slice(&self.u);
        for ratio in ACTIVE_RATIOS {
            if self.crossover_equality(ratio, CROSSOVER_DROPS) {
                return true;
            }
            self.u.copy_from_slice(&self.u_iterate);
        }
        self.crossover_multipliers()
    }

    /// The crossover's first tries: the projection onto the rows with
    /// `lambda > ratio s` held with equality, corrected for a few rounds. On
    /// success `u` is the optimum and `lambda` its multipliers; otherwise
    /// `u` and `lambda` are left as they were.
    fn crossover_equality(&mut self, ratio: f64, max_drops: usize) -> bool {
        let m = self.rows.len();
        self.in_s.clear();
        self.in_s
            .extend((0..m).map(|r| self.lambda[r] > ratio * self.s[r] && !self.rows[r].is_zero()));
        self.z.clear();
        self.z
            .extend((0..m).map(|r| if self.in_s[r] { self.lambda[r] } else { 0.0 }));
        let (mut rounds, mut drops) = (0, 0);
        while rounds < CROSSOVER_ROUNDS {
            let ok = self.project();
            if !ok {
                // The equalities stalled: no u holds them all (the
                // projection's residual stays); one of the rows it leaves
                // slack is inactive at the optimum.
                if drops == max_drops || !self.drop_inconsistent() {
                    break;
                }
                drops += 1;
                continue;
            }
            rounds += 1;
            let mut changed = false;
            for r in 0..m {
                if self.in_s[r] && self.z[r] < -KKT_TOL {
                    self.in_s[r] = false;
                    self.z[r] = 0.0;
                    changed = true;
                } else if !self.in_s[r] && self.rows[r].excess(&self.u) > KKT_TOL {
                    self.in_s[r] = true;
                    changed = true;
                }
            }
            if !changed {
                for (l, &z) in self.lambda.iter_mut().zip(&self.z) {
                    *l = z.max(0.0);
                }
                return true;
            }
        }
        false
    }

    /// `S` is inconsistent: `u` is (near) its least-squares point, and the
    /// residual `e = A_S u - b_S` is in the left null space of `A_S` with
    /// `e^T (A_S u* - b_S) = |e|^2 > 0` at the optimum `u*` (`A_S^T e = 0`),
    /// so some row with `e_r < 0` has slack at `u*`. Drop the one of those
    /// the iterate holds least firmly (smallest `lambda / s`) and start the
    /// projection again from the iterate; `false` if there is none.
    fn drop_inconsistent(&mut self) -> bool {
        let mut best = None;
        let mut best_ratio = f64::INFINITY;
        for r in 0..self.rows.len() {
            if self.in_s[r] && self.rows[r].excess(&self.u) < 0.0 {
                let ratio = self.lambda[r] * self.inv_s[r];
                if ratio < best_ratio {
                    best_ratio = ratio;
                    best = Some(r);
                }
            }
        }
        let Some(drop) = best else {
            return false;
        };
        self.in_s[drop] = false;
        for r in 0..self.rows.len() {
            self.z[r] = if self.in_s[r] { self.lambda[r] } else { 0.0 };
        }
        self.u.copy_from_slice(&self.u_iterate);
        true
    }

    /// One step towards the augmented Lagrangian's minimiser for `S` (the
    /// normal matrix factored with weight `RHO` on the rows of `S`), in
    /// correction form: `r = u_hat - u - A_S^T (z + rho (A_S u - b_S))`,
    /// `u <- u + K^{-1} r`.
    fn correct_towards_s(&mut self) {
        for (r, (uh, u)) in self.rhs.iter_mut().zip(self.u_hat.iter().zip(&self.u)) {
            *r = [uh[0] - u[0], uh[1] - u[1]];
        }
        for r in 0..self.rows.len() {
            if self.in_s[r] {
                let row = &self.rows[r];
                let y = self.z[r] + RHO * row.excess(&self.u);
                add(&mut self.rhs[row.i], row.a_i, -y);
                if let Some(j) = row.j {
                    add(&mut self.rhs[j], row.a_j, -y);
                }
            }
        }
        self.normal.solve(&mut self.rhs);
        for (u, d) in self.u.iter_mut().zip(&self.rhs) {
            add(u, *d, 1.0);
        }
    }

    /// Project `u_hat` onto the rows of `S` held with equality, from the
    /// multipliers `z`: `u` and `z`; `false` if the equalities do not
    /// settle.
    fn project(&mut self) -> bool {
        let m = self.rows.len();
        for r in 0..m {
            self.w[r] = if self.in_s[r] { RHO } else { 0.0 };
        }
        self.factorizations += 1;
        if !self.normal.factor(&self.rows, &self.w) {
            return false;
        }
        // In correction form, so that rounding scales with the residual,
        // not with rho b: r = u_hat - u - A_S^T (z + rho (A_S u - b_S)),
        // u <- u + K^{-1} r, then z <- z + rho (A_S u - b_S).
        let mut last = f64::INFINITY;
        for _ in 0..AL_STEPS {
            self.correct_towards_s();
            let mut worst: f64 = 0.0;
            for r in 0..m {
                if self.in_s[r] {
                    let e = self.rows[r].excess(&self.u);
                    self.z[r] += RHO * e;
                    worst = worst.max(e.abs());
                }
            }
            if !worst.is_finite() {
                return false;
            }
            // Until rounding: the multipliers settle a step after `u` does.
            let settled = worst <= 1e-16 || worst > 0.5 * last;
            last = worst;
            if settled {
                break;
            }
        }
        last <= EQUALITY_TOL
    }

    /// The crossover's last try: the method of multipliers for the
    /// inequalities from the last iterate (see the module docs).
    fn crossover_multipliers(&mut self) -> bool {
        let m = self.rows.len();
        self.in_s.clear();
        self.in_s.resize(m, false);
        self.z.clear();
        self.z.extend_from_slice(&self.lambda);
        let mut factored = 0;
        for _ in 0..CROSSOVER_STEPS {
            // S: the rows the augmented Lagrangian holds at u.
            let mut changed = false;
            for r in 0..m {
                let row = &self.rows[r];
                let want = !row.is_zero() && self.z[r] + RHO * row.excess(&self.u) > 0.0;
                if want != self.in_s[r] {
                    self.in_s[r] = want;
                    changed = true;
                }
            }
            if changed || factored == 0 {
                if factored == CROSSOVER_FACTORIZATIONS {
                    break;
                }
                for r in 0..m {
                    self.w[r] = if self.in_s[r] { RHO } else { 0.0 };
                }
                self.factorizations += 1;
                factored += 1;
                if !self.normal.factor(&self.rows, &self.w) {
                    break;
                }
            }
            self.correct_towards_s();
            // Multipliers: z <- max(0, z + rho (A u - b)); then the KKT
            // conditions at (u, z): rows hold, z > 0 only on tight rows, and
            // u = u_hat - A^T z.
            let mut kkt = true;
            for (d, (u, uh)) in self.rd.iter_mut().zip(self.u.iter().zip(&self.u_hat)) {
                *d = [u[0] - uh[0], u[1] - uh[1]];
            }
            for r in 0..m {
                let row = &self.rows[r];
                let e = row.excess(&self.u);
                if !e.is_finite() {
                    return self.hand_over();
                }
                let z = if row.is_zero() {
                    0.0
                } else {
                    (self.z[r] + RHO * e).max(0.0)
                };
                self.z[r] = z;
                kkt &= if z > 0.0 {
                    e.abs() <= EQUALITY_TOL
                } else {
                    e <= KKT_TOL
                };
                if z > 0.0 {
                    add(&mut self.rd[row.i], row.a_i, z);
                    if let Some(j) = row.j {
                        add(&mut self.rd[j], row.a_j, z);
                    }
                }
            }
            let stationary = self
                .rd
                .iter()
                .all(|d| d[0].abs().max(d[1].abs()) <= STATIONARITY_TOL);
            if kkt && stationary {
                self.lambda.copy_from_slice(&self.z);
                return true;
            }
        }
        self.hand_over()
    }

    /// The active-set method takes over from the rows with `lambda > 1e3 s`.
    fn hand_over(&mut self) -> bool {
        for (l, &s) in self.lambda.iter_mut().zip(&self.s) {
            if *l <= ACTIVE_RATIOS[0] * s {
                *l = 0.0;
            }
        }
        false
    }
}

/// Whether every element of `a` is in `b` (both sorted, no repeats).
fn is_sorted_subset<T: Ord>(a: &[T], b: &[T]) -> bool {
    let mut rest = b.iter();
    a.iter().all(|x| rest.by_ref().any(|y| y == x))
}

fn add(u: &mut [f64; 2], a: [f64; 2], s: f64) {
    u[0] += s * a[0];
    u[1] += s * a[1];
}

#[cfg(test)]
mod tests;
