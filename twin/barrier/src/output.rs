//! What one filter call returns: safe commands, per-robot flags, status, stats.

/// A wall of the [`Boundary`](crate::Boundary).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Wall {
    /// `x <= x_max`.
    XMax,
    /// `x >= x_min`.
    XMin,
    /// `y <= y_max`.
    YMax,
    /// `y >= y_min`.
    YMin,
}

/// Which barrier a row certifies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ConstraintKind {
    /// Robots `i < j` keep `D` apart.
    Pair {
        /// Lower robot index.
        i: usize,
        /// Higher robot index.
        j: usize,
    },
    /// `robot` keeps `D/2` from `wall`.
    Boundary {
        /// Robot index.
        robot: usize,
        /// Which wall.
        wall: Wall,
    },
    /// `robot` keeps its clearance from static obstacle `obstacle`.
    Obstacle {
        /// Robot index.
        robot: usize,
        /// Index into [`BarrierConfig::obstacles`](crate::BarrierConfig::obstacles).
        obstacle: usize,
    },
    /// `robot`'s speed bound.
    Speed {
        /// Robot index.
        robot: usize,
    },
    /// `robot`'s wheel limits ([`DriveLimits`](crate::DriveLimits)).
    Drive {
        /// Robot index.
        robot: usize,
    },
}

/// Why a robot was commanded to zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeReason {
    /// Its state had a NaN or infinity: it is left out of every row.
    NonFiniteState,
    /// The user's command was not finite: it stays put, the others avoid it.
    NonFiniteCommand,
    /// Its cluster's QP (or its own, decentralized) has no solution. Only
    /// possible when a pair, wall or obstacle is already violated.
    Infeasible,
    /// The solver failed on its cluster.
    SolverFailed(SolveFailure),
}

/// How a QP solve failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolveFailure {
    /// Iteration limit.
    MaxIterations,
    /// Time limit.
    MaxTime,
    /// Numerical trouble in the solver.
    NumericalError,
    /// The solver stopped making progress.
    InsufficientProgress,
    /// The solver rejected the problem data.
    Setup,
    /// The returned point violates a row or is not finite.
    InvalidSolution,
}

/// Overall outcome of one call: the most severe thing that happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FilterStatus {
    /// Every robot got a certified command.
    #[default]
    Solved,
    /// Some QP was infeasible because barriers were already violated, and
    /// was solved with those rows relaxed to "do not get closer"
    /// ([`relax_infeasible`](crate::BarrierConfigBuilder::relax_infeasible)).
    Relaxed,
    /// Some states or commands were not finite; those robots braked.
    NonFiniteInput,
    /// Some QP was infeasible; its robots braked.
    Infeasible,
    /// The solver failed on some QP; its robots braked.
    SolverFailed(SolveFailure),
}

impl FilterStatus {
    fn severity(self) -> u8 {
        match self {
            Self::Solved => 0,
            Self::Relaxed => 1,
            Self::NonFiniteInput => 2,
            Self::Infeasible => 3,
            Self::SolverFailed(_) => 4,
        }
    }
    /// Keep the more severe of `self` and `other`.
    pub(crate) fn worst(self, other: Self) -> Self {
        if other.severity() > self.severity() {
            other
        } else {
            self
        }
    }
    /// Snake-case name, as in the `twin barrier` JSON output.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Solved => "solved",
            Self::Relaxed => "relaxed",
            Self::NonFiniteInput => "non_finite_input",
            Self::Infeasible => "infeasible",
            Self::SolverFailed(_) => "solver_failed",
        }
    }
}

impl BrakeReason {
    /// Snake-case name, as in the `twin barrier` JSON output.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::NonFiniteState => "non_finite_state",
            Self::NonFiniteCommand => "non_finite_command",
            Self::Infeasible => "infeasible",
            Self::SolverFailed(_) => "solver_failed",
        }
    }
}

/// Seconds spent in each stage of one call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// Input checks and the single-integrator view (projection points).
    pub prepare_s: f64,
    /// Neighbour queries, rows and pruning.
    pub rows_s: f64,
    /// Clustering (centralized).
    pub clusters_s: f64,
    /// Nominal checks and QP solves.
    pub solve_s: f64,
    /// The whole call.
    pub total_s: f64,
}

/// Seconds the interior-point solves of one call spent per part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InteriorPointTimings {
    /// The row loops: residuals, weights, right sides, step lengths.
    pub rows_s: f64,
    /// Assembly and numeric factorisation of the normal matrix.
    pub factor_s: f64,
    /// Triangular solves.
    pub solve_s: f64,
    /// Symbolic analysis of the normal matrix's pattern.
    pub analyse_s: f64,
}

impl InteriorPointTimings {
    /// Add `other`'s times to these.
    pub fn add(&mut self, other: &Self) {
        self.rows_s += other.rows_s;
        self.factor_s += other.factor_s;
        self.solve_s += other.solve_s;
        self.analyse_s += other.analyse_s;
    }
}

