//! One cluster's QP, solved with clarabel:
//! `min 1/2 u^T u - u_hat^T u  s.t.  A u <= b` (the same minimiser as
//! `sum_i |u_i - u_hat_i|^2`), `A u + s = b, s >= 0` in clarabel's form.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};

use crate::output::{ConstraintKind, SolveFailure};
use crate::polish::Polisher;
use crate::rows::{LimitRows, Row, dot};

/// A returned point may exceed a row by this much (m/s) and still count as solved.
pub(crate) const ACCEPT_TOL_MPS: f64 = 1e-6;
/// Clarabel's gap and feasibility tolerances in the fast pass.
const FAST_TOL: f64 = 1e-6;

/// Outcome of [`ClarabelQp::solve`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum QpOutcome {
    Solved,
    Infeasible,
    Failed(SolveFailure),
}

/// Reusable assembly buffers and settings for clarabel.
#[derive(Clone, Debug)]
pub(crate) struct ClarabelQp {
    fast: DefaultSettings<f64>,
    tight: DefaultSettings<f64>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    fill: Vec<usize>,
    /// Every row in clarabel's order (limit rows as one-robot rows).
    all_rows: Vec<Row>,
    polisher: Polisher,
}

impl Default for ClarabelQp {
    fn default() -> Self {
        // Iterative refinement off: a quarter faster on these small, well
        // scaled problems. The fast pass stops early: polishing makes its
        // answer exact whenever it identifies the active set.
        let build = |tol: f64| {
            DefaultSettingsBuilder::default()
                .verbose(false)
                .iterative_refinement_enable(false)
                .tol_gap_abs(tol)
                .tol_gap_rel(tol)
                .tol_feas(tol)
                .build()
                .expect("static clarabel settings are valid")
        };

        Self {
            fast: build(FAST_TOL),
            tight: build(1e-8),
            colptr: Vec::new(),
            rowval: Vec::new(),
            nzval: Vec::new(),
            b: Vec::new(),
            q: Vec::new(),
            fill: Vec::new(),
            all_rows: Vec::new(),
            polisher: Polisher::default(),
        }
    }
}

/// One clarabel run: its outcome and whether polishing made it exact.
enum Run {
    Solved { exact: bool },
    Infeasible,
    Failed(SolveFailure),
}

impl ClarabelQp {
    /// Solve over local robots `0..u_hat.len()`: `rows` use local indices,
    /// `limits[k]` are robot `k`'s speed (and drive) rows. On `Solved`, `out`
    /// holds `u*`, finite and within [`ACCEPT_TOL_MPS`] of every row.
    ///
    /// A fast pass (loose tolerances, then polishing) is tried first; if it
    /// cannot be polished, or reports a failure or infeasibility, the
    /// problem is solved again at clarabel's default tolerances.
    pub(crate) fn solve(
        &mut self,
        u_hat: &[[f64; 2]],
        rows: &[Row],
        limits: &[LimitRows],
        out: &mut Vec<[f64; 2]>,
    ) -> QpOutcome {
        let n = 2 * u_hat.len();
        let m = rows.len() + limits.iter().map(|l| l.rows().len()).sum::<usize>();
        self.assemble(n, rows, limits);
        let outcome = match self.run(true, n, m, u_hat, out) {
            Run::Solved { exact: true } => Run::Solved { exact: true },
            _ => self.run(false, n, m, u_hat, out),
        };
        match outcome {
            Run::Infeasible => return QpOutcome::Infeasible,
            Run::Failed(f) => return QpOutcome::Failed(f),
            Run::Solved { .. } => {}
        }
        let finite = out.iter().all(|u| u[0].is_finite() && u[1].is_finite());
        let holds = rows.iter().all(|r| r.excess(out) <= ACCEPT_TOL_MPS)
            && limits.iter().zip(out.iter()).all(|(l, &u)| {
                l.rows()
                    .iter()
                    .all(|&(a, b, _)| dot(a, u) <= b + ACCEPT_TOL_MPS)
            });
        if finite && holds {
            QpOutcome::Solved
        } else {
            QpOutcome::Failed(SolveFailure::InvalidSolution)
        }
    }

