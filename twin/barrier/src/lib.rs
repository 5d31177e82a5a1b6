//! Safety barrier certificates for swarms: a minimally invasive filter
//! between the user's controller and the robots (Pickem et al., ICRA 2017,
//! and the Robotarium's `rps` simulator), solved with clarabel.
//!
//! # The problem
//! Robot `i` is certified through a point `p_i`: its position (single
//! integrators, `p_i' = u_i`) or the point `d` ahead of its axle (unicycles,
//! `p_i = x_i + d (cos th_i, sin th_i)`, `v = c^T u`, `omega = n^T u / d` with
//! `c` the heading and `n` its left normal). Given nominal velocities
//! `u_hat_i`, the filter returns
//!
//! ```text
//! u* = argmin_u  sum_i |u_i - u_hat_i|^2   subject to
//!   pairs:      -2 e_ij^T u_i + 2 e_ij^T u_j <= gamma phi(h_ij),
//!               e_ij = p_i - p_j,  h_ij = |e_ij|^2 - D^2
//!   walls:      u_ix <= gamma psi(x_max - D/2 - p_ix)    (and the other three)
//!   obstacles:  -2 (p_i - c)^T u_i <= gamma phi(|p_i - c|^2 - r^2),
//!               c the obstacle's closest point, r = radius + clearance
//!   speed:      u_i in S
//! ```
//!
//! | profile | `phi(h)` | `psi(m)`  | `S`                                                  | obstacle clearance |
//! |---------|----------|-----------|------------------------------------------------------|--------------------|
//! | `Paper` | `h`      | `m`       | box `|u|_inf <= alpha`                               | `D/2` (like walls) |
//! | `Rps`   | `h^3`    | `0.4 m^3` | octagon: faces `n_k^T u <= alpha cos(pi/8)`, `n_k` at `k pi/4` | `D` (like robots, V2) |
//!
//! `D = D_s` for single integrators and `D = D_s + 2d` between projection
//! points for unicycles, so that axles stay `D_s` apart whatever the
//! headings. Optional [`DriveLimits`] add `+-v +- (l/2) omega <= w`, linear in
//! `u` for a fixed heading.
//!
//! # Exact pruning
//! Every `u_i` in `S` has `|u_i| <= s_max` (`sqrt(2) alpha` for the box,
//! `alpha` for the octagon, whose vertices lie on the circle of radius
//! `alpha`). Hence the left side of a pair row is at most
//! `2 |e| (|u_i| + |u_j|) <= 4 |e| s_max`, and a pair row with
//! `gamma phi(|e|^2 - D^2) > 4 |e| s_max` is implied by the speed rows:
//! dropping it leaves the feasible set, and so the answer, unchanged. With
//! `f(r) = gamma phi(r^2 - D^2) - 4 s_max r`:
//! - paper: `f(r) > 0` iff `r > r* = 2 s_max / gamma + sqrt((2 s_max / gamma)^2 + D^2)`;
//! - rps: `f(D) < 0` and `f'' = 6 gamma (r^2 - D^2)^2 + 24 gamma r^2 (r^2 - D^2) > 0`
//!   on `[D, inf)`, so `f` has one root `r*` there (found by bisection once).
//!
//! Pairs farther apart than `r*` are never even looked at: a uniform grid
//! with cells of side `r*` yields the candidates (no all-pairs loop). Each
//! candidate row (and each wall and obstacle row) is then dropped if
//! `b > sigma_S(a_i) + sigma_S(a_j)`, with `sigma_S` the support function of
//! `S`, the tightest test the speed rows allow. At the defaults `r*` is
//! 0.113 m (paper) and 0.415 m (rps, single integrators).
//!
//! # Solving
//! The objective is a sum over robots and each kept row couples at most
//! two, so the QP splits into independent clusters (union-find over kept
//! pair rows). A cluster whose nominal command satisfies all its rows keeps
//! it bit for bit and no solver runs. Each violated cluster is solved
//! exactly by a dual active-set method (`active_set`: Lawson-Hanson on the
//! dual NNLS, the Hessian being the identity), warm-started from the last
//! call's multipliers; infeasibility is proved by a Farkas certificate.
//! Large clusters (a jam of 40 robots or more, where the active set
//! changes by tens of rows a step and the method pays one pivot per row)
//! go first to a sparse primal-dual interior-point method (`interior`:
//! Mehrotra's predictor-corrector on the normal equations
//! `(I + A^T W A) du = r` in 2 x 2 blocks, over a working set of rows,
//! finished exactly on the active set it identifies); where its finish
//! does not settle the active-set method completes it from its
//! multipliers, and where it does not converge (infeasible clusters) the
//! active-set method runs as before ([`BarrierConfigBuilder::interior_point`]).
//! Where it gives up (a doubtful pivot, a step cap), and everywhere with
//! [`BarrierConfigBuilder::active_set`]`(false)`, clarabel solves the
//! clusters over a lazy working set of rows (see `working_set`), stacked
//! into one block-diagonal problem, and the interior-point answer is
//! polished to the exact optimum (`polish`). One-robot clusters are 2-variable
//! projections, solved exactly by `planar` (checked against clarabel in the
//! tests; [`BarrierConfigBuilder::planar_singletons`] turns this off).
//!
//! # Decentralized mode
//! Robot `i` solves its own 2-variable QP over the neighbours the grid finds
//! within the neighbour radius, taking half of each pair row:
//! `-2 e_ij^T u_i <= gamma phi(h_ij) / 2`, while `j` enforces
//! `2 e_ij^T u_j <= gamma phi(h_ij) / 2`; the two add up to the pair row, so
//! every pair row of the centralized QP holds and the same safety argument
//! applies. A braked robot (`u = 0`) meets its half whenever
//! `phi(h) >= 0`; when `h < 0` the other's half still gives `h' > 0`.
//! With the default radius `r*` no row that can be active is missed.
//!
//! # Safety over an Euler step
//! Single integrators, `p <- p + dt u`: `h(k+1) = h(k) + dt h'(k) + dt^2 |u_i - u_j|^2`.
//! Paper: `h' >= -gamma h` gives `h(k+1) >= (1 - gamma dt) h(k) >= 0` when
//! `gamma dt <= 1` (the default 10 1/s at 30 Hz); walls likewise. Rps:
//! `h(k+1) >= h(k) (1 - gamma dt h(k)^2) >= 0` while `h(k) <= (gamma dt)^(-1/2)`
//! (0.55 m^2 at the defaults), and a pair farther apart cannot close the
//! gap in one step at `2 s_max dt`. Unicycles: the projection point moves by
//! `dt u` only to first order; the error is at most about `dt^2 |u|^2 / (2 d)`
//! per step (0.4 mm at the rps defaults), which the tests bound.
//!
//! # Failures are safe
//! When every barrier holds (`h >= 0`), `u = 0` satisfies every row, so a QP
//! can only be infeasible if a pair, wall or obstacle is already violated
//! (robots placed inside `D_s`, or pushed there). Then the rows ask for
//! separation at rate `-gamma phi(h) > 0`; if the speed bound cannot give it
//! (e.g. coincident robots), the cluster's robots brake to zero, which keeps
//! every `h` where it is. Solver failures and non-finite commands or states
//! brake the robots concerned; everything is counted ([`Counters`]) and
//! reported ([`FilterOutput`]). Outputs are always finite and within `S`.
//!
//! # Usage
//! ```
//! use twin_barrier::{BarrierConfig, Boundary, Profile, SafetyFilter};
//!
//! let config = BarrierConfig::builder(Profile::Rps)
//!     .unicycle()
//!     .boundary(Boundary::from_array([-1.6, 1.6, -1.0, 1.0]))
//!     .build()?;
//! let mut filter = SafetyFilter::new(config);
//! let poses = [[-0.2, 0.0, 0.0], [0.2, 0.0, std::f64::consts::PI]];
//! let commands = [[0.2, 0.0], [0.2, 0.0]]; // [v, omega]: head-on
//! let out = filter.filter(&poses, &commands)?;
//! assert!(out.modified.iter().all(|&m| m) && out.commands[0][0] < 0.2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Layout
//! - [`config`]: [`BarrierConfig`], profiles, dynamics, walls, obstacles;
//!   `builder`: [`BarrierConfigBuilder`], defaults per profile, [`ConfigError`].
//! - [`filter`]: [`SafetyFilter`], the stages prepare -> rows -> clusters ->
//!   solve -> finish, and its reusable buffers.
//! - [`output`]: [`FilterOutput`], statuses, brake reasons, counters.
//! - [`json`]: the `twin barrier` request/response format ([`run_json`]).
//! - `rows`: the rows, the speed sets and the pruning radius.
//! - `grid`: the uniform grid for neighbour queries.
//! - `cluster`: union-find clusters.
//! - `centralized`, `working_set`: centralized rows, clusters and solves.
//! - `decentralized`: the per-robot QPs.
//! - `active_set`: the dual active-set solver; `ldl`: its sparse LDL^T
//!   and the orderings (nested dissection, minimum degree).
//! - `interior`: the interior-point solver for large clusters, its normal
//!   matrix and 2 x 2 block LDL^T.
//! - `qp`: clarabel assembly and solve; `polish`: exact polishing.
//! - [`bench`]: the bench scenes (the crossing crowd) and the twin's robot.
//! - `planar`: the exact 2-variable projection.

mod active_set;
pub mod bench;
mod builder;
mod centralized;
mod cluster;
pub mod config;
mod decentralized;
pub mod filter;
mod grid;
mod interior;
pub mod json;
mod ldl;
mod motion;
pub mod output;
mod planar;
mod polish;
mod qp;
mod rows;
mod working_set;

pub use config::{
    BarrierConfig, BarrierConfigBuilder, Boundary, ConfigError, DriveLimits, Dynamics, Mode,
    Obstacle, Profile,
};
pub use filter::{ACTIVE_TOL_MPS, InputError, MODIFIED_TOL_MPS, SafetyFilter};
pub use json::{JsonError, run_json};
pub use output::{
    ActiveConstraint, BrakeReason, ConstraintKind, Counters, FilterOutput, FilterStats,
    FilterStatus, InteriorPointTimings, RobotTally, SolveFailure, StageTimings, Wall,
};
