"""The package's barrier certificates, answered by the twin's filter,
against an independent solve of the same QP with cvxopt.

These tests need the twin binary: ``TWIN_BIN`` (``scripts/test.sh`` sets it)
or ``twin`` on ``PATH``. Each QP is written out here from the simulator's
documented formulation, not taken from the package.
"""

from __future__ import annotations

import math
import os
import shutil
import warnings

import numpy as np
import pytest
from cvxopt import matrix, solvers

from rps._v1 import barrier_certificates as v1
from rps._v2 import barrier_certificates as v2

pytestmark = pytest.mark.skipif(
    not (os.environ.get("TWIN_BIN") or shutil.which("twin")), reason="needs the twin binary (TWIN_BIN)"
)

solvers.options["show_progress"] = False
solvers.options["abstol"] = 1e-12
solvers.options["reltol"] = 1e-12
solvers.options["feastol"] = 1e-12
solvers.options["maxiters"] = 200

TOL = 1e-4
C8 = math.cos(math.pi / 8)


def cvx_min_dist(vhat: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin |v - vhat|^2 s.t. A v <= b, v stacked robot by robot."""
    n = vhat.size
    sol = solvers.qp(matrix(2.0 * np.eye(n)), matrix(-2.0 * vhat), matrix(A), matrix(b))
    assert sol["status"] == "optimal", sol["status"]
    return np.array(sol["x"]).reshape(-1)


def pair_rows(p: np.ndarray, r: float, gain: float) -> tuple[list[np.ndarray], list[float]]:
    n = p.shape[1]
    rows, rhs = [], []
    for i in range(n):
        for j in range(i + 1, n):
            e = p[:, i] - p[:, j]
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2] = -2 * e
            row[2 * j : 2 * j + 2] = 2 * e
            rows.append(row)
            rhs.append(gain * (e @ e - r**2) ** 3)
    return rows, rhs


def wall_rows(p: np.ndarray, r: float, gain: float, bp: np.ndarray) -> tuple[list[np.ndarray], list[float]]:
    n = p.shape[1]
    rows, rhs = [], []
    for k in range(n):
        for axis, sign, m in (
            (1, 1, bp[3] - r / 2 - p[1, k]),
            (1, -1, p[1, k] - bp[2] - r / 2),
            (0, 1, bp[1] - r / 2 - p[0, k]),
            (0, -1, p[0, k] - bp[0] - r / 2),
        ):
            row = np.zeros(2 * n)
            row[2 * k + axis] = sign
            rows.append(row)
            rhs.append(0.4 * gain * m**3)
    return rows, rhs


def octagon_rows(n: int, faces: np.ndarray) -> tuple[list[np.ndarray], list[float]]:
    rows, rhs = [], []
    for k in range(n):
        for f in range(8):
            row = np.zeros(2 * n)
            row[2 * k] = math.cos(f * math.pi / 4)
            row[2 * k + 1] = math.sin(f * math.pi / 4)
            rows.append(row)
            rhs.append(faces[f])
    return rows, rhs


def independent(p: np.ndarray, u: np.ndarray, r: float, gain: float, limit: float | None, bp: np.ndarray | None, first_face: float | None = None) -> np.ndarray:
    n = p.shape[1]
    rows, rhs = pair_rows(p, r, gain)
    if bp is not None:
        w, c = wall_rows(p, r, gain, bp)
        rows += w
        rhs += c
    if limit is not None:
        faces = np.full(8, limit * C8)
        if first_face is not None:
            faces[0] = first_face
        o, c = octagon_rows(n, faces)
        rows += o
        rhs += c
    x = cvx_min_dist(u.reshape(-1, order="F"), np.vstack(rows), np.array(rhs))
    return x.reshape((2, n), order="F")


def crowd(rng: np.random.Generator, n: int, spread: float = 0.7) -> tuple[np.ndarray, np.ndarray]:
    """n points at least 0.16 m apart (the QP feasible) and nominal
    velocities up to 0.3 m/s."""
    pts: list[np.ndarray] = []
    while len(pts) < n:
        q = rng.uniform([-spread, -0.6 * spread], [spread, 0.6 * spread])
        if all(np.linalg.norm(q - o) > 0.16 for o in pts):
            pts.append(q)
    return np.array(pts).T, rng.uniform(-0.3, 0.3, (2, n))


@pytest.mark.parametrize("seed", range(12))
def test_v2_si_barrier_equals_cvxopt(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p, u = crowd(rng, 2 + seed % 9)
    got = v2.create_si_barrier_certificate()(u.copy(), p)
    want = independent(p, u, 0.15, 100.0, 0.2, None, first_face=0.2)
    np.testing.assert_allclose(got, want, atol=TOL)


@pytest.mark.parametrize("seed", range(12))
def test_v2_si_barrier_with_boundary_equals_cvxopt(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    p, u = crowd(rng, 2 + seed % 9, spread=1.4)
    bp = np.array([-1.7, 1.7, -1.1, 1.1])
    got = v2.create_si_barrier_certificate_with_boundary(barrier_gain=50.0)(u.copy(), p)
    want = independent(p, u, 0.15, 50.0, 0.2, bp)
    np.testing.assert_allclose(got, want, atol=TOL)


def uni_to_si(x: np.ndarray, dxu: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(x[2]), np.sin(x[2])
    p = x[:2] + d * np.vstack([c, s])
    dxi = np.vstack([c * dxu[0] - d * s * dxu[1], s * dxu[0] + d * c * dxu[1]])
    return p, dxi


def si_to_uni(x: np.ndarray, dxi: np.ndarray, d: float) -> np.ndarray:
    c, s = np.cos(x[2]), np.sin(x[2])
    return np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d])


@pytest.mark.parametrize("seed", range(8))
def test_v2_uni_barriers_equal_cvxopt(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    n = 2 + seed % 7
    centres, _ = crowd(rng, n, spread=1.2)
    x = np.vstack([centres, rng.uniform(-np.pi, np.pi, n)])
    dxu = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-2, 2, n)])
    # Without a boundary: D = 0.15 + 2 * 0.05, the first face at the limit.
    p, dxi = uni_to_si(x, dxu, 0.05)
    want = si_to_uni(x, independent(p, dxi, 0.25, 100.0, 0.2, None, first_face=0.2), 0.05)
    np.testing.assert_allclose(v2.create_uni_barrier_certificate()(dxu.copy(), x), want, atol=TOL)
    # With the arena: D = 0.12 + 2 * 0.03, gain 150.
    p, dxi = uni_to_si(x, dxu, 0.03)
    bp = np.array([-1.6, 1.6, -1.0, 1.0])
    want = si_to_uni(x, independent(p, dxi, 0.18, 150.0, 0.2, bp), 0.03)
    got = v2.create_uni_barrier_certificate_with_boundary()(dxu.copy(), x)
    np.testing.assert_allclose(got, want, atol=TOL)


def test_v2_uni_barrier_treats_obstacles_as_standing_robots() -> None:
    x = np.array([[0.0, 0.8], [0.0, 0.0], [0.0, np.pi]])
    dxu = np.array([[0.2, 0.0], [0.0, 0.0]])
    obstacles = np.array([[0.3], [0.0]])
    got = v2.create_uni_barrier_certificate_with_boundary()(dxu.copy(), x, obstacles)
    p, dxi = uni_to_si(x, dxu, 0.03)
    p = np.hstack([p, obstacles])
    dxi = np.hstack([dxi, np.zeros((2, 1))])
    want = si_to_uni(x, independent(p, dxi, 0.18, 150.0, 0.2, np.array([-1.6, 1.6, -1.0, 1.0]))[:, :2], 0.03)
    np.testing.assert_allclose(got, want, atol=TOL)
    # The obstacle slowed robot 0 down.
    assert got[0, 0] < 0.2 - 1e-3


def test_v2_solve_qp_equals_cvxopt() -> None:
    rng = np.random.default_rng(7)
    p, u = crowd(rng, 5)
    rows, rhs = pair_rows(p, 0.2, 10.0)
    A, b = np.vstack(rows), np.array(rhs)
    got = v2._solve_qp(5, u, A, b)
    want = cvx_min_dist(u.reshape(-1, order="F"), A, b).reshape((2, 5), order="F")
    np.testing.assert_allclose(got, want, atol=TOL)


def test_fewer_than_two_robots_pass_through() -> None:
    u = np.array([[0.5], [0.1]])
    assert v2.create_si_barrier_certificate()(u, np.zeros((2, 1))) is u


def test_infeasible_qp_warns_and_brakes() -> None:
    # Two points 1 cm apart, far inside D: with a huge gain no velocity in
    # the octagon separates them fast enough.
    p = np.array([[0.0, 0.01], [0.0, 0.0]])
    f = v2.create_si_barrier_certificate(barrier_gain=1e6)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = f(np.array([[0.1, -0.1], [0.0, 0.0]]), p)
    assert np.array_equal(out, np.zeros((2, 2)))
    assert any("create_si_barrier_certificate: QP failed. Commanding zero velocities." in str(w.message) for w in caught)


@pytest.mark.parametrize("seed", range(8))
def test_v1_si_barriers_equal_cvxopt(seed: int) -> None:
    rng = np.random.default_rng(300 + seed)
    p, u = crowd(rng, 2 + seed % 8)
    # v1 scales commands over the limit down first, then solves the pair
    # rows alone (no speed rows).
    scaled = u.copy()
    norms = np.linalg.norm(scaled, axis=0)
    scaled[:, norms > 0.2] *= 0.2 / norms[norms > 0.2]
    want = independent(p, scaled, 0.17, 100.0, None, None)
    np.testing.assert_allclose(v1.create_single_integrator_barrier_certificate()(u.copy(), p), want, atol=TOL)
    bp = np.array([-1.6, 1.6, -1.0, 1.0])
    want = independent(p, scaled, 0.17, 100.0, None, bp)
    got = v1.create_single_integrator_barrier_certificate_with_boundary()(u.copy(), p)
    np.testing.assert_allclose(got, want, atol=TOL)


def test_v1_argument_checks() -> None:
    with pytest.raises(AssertionError, match="must be greater than or equal to the diameter of the robot"):
        v1.create_single_integrator_barrier_certificate(safety_radius=0.1)
    with pytest.raises(AssertionError, match="must be less than the max speed of the robot"):
        v1.create_unicycle_barrier_certificate(magnitude_limit=0.3)
    f = v1.create_single_integrator_barrier_certificate()
    with pytest.raises(AssertionError, match=r"the dimension of the single integrator robot states \(x\) must be 2"):
        f(np.zeros((2, 3)), np.zeros((3, 3)))


def test_v1_differential_drive_certificate_keeps_wheels_in_limits() -> None:
    f = v1.create_unicycle_differential_drive_barrier_certificate()
    x = np.array([[-0.2, 0.2], [0.0, 0.0], [0.0, np.pi]])
    dxu = np.array([[0.2, 0.2], [0.0, 0.0]])
    out = f(dxu, x)
    # Head-on at full speed: the certificate slows both robots down.
    assert out.shape == (2, 2)
    assert np.all(out[0] < 0.2)
    wheels = np.vstack([(2 * out[0] - 0.105 * out[1]) / (2 * 0.016), (2 * out[0] + 0.105 * out[1]) / (2 * 0.016)])
    assert np.all(np.abs(wheels) <= 12.5 + 1e-6)