    /// Run clarabel once on the assembled problem and polish its answer.
    fn run(
        &mut self,
        fast: bool,
        n: usize,
        m: usize,
        u_hat: &[[f64; 2]],
        out: &mut Vec<[f64; 2]>,
    ) -> Run {
        let a = CscMatrix::new(
            m,
            n,
            self.colptr.clone(),
            self.rowval.clone(),
            self.nzval.clone(),
        );
        let p = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![1.0; n]);
        self.q.clear();
        self.q.extend(u_hat.iter().flat_map(|u| [-u[0], -u[1]]));
        let cones = [NonnegativeConeT(m)];
        let settings = if fast {
            self.fast.clone()
        } else {
            self.tight.clone()
        };
        let Ok(mut solver) = DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, settings) else {
            return Run::Failed(SolveFailure::Setup);
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {}
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                return Run::Infeasible;
            }
            SolverStatus::MaxIterations => return Run::Failed(SolveFailure::MaxIterations),
            SolverStatus::MaxTime => return Run::Failed(SolveFailure::MaxTime),
            SolverStatus::InsufficientProgress => {
                return Run::Failed(SolveFailure::InsufficientProgress);
            }
            _ => return Run::Failed(SolveFailure::NumericalError),
        }
        let sol = &solver.solution;
        out.clear();
        out.extend(sol.x.chunks_exact(2).map(|c| [c[0], c[1]]));
        let exact = self
            .polisher
            .polish(u_hat, &self.all_rows, &sol.s, &sol.z, out);
        Run::Solved { exact }
    }

    /// Fill `colptr/rowval/nzval` (CSC, rows ascending in each column) and `b`.
    fn assemble(&mut self, n: usize, rows: &[Row], limits: &[LimitRows]) {
        let entries = |r: &Row| {
            let first = [(2 * r.i, r.a_i[0]), (2 * r.i + 1, r.a_i[1])];
            let second = r.j.map(|j| [(2 * j, r.a_j[0]), (2 * j + 1, r.a_j[1])]);
            first.into_iter().chain(second.into_iter().flatten())
        };
        self.colptr.clear();
        self.colptr.resize(n + 1, 0);
        for r in rows {
            for (col, _) in entries(r) {
                self.colptr[col + 1] += 1;
            }
        }
        for (k, l) in limits.iter().enumerate() {
            self.colptr[2 * k + 1] += l.rows().len();
            self.colptr[2 * k + 2] += l.rows().len();
        }
        for c in 0..n {
            self.colptr[c + 1] += self.colptr[c];
        }
        let nnz = self.colptr[n];
        self.rowval.clear();
        self.rowval.resize(nnz, 0);
        self.nzval.clear();
        self.nzval.resize(nnz, 0.0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.colptr[..n]);
        self.b.clear();
        self.all_rows.clear();
        self.all_rows.extend_from_slice(rows);
        for (k, l) in limits.iter().enumerate() {
            for &(a_i, b, _) in l.rows() {
                let kind = ConstraintKind::Speed { robot: k };
                self.all_rows.push(Row {
                    kind,
                    i: k,
                    a_i,
                    j: None,
                    a_j: [0.0; 2],
                    b,
                });
            }
        }
        let push = |col: usize, row: usize, v: f64, s: &mut Self| {
            let k = s.fill[col];
            s.rowval[k] = row;
            s.nzval[k] = v;
            s.fill[col] += 1;
        };
        for (row, r) in rows.iter().enumerate() {
            for (col, v) in entries(r) {
                push(col, row, v, self);
            }
            self.b.push(r.b);
        }
        let mut row = rows.len();
        for (k, l) in limits.iter().enumerate() {
            for &(a, b, _) in l.rows() {
                push(2 * k, row, a[0], self);
                push(2 * k + 1, row, a[1], self);
                self.b.push(b);
                row += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::ConstraintKind;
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

    #[test]
    fn head_on_pair_is_split_evenly() {
        // u_0x - u_1x <= 0.1 with u_hat = (0.1, 0), (-0.1, 0): each gives 0.05.
        let cfg = BarrierConfig::builder(Profile::Paper)
            .speed_limit_mps(1.0)
            .build()
            .unwrap();
        let lim = [LimitRows::new(&cfg, 0.0); 2];
        let mut out = Vec::new();
        let mut qp = ClarabelQp::default();
        let rows = [pair(0, 1, [1.0, 0.0], 0.1)];
        assert_eq!(
            qp.solve(&[[0.1, 0.0], [-0.1, 0.0]], &rows, &lim, &mut out),
            QpOutcome::Solved
        );
        assert!(
            (out[0][0] - 0.05).abs() < 1e-7 && (out[1][0] + 0.05).abs() < 1e-7,
            "{out:?}"
        );
        assert!(out[0][1].abs() < 1e-7 && out[1][1].abs() < 1e-7);
    }

    #[test]
    fn infeasible_cluster_is_reported() {
        // u_0x - u_1x <= -3 but |u|_inf <= 1 allows at most -2.
        let cfg = BarrierConfig::builder(Profile::Paper)
            .speed_limit_mps(1.0)
            .build()
            .unwrap();
        let lim = [LimitRows::new(&cfg, 0.0); 2];
        let mut out = Vec::new();
        let rows = [pair(0, 1, [1.0, 0.0], -3.0)];
        let got = ClarabelQp::default().solve(&[[0.0; 2]; 2], &rows, &lim, &mut out);
        assert_eq!(got, QpOutcome::Infeasible);
    }
}
