use super::*;
use crate::qp::{ClarabelQp, QpOutcome};
use crate::{BarrierConfig, DriveLimits, Profile};
use rand::{RngExt, SeedableRng};

fn unit(rng: &mut rand_chacha::ChaCha8Rng) -> [f64; 2] {
    let (s, c) = rng.random_range(-3.2..3.2f64).sin_cos();
    [c, s]
}

/// Random clusters with degenerate rows against clarabel (polished).
#[test]
fn agrees_with_clarabel_on_random_clusters() {
    let cfg = BarrierConfig::builder(Profile::Rps)
        .unicycle()
        .drive_limits(DriveLimits::RPS_V2)
        .build()
        .unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut qp, mut mine) = (ClarabelQp::default(), ActiveSetQp::default());
    let (mut out, mut theirs) = (Vec::new(), Vec::new());
    let mut tally = [0usize; 4];
    for case in 0..400 {
        let n = rng.random_range(1..10);
        let u_hat: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)])
            .collect();
        let mut rows = Vec::new();
        for _ in 0..rng.random_range(0..3 * n) {
            let i = rng.random_range(0..n);
            let a = unit(&mut rng);
            let b = rng.random_range(-0.1..0.2);
            if n > 1 && rng.random_bool(0.7) {
                let mut j = rng.random_range(0..n - 1);
                if j >= i {
                    j += 1;
                }
                rows.push(Row {
                    kind: ConstraintKind::Pair { i, j },
                    i,
                    a_i: a,
                    j: Some(j),
                    a_j: [-a[0], -a[1]],
                    b,
                });
            } else {
                rows.push(Row {
                    kind: ConstraintKind::Speed { robot: i },
                    i,
                    a_i: a,
                    j: None,
                    a_j: [0.0; 2],
                    b,
                });
            }
        }
        // Degenerate rows: duplicates, and rows active at the nominal.
        if !rows.is_empty() && case % 3 == 0 {
            let r = rows[rng.random_range(0..rows.len())];
            rows.push(r);
        }
        if !rows.is_empty() && case % 4 == 0 {
            let k = rng.random_range(0..rows.len());
            rows[k].b += rows[k].excess(&u_hat);
        }
        let limits: Vec<LimitRows> = (0..n)
            .map(|_| LimitRows::new(&cfg, rng.random_range(-3.0..3.0)))
            .collect();
        let warm: Vec<f64> = (0..rows.len() + 12 * n)
            .map(|_| {
                if rng.random_bool(0.2) {
                    rng.random_range(0.0..0.1)
                } else {
                    0.0
                }
            })
            .collect();
        let rank: Vec<usize> = if case % 2 == 0 {
            (0..n).rev().collect()
        } else {
            Vec::new()
        };
        let a = mine.solve(&u_hat, &rows, &limits, &warm, &rank, 0.2, &mut out);
        let b = qp.solve(&u_hat, &rows, &limits, &mut theirs);
        match (a, b) {
            (Outcome::Solved { .. }, QpOutcome::Solved) => {
                let gap = out
                    .iter()
                    .zip(&theirs)
                    .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .fold(0.0, f64::max);
                assert!(gap < 1e-6, "case {case}: {gap:e}");
                tally[0] += 1;
            }
            (Outcome::Infeasible, QpOutcome::Infeasible) => tally[1] += 1,
            (Outcome::GaveUp(_), _) => tally[2] += 1,
            other => panic!("case {case}: {other:?}"),
        }
    }
    eprintln!(
        "solved {} infeasible {} gave up {}",
        tally[0], tally[1], tally[2]
    );
    assert!(tally[2] * 20 <= 400, "{tally:?}");
}

/// A crowded instance: `n` robots on a jittered grid a little tighter or
/// looser than `D` (so most pairs interact and some start inside `D`),
/// every pair and wall row kept (no pruning), plus degenerate rows.
#[derive(Clone, Debug)]
pub(crate) struct Crowd {
    pub profile: Profile,
    pub u_hat: Vec<[f64; 2]>,
    pub rows: Vec<Row>,
    pub headings_rad: Vec<f64>,
    pub warm: Vec<f64>,
}

/// Which degenerate rows to add to a crowd.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Degenerate {
    /// Copies of random rows.
    pub duplicates: usize,
    /// Positive multiples of random rows (the same half-plane).
    pub parallel: usize,
    /// Zero rows `0 <= b`, `b >= 0` (always hold).
    pub zero: usize,
    /// A zero row `0 <= b < 0` (holds for no `u`).
    pub zero_infeasible: bool,
    /// Two robots at the same point (a zero pair row with `b < 0`).
    pub coincident: bool,
}

