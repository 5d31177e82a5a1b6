use super::*;
use crate::active_set::tests::{Degenerate, crowd, crowd_config};
use crate::qp::{ClarabelQp, QpOutcome};
use crate::{BarrierConfig, Profile};

fn pair(i: usize, j: usize, a_i: [f64; 2], b: f64) -> Row {
    Row {
        kind: ConstraintKind::Pair { i, j },
        i,
        a_i,
        j: Some(j),
        a_j: [-a_i[0], -a_i[1]],
        b,
    }
}

fn paper(speed_mps: f64) -> BarrierConfig {
    BarrierConfig::builder(Profile::Paper)
        .speed_limit_mps(speed_mps)
        .build()
        .unwrap()
}

fn gap(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

#[test]
fn head_on_pair_is_split_evenly() {
    // u_0x - u_1x <= 0.1 with u_hat = (0.1, 0), (-0.1, 0): the projection
    // moves each by 0.05 along x, lambda = 0.05.
    let cfg = paper(1.0);
    let lim = [LimitRows::new(&cfg, 0.0); 2];
    let mut qp = InteriorPointQp::default();
    let mut out = Vec::new();
    let rows = [pair(0, 1, [1.0, 0.0], 0.1)];
    let outcome = qp.solve(
        &[[0.1, 0.0], [-0.1, 0.0]],
        &rows,
        &lim,
        &[],
        &[],
        &[],
        &mut out,
    );
    assert!(matches!(outcome, Outcome::Solved { .. }), "{outcome:?}");
    assert!(gap(&out, &[[0.05, 0.0], [-0.05, 0.0]]) < 1e-14, "{out:?}");
    // The multipliers carry the penalty's rounding, rho ulp(b).
    assert!(
        (qp.multipliers()[0] - 0.05).abs() < 1e-9,
        "{:?}",
        qp.multipliers()
    );
    // The eight box rows are inactive.
    assert!(qp.multipliers()[1..].iter().all(|&l| l == 0.0));
}

#[test]
fn a_box_corner_and_a_duplicate_row() {
    // One robot, u_hat = (2, 3), box |u|_inf <= 1, and u_x <= 0.5 twice:
    // the answer is (0.5, 1), the two copies share lambda = 1.5.
    let cfg = paper(1.0);
    let lim = [LimitRows::new(&cfg, 0.0)];
    let wall = Row {
        kind: ConstraintKind::Speed { robot: 0 },
        i: 0,
        a_i: [1.0, 0.0],
        j: None,
        a_j: [0.0; 2],
        b: 0.5,
    };
    let mut qp = InteriorPointQp::default();
    let mut out = Vec::new();
    let outcome = qp.solve(&[[2.0, 3.0]], &[wall, wall], &lim, &[], &[], &[], &mut out);
    assert!(matches!(outcome, Outcome::Solved { .. }), "{outcome:?}");
    assert!(gap(&out, &[[0.5, 1.0]]) < 1e-13, "{out:?}");
    let l = qp.multipliers();
    assert!((l[0] + l[1] - 1.5).abs() < 1e-9, "{l:?}");
    // Box rows in LimitRows order: +x, -x, +y, -y; +y holds lambda 2.
    assert!((l[4] - 2.0).abs() < 1e-9, "{l:?}");
}

/// The crossover's equalities can be inconsistent: a row with a slack of
/// `1e-9` at the optimum keeps `lambda / s` far above `1e3` at the last
/// iterates, and it cannot hold with equality together with the row it
/// nearly repeats (the crossing crowd's jam, in one robot). The
/// least-squares residual shows which to drop; the answer is exact
/// (here the crossover's method of multipliers would also finish it).
#[test]
fn a_row_with_a_tiny_slack_leaves_the_crossover() {
    let cfg = paper(1.0);
    let lim = [LimitRows::new(&cfg, 0.0)];
    let wall = |b| Row {
        kind: ConstraintKind::Speed { robot: 0 },
        i: 0,
        a_i: [1.0, 0.0],
        j: None,
        a_j: [0.0; 2],
        b,
    };
    let mut qp = InteriorPointQp::default();
    let mut out = Vec::new();
    let rows = [wall(0.5), wall(0.5 + 1e-9)];
    let outcome = qp.solve(&[[2.0, 3.0]], &rows, &lim, &[], &[], &[], &mut out);
    assert!(matches!(outcome, Outcome::Solved { .. }), "{outcome:?}");
    assert!(gap(&out, &[[0.5, 1.0]]) < 1e-13, "{out:?}");
    let l = qp.multipliers();
    assert!((l[0] - 1.5).abs() < 1e-9 && l[1] == 0.0, "{l:?}");
}

#[test]
fn an_infeasible_pair_does_not_converge() {
    // u_0x - u_1x <= -3 but the box allows at most -2.
    let cfg = paper(1.0);
    let lim = [LimitRows::new(&cfg, 0.0); 2];
    let rows = [pair(0, 1, [1.0, 0.0], -3.0)];
    let outcome = InteriorPointQp::default().solve(
        &[[0.0; 2]; 2],
        &rows,
        &lim,
        &[],
        &[],
        &[],
        &mut Vec::new(),
    );
    assert!(matches!(outcome, Outcome::Failed(_)), "{outcome:?}");
}

/// One crowded instance against clarabel (polished: exact where it
/// settles); the tally counts `[both solved, clarabel infeasible and we
/// did not converge, unpolished, failed on a feasible one, clarabel failed]`.
fn compare_on_crowd(
    (seed, paper, n, spacing): (u64, bool, usize, f64),
    deg: Degenerate,
    warm_start: bool,
    tally: &std::cell::RefCell<[usize; 5]>,
) -> Result<(), proptest::test_runner::TestCaseError> {
    let profile = if paper { Profile::Paper } else { Profile::Rps };
    let cfg = if n <= 12 {
        crowd_config(profile)
    } else {
        // Room for the larger grids.
        BarrierConfig::builder(profile)
            .unicycle()
            .drive_limits(crate::DriveLimits::RPS_V2)
            .boundary(crate::Boundary::from_array([-2.0, 2.0, -2.0, 2.0]))
            .build()
            .unwrap()
    };
    let c = crowd(&cfg, seed, n, spacing, deg);
    let limits: Vec<LimitRows> = c
        .headings_rad
        .iter()
        .map(|&t| LimitRows::new(&cfg, t))
        .collect();
    let warm: &[f64] = if warm_start { &c.warm } else { &[] };
    let (mut mine, mut qp) = (InteriorPointQp::default(), ClarabelQp::default());
    let (mut out, mut theirs) = (Vec::new(), Vec::new());
    let a = mine.solve(&c.u_hat, &c.rows, &limits, &[], warm, &[], &mut out);
    let b = qp.solve(&c.u_hat, &c.rows, &limits, &mut theirs);
    let mut tally = tally.borrow_mut();
    match (a, b) {
        (Outcome::Solved { .. }, QpOutcome::Solved) => {
            let gap = gap(&out, &theirs);
            proptest::prop_assert!(
                gap <= 1e-6,
                "{:?}: |u - u_clarabel| = {gap:e} m/s",
                c.profile
            );
            tally[0] += 1;
        }
        (Outcome::Solved { .. }, QpOutcome::Infeasible) => {
            proptest::prop_assert!(false, "solved an infeasible problem")
        }
        (Outcome::Failed(_), QpOutcome::Infeasible) => tally[1] += 1,
        (Outcome::Unpolished { .. }, _) => tally[2] += 1,
        (Outcome::Failed(_), QpOutcome::Solved) => tally[3] += 1,
        (_, QpOutcome::Failed(_)) => tally[4] += 1,
    }
    Ok(())
}

/// Property: on random crowded instances (2 to 12 robots on a jittered
/// grid at 0.7 to 1.6 `D`, every pair and wall row, both profiles, drive
/// limits, random warm starts) with degenerate rows (duplicates, positive
/// multiples, zero rows, a zero row `0 <= b < 0`, coincident robots), a
/// solve that reports `Solved` has clarabel's answer within 1e-6 m/s, and
/// none is reported solved where clarabel finds no `u`. Where it cannot
/// finish (the filter then hands over to the active-set method) it must be
/// rare: at most 5 % of the feasible cases.
#[test]
fn crowded_instances_agree_with_clarabel() {
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRunner};
    const CASES: u32 = 1000;
    let tally = std::cell::RefCell::new([0usize; 5]);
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
    let [solved, infeasible, unpolished, failed, clarabel_failed] = *tally.borrow();
    eprintln!(
        "crowds: both solved {solved}, infeasible {infeasible}, unpolished {unpolished}, failed {failed}, clarabel failed {clarabel_failed}"
    );
    assert!(
        (unpolished + failed) * 20 <= solved + unpolished + failed,
        "{:?}",
        tally.borrow()
    );
    assert!(
        solved >= CASES as usize / 4 && infeasible >= CASES as usize / 20,
        "{:?}",
        tally.borrow()
    );
}