/// Sizes and counts of one call.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilterStats {
    /// Barrier rows (pair, boundary, obstacle) the dense QP would have.
    pub rows_unpruned: usize,
    /// Barrier rows kept after pruning (decentralized: share rows, all robots).
    pub rows_kept: usize,
    /// Independent clusters (decentralized: robots with a problem of their own).
    pub clusters: usize,
    /// Clusters whose nominal command violated a row and were solved.
    pub clusters_solved: usize,
    /// Calls into clarabel.
    pub clarabel_solves: usize,
    /// Exact planar (2-variable) solves.
    pub planar_solves: usize,
    /// Clusters solved exactly by the dual active-set method.
    pub active_set_solves: usize,
    /// Pivots (linear solves) those took, all together.
    pub active_set_pivots: usize,
    /// Sparse factorisations those took, all together.
    pub active_set_factorizations: usize,
    /// Rows that joined or left the active set between the warm start
    /// (last call's multipliers) and the answer, all together: the fewest
    /// pivots a one-row-per-pivot method could have taken.
    pub active_set_changes: usize,
    /// Clusters the active-set method gave up on (degenerate, inconsistent
    /// or infeasible), solved by clarabel instead.
    pub active_set_fallbacks: usize,
    /// Clusters solved exactly by the interior-point method (its crossover
    /// settled).
    pub interior_point_solves: usize,
    /// Interior-point iterations, all together (one factorisation and two
    /// solves each).
    pub interior_point_iterations: usize,
    /// Factorisations of the normal matrix those solves took, crossover
    /// included.
    pub interior_point_factorizations: usize,
    /// Interior-point solves whose crossover did not settle, finished by
    /// the active-set method from their multipliers.
    pub interior_point_finishes: usize,
    /// Interior-point solves that did not converge (infeasible clusters, in
    /// practice), solved by the active-set method from the last call's
    /// multipliers.
    pub interior_point_failures: usize,
    /// Where the interior-point solves spent their time.
    pub interior_point_timings: InteriorPointTimings,
    /// Robots commanded to zero.
    pub braked_robots: usize,
    /// Infeasible QPs (clusters, or robots in decentralized mode), after
    /// any relaxation.
    pub infeasible_problems: usize,
    /// QPs solved only with their violated rows relaxed.
    pub relaxed_problems: usize,
    /// Failed solves (after the decentralized fallback to clarabel).
    pub failed_solves: usize,
    /// Pairs already closer than the safety distance.
    pub pairs_inside_safety_distance: usize,
    /// Robots already closer than their margin to a wall or an obstacle
    /// (one count per wall or obstacle).
    pub margins_violated: usize,
    /// Stage timers.
    pub timings: StageTimings,
}

/// Totals over every call of one [`SafetyFilter`](crate::SafetyFilter).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Filter calls.
    pub calls: u64,
    /// Robot-steps whose command was modified (braked included).
    pub modified_robot_steps: u64,
    /// Robot-steps commanded to zero.
    pub braked_robot_steps: u64,
    /// Robot-steps with a non-finite command.
    pub non_finite_commands: u64,
    /// Robot-steps with a non-finite state.
    pub non_finite_states: u64,
    /// Infeasible QPs (clusters or decentralized robots).
    pub infeasible_problems: u64,
    /// QPs solved only with their violated rows relaxed.
    pub relaxed_problems: u64,
    /// Failed solves.
    pub solver_failures: u64,
    /// Calls into clarabel.
    pub clarabel_solves: u64,
    /// Clusters solved exactly by the dual active-set method.
    pub active_set_solves: u64,
    /// Clusters the active-set method handed to clarabel.
    pub active_set_fallbacks: u64,
}

/// One robot's totals over every call of a [`SafetyFilter`](crate::SafetyFilter)
/// (robot = index in the inputs), for the twin's end-of-run report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RobotTally {
    /// Calls that included this robot.
    pub steps: u64,
    /// Steps its command was modified (braked included).
    pub modified_steps: u64,
    /// Steps it was braked.
    pub braked_steps: u64,
    /// Sum of `deviation_mps` over all steps.
    pub deviation_sum_mps: f64,
    /// Largest `deviation_mps`.
    pub deviation_max_mps: f64,
}

impl RobotTally {
    /// Mean `|u* - u_hat|` over all steps (m/s), 0 before the first.
    #[must_use]
    pub fn mean_deviation_mps(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.deviation_sum_mps / self.steps as f64
        }
    }
}

/// One row that holds with equality at the safe command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveConstraint {
    /// Which barrier.
    pub kind: ConstraintKind,
    /// Its multiplier-free slack `b - a^T u*` (m/s), within tolerance of 0.
    pub slack_mps: f64,
}

/// Result of one [`SafetyFilter::filter`](crate::SafetyFilter::filter) call.
/// All vectors have one entry per robot, in input order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FilterOutput {
    /// Safe commands, in the input's shape and units: `[ux_mps, uy_mps]` or
    /// `[v_mps, omega_radps]`. Bit-identical to the input when not `modified`.
    pub commands: Vec<[f64; 2]>,
    /// The command was changed (braked robots included).
    pub modified: Vec<bool>,
    /// `|u* - u_hat|` of the single-integrator velocity the QP works on (the
    /// projection point's for unicycles, `= sqrt(dv^2 + d^2 domega^2)`), m/s.
    /// 0 for robots whose state or command was not finite.
    pub deviation_mps: Vec<f64>,
    /// Why the robot was commanded to zero, if it was.
    pub braked: Vec<Option<BrakeReason>>,
    /// The most severe outcome of the call.
    pub status: FilterStatus,
    /// Rows active at the solution, sorted by kind (for the recording).
    pub active: Vec<ActiveConstraint>,
    /// Sizes, counts and timers.
    pub stats: FilterStats,
}