pub(crate) fn crowd_config(profile: Profile) -> BarrierConfig {
    BarrierConfig::builder(profile)
        .unicycle()
        .drive_limits(DriveLimits::RPS_V2)
        .boundary(crate::Boundary::from_array([-0.6, 0.6, -0.6, 0.6]))
        .build()
        .unwrap()
}

pub(crate) fn crowd(
    cfg: &BarrierConfig,
    seed: u64,
    n: usize,
    spacing: f64,
    deg: Degenerate,
) -> Crowd {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let d = cfg.si_safety_distance_m;
    let cols = (n as f64).sqrt().ceil() as usize;
    let mut points: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let (c, r) = ((k % cols) as f64, (k / cols) as f64);
            [
                spacing * d * (c - 0.5 * cols as f64) + rng.random_range(-0.2..0.2) * d,
                spacing * d * (r - 0.5 * cols as f64) + rng.random_range(-0.2..0.2) * d,
            ]
        })
        .collect();
    if deg.coincident && n > 1 {
        points[1] = points[0];
    }
    let mut rows = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            rows.push(crate::rows::pair_row(cfg, i, j, &points).0);
        }
        crate::rows::wall_rows(cfg, i, points[i], &mut rows);
    }
    let pick =
        |rng: &mut rand_chacha::ChaCha8Rng, rows: &[Row]| rows[rng.random_range(0..rows.len())];
    for _ in 0..deg.duplicates {
        let r = pick(&mut rng, &rows);
        rows.insert(rng.random_range(0..=rows.len()), r);
    }
    for _ in 0..deg.parallel {
        let r = pick(&mut rng, &rows);
        let s = rng.random_range(0.1..10.0);
        rows.push(Row {
            a_i: [s * r.a_i[0], s * r.a_i[1]],
            a_j: [s * r.a_j[0], s * r.a_j[1]],
            b: s * r.b,
            ..r
        });
    }
    for z in 0..deg.zero + usize::from(deg.zero_infeasible) {
        let r = pick(&mut rng, &rows);
        let b = if z < deg.zero {
            rng.random_range(0.0..0.1)
        } else {
            -rng.random_range(0.01..0.1)
        };
        rows.push(Row {
            a_i: [0.0; 2],
            a_j: [0.0; 2],
            b,
            ..r
        });
    }
    let u_hat = (0..n)
        .map(|_| [rng.random_range(-0.25..0.25), rng.random_range(-0.25..0.25)])
        .collect();
    let headings_rad = (0..n).map(|_| rng.random_range(-3.2..3.2)).collect();
    let warm = (0..rows.len() + 12 * n)
        .map(|_| {
            if rng.random_bool(0.3) {
                rng.random_range(0.0..0.2)
            } else {
                0.0
            }
        })
        .collect();
    Crowd {
        profile: cfg.profile,
        u_hat,
        rows,
        headings_rad,
        warm,
    }
}

/// One crowded instance against clarabel; the tally counts
/// `[both solved, both infeasible, gave up, clarabel failed]`.
fn compare_on_crowd(
    (seed, paper, n, spacing): (u64, bool, usize, f64),
    deg: Degenerate,
    warm_start: bool,
    tally: &std::cell::RefCell<[usize; 4]>,
) -> Result<(), proptest::test_runner::TestCaseError> {
    let profile = if paper { Profile::Paper } else { Profile::Rps };
    let cfg = crowd_config(profile);
    let c = crowd(&cfg, seed, n, spacing, deg);
    let limits: Vec<LimitRows> = c
        .headings_rad
        .iter()
        .map(|&t| LimitRows::new(&cfg, t))
        .collect();
    let warm: &[f64] = if warm_start { &c.warm } else { &[] };
    let (mut mine, mut qp) = (ActiveSetQp::default(), ClarabelQp::default());
    let (mut out, mut theirs) = (Vec::new(), Vec::new());
    let bound = cfg.speed_set.max_norm_mps();
    let a = mine.solve(&c.u_hat, &c.rows, &limits, warm, &[], bound, &mut out);
    let b = qp.solve(&c.u_hat, &c.rows, &limits, &mut theirs);
    let mut tally = tally.borrow_mut();
    match (a, b) {
        (Outcome::Solved { .. }, QpOutcome::Solved) => {
            let gap = out
                .iter()
                .zip(&theirs)
                .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(0.0, f64::max);
            proptest::prop_assert!(
                gap <= 1e-6,
                "{:?}: |u - u_clarabel| = {gap:e} m/s",
                c.profile
            );
            tally[0] += 1;
        }
        (Outcome::Infeasible, QpOutcome::Infeasible) => tally[1] += 1,
        // The filter hands these to clarabel: its answer is the answer.
        (Outcome::GaveUp(_), _) => tally[2] += 1,
        // Clarabel's own failures say nothing about the answer.
        (_, QpOutcome::Failed(_)) => tally[3] += 1,
        other => proptest::prop_assert!(false, "{other:?}"),
    }
    Ok(())
}

