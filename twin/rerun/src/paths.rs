//! The entity paths of a twin recording (documented in
//! `docs/recording.md`). Positions are in the arena frame (m); the 2D view
//! is `arena`, the time series are under `metrics`.

/// The arena rectangle (static `LineStrips2D`; thick when walled).
pub const BOUNDARY: &str = "arena/boundary";
/// Obstacles: segments, polygon outlines, post outlines (static `LineStrips2D`).
pub const OBSTACLES: &str = "arena/obstacles";
/// Wireless chargers (static `Points2D`).
pub const CHARGERS: &str = "arena/chargers";
/// Robots at `t_k`: discs of the robot's diameter, colour per robot,
/// label = id (`Points2D`; colours, radii and labels static).
pub const ROBOTS: &str = "arena/robots";
/// Headings: from each centre, one radius long (`Arrows2D`).
pub const HEADINGS: &str = "arena/robots/heading";
/// What the camera reported (`Points2D`, small).
pub const OBSERVED: &str = "arena/robots/observed";
/// Circles of radius `d_s / 2` around each centre (`Ellipses2D`): two
/// circles overlap when two robots are closer than the safety distance.
pub const SAFETY: &str = "arena/robots/safety_distance";
/// The projection-point velocity of the nominal command `u_hat`, drawn
/// from the projection point, 1 m per m/s (`Arrows2D`).
pub const NOMINAL: &str = "arena/commands/nominal";
/// The same for the safe command `u*` (`Arrows2D`).
pub const SAFE: &str = "arena/commands/safe";
/// Contact points of the step (`Points2D`; empty without contacts).
pub const CONTACTS: &str = "arena/contacts";
/// Contact impulses: normal times impulse, [`crate::style::IMPULSE_SCALE_M_PER_NS`]
/// metres per N s (`Arrows2D`).
pub const IMPULSES: &str = "arena/contacts/impulses";
/// Active barrier constraints between robot pairs (`LineStrips2D`).
pub const ACTIVE: &str = "arena/barrier/active";
/// Trajectories: `arena/trajectories/<n>` holds the `n`-th half second of
/// every robot's true path (`LineStrips2D`, logged once at its end).
pub const TRAJECTORIES: &str = "arena/trajectories";

/// `D_i` per robot (J; `Scalars`, one series per robot named `robot <id>`).
pub const DAMAGE: &str = "metrics/damage_j";
/// `s_i` per robot (`Scalars`, series `robot <id>`).
pub const SAFETY_SCORE: &str = "metrics/safety_score";
/// `|u* - u_hat|` per robot (m/s; series `robot <id>`).
pub const DEVIATION: &str = "metrics/barrier/deviation_mps";
/// How many robots' commands the filter changed.
pub const MODIFIED: &str = "metrics/barrier/modified_robots";
/// Active barrier constraints.
pub const ACTIVE_COUNT: &str = "metrics/barrier/active_constraints";
/// `D` (J).
pub const TOTAL_DAMAGE: &str = "metrics/experiment/damage_j";
/// `S`.
pub const EXPERIMENT_SCORE: &str = "metrics/experiment/safety_score";
/// Smallest centre distance of two robots (m).
pub const MIN_DISTANCE: &str = "metrics/min_pair_distance_m";
/// Contact pairs in the step.
pub const CONTACT_COUNT: &str = "metrics/contacts/pairs";
/// Wall-clock seconds per stage (series `sense`, `control`, ...).
pub const STAGE_TIMES: &str = "metrics/stage_time_s";

/// State of charge per robot (`Scalars`, series `robot <id>`; only in runs
/// with batteries, once per simulated second and at power events).
pub const BATTERY_SOC: &str = "metrics/battery/soc";
/// Terminal voltage per robot (V; series `robot <id>`).
pub const BATTERY_VOLTAGE: &str = "metrics/battery/voltage_v";
/// The robots' power statuses ("charging", "charged", "charging failed",
/// "battery warning", "cut off", "revived") as they report them (`TextLog`).
pub const POWER_EVENTS: &str = "events/power";

/// Check violations as they start and end, and the end-of-run verdict
/// (`TextLog`).
pub const CHECKS: &str = "events/checks";
/// The scene file (static `TextDocument`).
pub const SCENE: &str = "scene";

/// Every fixed path (the trajectories' children are numbered).
pub const ALL: [&str; 29] = [
    BOUNDARY,
    OBSTACLES,
    CHARGERS,
    ROBOTS,
    HEADINGS,
    OBSERVED,
    SAFETY,
    NOMINAL,
    SAFE,
    CONTACTS,
    IMPULSES,
    ACTIVE,
    TRAJECTORIES,
    DAMAGE,
    SAFETY_SCORE,
    DEVIATION,
    MODIFIED,
    ACTIVE_COUNT,
    TOTAL_DAMAGE,
    EXPERIMENT_SCORE,
    MIN_DISTANCE,
    CONTACT_COUNT,
    STAGE_TIMES,
    BATTERY_SOC,
    BATTERY_VOLTAGE,
    POWER_EVENTS,
    CHECKS,
    SCENE,
    "metrics",
];

/// The step sequence timeline (`k`).
pub const STEP_TIMELINE: &str = "step";
/// The simulated-time timeline (`t_k`, a duration).
pub const TIME_TIMELINE: &str = "sim_time";