/// The same property on large clusters (30 to 60 robots at 1.2 to 2 `D`
/// in a 4 m arena, past the filter's interior-point threshold), where the
/// working set matters: its answers are still clarabel's.
#[test]
fn large_crowds_agree_with_clarabel() {
    use proptest::prelude::*;
    use proptest::test_runner::{Config, TestRunner};
    const CASES: u32 = 40;
    let tally = std::cell::RefCell::new([0usize; 5]);
    let strategy = (
        (any::<u64>(), any::<bool>(), 30usize..61, 0.8f64..1.6),
        (0usize..4, 0usize..3, proptest::bool::weighted(0.1)),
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
            |(instance, (duplicates, parallel, coincident), warm)| {
                let deg = Degenerate {
                    duplicates,
                    parallel,
                    zero: 0,
                    zero_infeasible: false,
                    coincident,
                };
                compare_on_crowd(instance, deg, warm, &tally)
            },
        )
        .unwrap();
    let [solved, infeasible, unpolished, failed, clarabel_failed] = *tally.borrow();
    eprintln!(
        "large crowds: both solved {solved}, infeasible {infeasible}, unpolished {unpolished}, failed {failed}, clarabel failed {clarabel_failed}"
    );
    assert!(solved >= CASES as usize / 4, "{:?}", tally.borrow());
}

#[test]
fn sorted_subsets() {
    use super::is_sorted_subset;
    assert!(is_sorted_subset::<u8>(&[], &[]));
    assert!(is_sorted_subset(&[1, 4], &[0, 1, 2, 4]));
    assert!(!is_sorted_subset(&[1, 3], &[0, 1, 2, 4]));
    assert!(!is_sorted_subset(&[5], &[0, 1, 2, 4]));
    assert!(!is_sorted_subset(&[0, 1], &[1]));
}
