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
            rows[k].b = rows[k].excess(&u_hat) + rows[k].b;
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