/// Property: on random crowded instances (2 to 12 robots on a jittered
/// grid at 0.7 to 1.6 `D`, every pair and wall row, both profiles, drive
/// limits, random warm starts), with degenerate rows (duplicates, positive
/// multiples, zero rows, a zero row `0 <= b < 0`, coincident robots), the
/// active-set answer is clarabel's (polished) within 1e-6 m/s, and where
/// clarabel finds no `u` the active set proves it too (a Farkas
/// certificate or the zero row); it never calls a feasible problem
/// infeasible nor an infeasible one solved. It may give up (the filter then
/// uses clarabel): at most 5 % of the cases, and both outcomes must occur
/// often enough for the property to mean something.
#[test]
fn crowded_instances_agree_with_clarabel() {
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRunner};
    const CASES: u32 = 1000;
    let tally = std::cell::RefCell::new([0usize; 4]);
    let strategy = (
        (any::<u64>(), any::<bool>(), 2usize..13, 0.7f64..1.6),
        (
            0usize..4,
            0usize..3,
            0usize..3,
            proptest::bool::weighted(0.1),
            proptest::bool::weighted(0.15),
        ),
        any::<bool>(),
    );
    let mut runner = TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(
            &strategy,
            |(instance, (duplicates, parallel, zero, zero_infeasible, coincident), warm)| {
                let deg = Degenerate {
                    duplicates,
                    parallel,
                    zero,
                    zero_infeasible,
                    coincident,
                };
                compare_on_crowd(instance, deg, warm, &tally)
            },
        )
        .unwrap();
    let [solved, infeasible, gave_up, failed] = *tally.borrow();
    eprintln!(
        "crowds: both solved {solved}, both infeasible {infeasible}, gave up {gave_up}, clarabel failed {failed}"
    );
    assert!(gave_up * 20 <= CASES as usize, "{:?}", tally.borrow());
    assert!(
        solved >= CASES as usize / 4 && infeasible >= CASES as usize / 20,
        "{:?}",
        tally.borrow()
    );
}

/// `changes` counts the rows whose membership in `P` differs between the
/// warm start and the answer: from no warm start it is the size of the
/// answer's support; re-solved from its own multipliers, the answer is
/// found by the first solve with no change.
#[test]
fn changes_count_the_difference_from_the_warm_start() {
    let cfg = crowd_config(Profile::Rps);
    let deg = Degenerate {
        duplicates: 0,
        parallel: 0,
        zero: 0,
        zero_infeasible: false,
        coincident: false,
    };
    let mut checked = 0;
    for seed in 0..20 {
        let c = crowd(&cfg, seed, 9, 0.9, deg);
        let limits: Vec<LimitRows> = c
            .headings_rad
            .iter()
            .map(|&t| LimitRows::new(&cfg, t))
            .collect();
        let bound = cfg.speed_set.max_norm_mps();
        let mut qp = ActiveSetQp::default();
        let mut out = Vec::new();
        let Outcome::Solved { changes, .. } =
            qp.solve(&c.u_hat, &c.rows, &limits, &[], &[], bound, &mut out)
        else {
            continue;
        };
        let lambda = qp.lambda().to_vec();
        let support = lambda.iter().filter(|&&l| l > 0.0).count();
        assert!(support > 0, "seed {seed}: nothing active");
        assert_eq!(changes, support, "seed {seed}");
        let mut again = Vec::new();
        let outcome = qp.solve(&c.u_hat, &c.rows, &limits, &lambda, &[], bound, &mut again);
        assert!(
            matches!(
                outcome,
                Outcome::Solved {
                    solves: 1,
                    changes: 0,
                    ..
                }
            ),
            "seed {seed}: {outcome:?}"
        );
        let gap = out
            .iter()
            .zip(&again)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        assert!(gap < 1e-9, "seed {seed}: {gap:e}");
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} instances solved");
}
