"""rps._v2 utilities: controllers, transformations, graph, misc, sensors.

Expected values are worked out by hand in the comments (pi/2 headings give
cos = 6e-17, hence the tolerances).
"""

import random
import re

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from matplotlib.figure import Figure

from rps._v2 import controllers as C
from rps._v2 import graph as G
from rps._v2 import misc as M
from rps._v2 import sensors as S
from rps._v2 import transformations as T

PI = np.pi
TOL = dict(rtol=0, atol=1e-12)


def col(*values: float) -> np.ndarray:
    return np.array(values, dtype=float).reshape(-1, 1)


# ---------------------------------------------------------------- transformations

def test_si_to_uni_dynamics_projection_and_bearing():
    f = T.create_si_to_uni_dynamics()  # gain 1, limit pi
    # heading 0, u = (0.1, 0.1): v = 0.1, bearing 45 deg -> pi * (pi/4) / (pi/2) = pi/2
    np.testing.assert_allclose(f(col(0.1, 0.1), col(0, 0, 0)), col(0.1, PI / 2), **TOL)
    # heading pi/2, u = (0.1, 0): 90 deg to the right -> v = 0, omega = -limit
    np.testing.assert_allclose(f(col(0.1, 0), col(0, 0, PI / 2)), col(0, -PI), **TOL)
    g = T.create_si_to_uni_dynamics(linear_velocity_gain=2, angular_velocity_limit=1)
    # the bearing ignores the gain: atan2(0.1, 0.1) = pi/4 -> 1 * (pi/4)/(pi/2) = 0.5
    np.testing.assert_allclose(g(col(0.1, 0.1), col(0, 0, 0)), col(0.2, 0.5), **TOL)


@pytest.mark.parametrize("heading", [0.0, 3.0, -2.0, -0.5])
def test_si_to_uni_dynamics_zero_input_gives_zero(heading):
    # cos/sin of these headings take every sign pair; a -0.0 in atan2 would give +-pi
    out = T.create_si_to_uni_dynamics()(np.zeros((2, 1)), col(0, 0, heading))
    assert out.tolist() == [[0.0], [0.0]]


def test_si_to_uni_dynamics_shapes_and_messages():
    f = T.create_si_to_uni_dynamics()
    out = f(np.zeros((2, 4)), np.zeros((3, 4)))
    assert out.shape == (2, 4) and out.dtype == np.float64
    with pytest.raises(AssertionError, match=re.escape("dxi must be 2xN. Got 3x2.")):
        f(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(AssertionError, match=re.escape("states must be 3xN. Got 2x2.")):
        f(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(AssertionError, match=re.escape("same number of columns (2 vs 3)")):
        f(np.zeros((2, 2)), np.zeros((3, 3)))
    with pytest.raises(AssertionError, match="linear_velocity_gain must be a positive number."):
        T.create_si_to_uni_dynamics(0)
    with pytest.raises(AssertionError, match="angular_velocity_limit must be non-negative."):
        T.create_si_to_uni_dynamics(1, -0.1)
    with pytest.raises(AssertionError, match="linear_velocity_gain"):
        T.create_si_to_uni_dynamics(np.int64(1))  # numpy ints are not int


def test_backwards_motion():
    f = T.create_si_to_uni_dynamics_with_backwards_motion()
    # desired (-0.1, 0) behind a robot facing 0: reverse at 0.1 m/s, no turn
    np.testing.assert_allclose(f(col(-0.1, 0), col(0, 0, 0)), col(-0.1, 0), **TOL)
    # exactly 90 deg left is not "ahead" (open interval): reversed heading pi, the
    # goal is then 90 deg to its right -> omega = -pi (the forward map gives +pi)
    np.testing.assert_allclose(f(col(0, 0.1), col(0, 0, 0)), col(0, -PI), **TOL)
    np.testing.assert_allclose(T.create_si_to_uni_dynamics()(col(0, 0.1), col(0, 0, 0)), col(0, PI), **TOL)
    # ahead: identical to the forward map
    np.testing.assert_allclose(f(col(0.1, 0.05), col(0, 0, 0.2)),
                               T.create_si_to_uni_dynamics()(col(0.1, 0.05), col(0, 0, 0.2)), **TOL)


def test_si_to_uni_mapping():
    dyn, states = T.create_si_to_uni_mapping()  # d = 0.05
    # heading pi/2, point velocity (0.1, 0): v = 0, omega = -0.1 / 0.05 = -2
    np.testing.assert_allclose(dyn(col(0.1, 0), col(0, 0, PI / 2)), col(0, -2), **TOL)
    np.testing.assert_allclose(states(col(1, 2, PI / 2)), col(1, 2.05), **TOL)
    with pytest.raises(AssertionError, match="projection_distance must be a positive number."):
        T.create_si_to_uni_mapping(0)
    with pytest.raises(AssertionError, match=re.escape("states must be 3xN. Got 2x1.")):
        states(np.zeros((2, 1)))


def test_uni_to_si_mapping_inverts():
    dyn, states = T.create_uni_to_si_mapping()  # d = 0.05
    # v = 0.1, omega = 2 at heading 0: (0.1, 0.05 * 2) = (0.1, 0.1)
    np.testing.assert_allclose(dyn(col(0.1, 2), col(0, 0, 0)), col(0.1, 0.1), **TOL)
    np.testing.assert_allclose(states(col(0, 0, PI / 2), col(1, 2.05)), col(1, 2), **TOL)
    fwd, _ = T.create_si_to_uni_mapping()
    poses = np.array([[0.1, -0.3], [0.2, 0.5], [1.0, -2.5]])
    dxi = np.array([[0.05, -0.02], [0.01, 0.08]])
    np.testing.assert_allclose(dyn(fwd(dxi, poses), poses), dxi, rtol=0, atol=1e-15)
    with pytest.raises(AssertionError, match=re.escape("uni_states must be 3xN. Got 2x1.")):
        states(np.zeros((2, 1)), np.zeros((2, 1)))


# -------------------------------------------------------------------- controllers

def test_si_position_controller():
    f = C.create_si_position_controller()  # gains 0.8, limit 0.15
    # goal 0.1 ahead: 0.8 * 0.1 = 0.08 (under the limit)
    np.testing.assert_allclose(f(col(0, 0), col(0.1, 0)), col(0.08, 0), **TOL)
    # (0.3, 0.4): 0.8 * that = (0.24, 0.32), norm 0.4 -> scaled to 0.15: (0.09, 0.12)
    np.testing.assert_allclose(f(col(0, 0), col(0.3, 0.4)), col(0.09, 0.12), **TOL)
    with pytest.raises(AssertionError, match="x_velocity_gain must be a positive number."):
        C.create_si_position_controller(0)
    with pytest.raises(AssertionError, match="velocity_magnitude_limit must be non-negative."):
        C.create_si_position_controller(1, 1, -1)
    with pytest.raises(AssertionError, match="states and poses must have the same number of columns."):
        f(np.zeros((2, 2)), np.zeros((2, 3)))


def test_uni_position_controller():
    f = C.create_uni_position_controller()  # projection 0.03
    # the point (0.03, 0) is driven to (0.03, 0.1): u = (0, 0.08) -> v 0, omega 0.08/0.03
    np.testing.assert_allclose(f(col(0, 0, 0), col(0.03, 0.1)), col(0, 0.08 / 0.03), **TOL)
    with pytest.raises(AssertionError, match="poses must be 2xN."):
        f(np.zeros((3, 1)), np.zeros((3, 1)))


def test_pose_controller_clf():
    f = C.create_pose_controller_clf()
    # goal 0.1 straight ahead: e 0.1, alpha 0 -> v 0.1, omega 0; wheels 0.1/0.016 = 6.25 < 10
    np.testing.assert_allclose(f(col(0, 0, 0), col(0.1, 0, 0)), col(0.1, 0), **TOL)
    # goal 1 ahead: v 1 needs 62.5 rad/s per wheel -> scaled by 10/62.5 -> v 0.16
    np.testing.assert_allclose(f(col(0, 0, 0), col(1, 0, 0)), col(0.16, 0), **TOL)
    # goal 0.1 to the left: alpha pi/2 -> omega 2.7 pi/2 = 4.24 rad/s, capped by the
    # wheels at 10 rad/s: omega = 2 * 10 * r / L = 0.32 / 0.105
    np.testing.assert_allclose(f(col(0, 0, 0), col(0, 0.1, 0)), col(0, 0.32 / 0.105), rtol=0, atol=1e-9)
    # exactly on the goal: zeros, no NaN (sinc(0) = 1)
    assert f(col(0.3, 0.2, 1.0), col(0.3, 0.2, 1.0)).tolist() == [[0.0], [0.0]]


def test_pose_controller_hybrid_keeps_phase_between_calls():
    f = C.create_pose_controller_hybrid()  # pos err 0.03, eps 0.01, rot err 0.05, gain 0.8
    goal = col(0, 0, 1.0)
    # far: the offset (1, 0) is clamped to (0.15, 0) -> v = 0.8 * 0.15 = 0.12
    np.testing.assert_allclose(f(col(-1, 0, 0), col(0, 0, 0)), col(0.12, 0), **TOL)
    # 0.01 away (< 0.03 - 0.01), heading error 1: turn at 2 * 1; the flag drops
    np.testing.assert_allclose(f(col(0.01, 0, 0), goal), col(0, 2.0), **TOL)
    # 0.025 away: beyond 0.02 but the flag is down, so it keeps turning
    np.testing.assert_allclose(f(col(0.025, 0, 0), goal), col(0, 2.0), **TOL)
    # 0.04 away (> 0.03): still turning, but the flag comes back up ...
    np.testing.assert_allclose(f(col(0.04, 0, 0), goal), col(0, 2.0), **TOL)
    # ... so the next call approaches: offset (-0.04, 0) behind -> v -0.032, omega 2 pi
    np.testing.assert_allclose(f(col(0.04, 0, 0), goal), col(-0.032, 2 * PI), **TOL)
    # converged: zeros
    assert f(col(0, 0, 1.0), goal).tolist() == [[0.0], [0.0]]


def test_pose_controller_hybrid_external_flags():
    f = C.create_pose_controller_hybrid()
    flags = np.array([0.0, 1.0])
    states = np.array([[-1.0, -1.0], [0, 0], [0, 0]])
    dxu, out = f(states, np.zeros((3, 2)), flags)
    assert out is flags
    # flag down and no heading error: nothing; flag up: approach at 0.12
    np.testing.assert_allclose(dxu, np.array([[0, 0.12], [0, 0]]), **TOL)


def test_parking_controllers():
    clf = C.create_pose_parking_controller_clf()  # parked: < 0.05 m and < 0.2 rad
    states = np.zeros((3, 2))
    goals = np.array([[0.04, 0.1], [0, 0], [0.15, 0]])
    # robot 0 is parked; robot 1 gets the plain CLF command (0.1, 0)
    np.testing.assert_allclose(clf(states, goals), np.array([[0, 0.1], [0, 0]]), **TOL)
    assert np.any(C.create_pose_controller_clf()(states[:, :1], goals[:, :1]) != 0)
    hyb = C.create_pose_parking_controller_hybrid()  # pos err 0.05, eps 0.01, rot err 0.2
    goals[0, 0] = 0.045
    # robot 0, 0.045 away (> 0.05 - 0.01) with heading error 0.15: the plain hybrid
    # approaches at 0.8 * 0.045 = 0.036, the parking one stops it; robot 1: 0.8 * 0.1
    plain = C.create_pose_controller_hybrid(position_error=0.05, rotation_error=0.2)
    np.testing.assert_allclose(plain(states, goals), np.array([[0.036, 0.08], [0, 0]]), **TOL)
    np.testing.assert_allclose(hyb(states, goals), np.array([[0, 0.08], [0, 0]]), **TOL)


def test_controllers_namespace_reexports_transformations():
    assert C.create_si_to_uni_mapping is T.create_si_to_uni_mapping
    assert C.np is np


# -------------------------------------------------------------------------- graph

def test_fixed_laplacians():
    assert G.completeGL(3).tolist() == [[2, -1, -1], [-1, 2, -1], [-1, -1, 2]]
    assert G.cycleGL(4).tolist() == [[2, -1, 0, -1], [-1, 2, -1, 0], [0, -1, 2, -1], [-1, 0, -1, 2]]
    assert G.lineGL(3).tolist() == [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]
    assert G.lineGL(2).dtype == np.float64
    with pytest.raises(AssertionError, match="n must be an integer >= 3."):
        G.cycleGL(2)
    with pytest.raises(AssertionError, match="n must be an integer >= 2."):
        G.lineGL(1)
    with pytest.raises(AssertionError, match="n must be a positive integer."):
        G.completeGL(0)


def test_random_connected_gl_seeded():
    # seed 0: randint(0,1), randint(0,2), randint(0,3), randint(0,4) = 0, 0, 1, 0, so the
    # tree is 1-0, 2-0, 3-1, 4-0; the shuffle of the 6 free pairs then puts (0,3), (1,4) first
    np.random.seed(0)
    L = G.random_connectedGL(5, 2)
    assert L.tolist() == [[4, -1, -1, -1, -1], [-1, 3, 0, -1, -1], [-1, 0, 1, 0, 0],
                          [-1, -1, 0, 2, 0], [-1, -1, 0, 0, 2]]
    after = np.random.rand()
    np.random.seed(0)
    for i in range(1, 5):
        np.random.randint(0, i)
    np.random.shuffle(np.zeros((6, 2)))  # shuffling draws depend on the length only
    assert np.random.rand() == after
    with pytest.raises(AssertionError, match="e must be a non-negative integer."):
        G.random_connectedGL(3, -1)


def test_random_gl_seeded_and_no_draw_for_zero_edges():
    np.random.seed(0)
    assert G.randomGL(4, 3).tolist() == [[2, 0, -1, -1], [0, 0, 0, 0], [-1, 0, 2, -1], [-1, 0, -1, 2]]
    np.random.seed(5)
    assert not G.randomGL(4, 0).any()
    state = np.random.rand()
    np.random.seed(5)
    assert np.random.rand() == state  # e = 0: no shuffle, no draw


def test_neighbors():
    L = G.lineGL(4)
    before = L.copy()
    assert G.topological_neighbors(L, 1).tolist() == [0, 2]
    assert np.array_equal(L, before)  # V2 copies the row
    poses = np.array([[0, 0.3, 0.5, 0], [0, 0, 0, 0.4], [0, 0, 0, 0]])
    near = G.delta_disk_neighbors(poses, 0, 0.4)  # distances 0.3, 0.5, 0.4 (inclusive)
    assert near.tolist() == [1, 3] and near.dtype == np.int64
    empty = G.delta_disk_neighbors(np.zeros((3, 1)), 0, 1.0)
    assert empty.shape == (0,) and empty.dtype == np.int64
    with pytest.raises(AssertionError, match=re.escape("agent (4) must be between 0 and 3.")):
        G.delta_disk_neighbors(poses, 4, 1.0)
    with pytest.raises(AssertionError, match=re.escape("agent (-1) must be between 0 and 3.")):
        G.topological_neighbors(L, -1)


# --------------------------------------------------------------------------- misc

def test_generate_initial_poses_charger_slots():
    random.seed(1)
    chosen = random.sample(range(22), 3)
    assert chosen == [4, 18, 2]
    random.seed(1)
    poses = M.generate_initial_poses(3)
    # slot 2k + r: column k at x = -1.5 + 0.3 k, row r = 0 at y = -0.5 facing +y (pi/2)
    np.testing.assert_allclose(poses, [[-0.9, 1.2, -1.2], [-0.5, -0.5, -0.5], [PI / 2] * 3], **TOL)
    every = M.generate_initial_poses(22)
    assert every.shape == (3, 22) and every.dtype == np.float64
    slots = sorted(zip(*np.round(every, 9).tolist()))
    xs = np.round(np.linspace(-1.5, 1.5, 11), 9).tolist()
    assert slots == sorted([(x, -0.5, round(PI / 2, 9)) for x in xs] + [(x, 0.5, round(-PI / 2, 9)) for x in xs])
    assert M.generate_initial_poses(0).shape == (0,)
    with pytest.raises(ValueError, match="Sample larger than population"):
        M.generate_initial_poses(23)


def test_generate_random_poses_draw_order():
    # spacing tiny: every candidate is kept, so the draws are x0, y0, x1, y1, x2, y2, then 3 headings
    np.random.seed(4)
    u = np.random.rand(9)
    np.random.seed(4)
    poses = M.generate_random_poses(3, spacing=1e-9, width=2.0, height=1.0)
    np.testing.assert_array_equal(poses[0], (u[0:6:2] - 0.5) * 2.0)
    np.testing.assert_array_equal(poses[1], (u[1:6:2] - 0.5) * 1.0)
    np.testing.assert_array_equal(poses[2], u[6:] * 2 * PI - PI)
    np.random.seed(4)
    positions = M.generate_random_positions(3, spacing=1e-9, width=2.0, height=1.0)
    np.testing.assert_array_equal(positions, poses[:2])
    assert np.random.rand() == u[6]  # positions draw no headings


def test_generate_random_poses_spacing_and_messages():
    np.random.seed(2)
    poses = M.generate_random_poses(10, 0.5, 2.75, 1.75)
    assert poses.shape == (3, 10)
    gaps = np.linalg.norm(poses[:2, :, None] - poses[:2, None, :], axis=0)[np.triu_indices(10, 1)]
    assert gaps.min() >= 0.5 and np.abs(poses[0]).max() <= 1.375 and np.abs(poses[1]).max() <= 0.875
    np.random.seed(2)
    np.testing.assert_array_equal(M.generate_random_poses(10, 0.5, 2.75, 1.75), poses)
    with pytest.raises(AssertionError, match="N must be a positive integer."):
        M.generate_random_poses(0)
    with pytest.raises(AssertionError, match="spacing must be positive."):
        M.generate_random_poses(2, 0)
    with pytest.raises(AssertionError, match=re.escape(
            "Cannot fit 100 poses with spacing 0.50 m into a 3.00 x 1.80 m area. Approximate maximum: 21.")):
        M.generate_random_poses(100)
    np.random.seed(0)  # 12 = floor(3 * 1 / 0.25) passes the estimate; with seed 0 the 10000 candidates fail
    with pytest.raises(AssertionError, match=re.escape(
            "Could not place 12 positions with spacing 0.50 m after 10000 attempts. Try reducing N or spacing.")):
        M.generate_random_positions(12, 0.5, 3.0, 1.0)


def test_at_pose_and_at_position():
    check = M.create_at_pose()  # 0.05 m, 0.2 rad, both inclusive
    states = np.array([[0, 0.04, 0.06, 0], [0, 0, 0, 0], [0, 0.2, 0, 2 * PI - 0.1]])
    done, mask = check(states, np.zeros((3, 4)))
    # robot 1 sits on both limits, robot 2 is 0.06 away, robot 3 is 0.1 rad off after wrapping
    assert done is False and mask.tolist() == [True, True, False, True]
    assert check(np.zeros((3, 2)), np.zeros((3, 2)))[0] is True
    with pytest.raises(AssertionError, match=re.escape("poses must be 3xN. Got 2x4.")):
        check(states, np.zeros((2, 4)))
    at = M.create_at_position(0.1)
    done, mask = at(states, np.array([[0.1, 0.1, 0.1, 0.3], [0, 0, 0, 0]]))
    assert done is False and mask.tolist() == [True, True, True, False]
    with pytest.raises(AssertionError, match=re.escape("same number of columns (4 vs 2)")):
        at(states, np.zeros((2, 2)))


def test_rotation_matrix_and_unique_filename(monkeypatch):
    R = M.rotation_matrix(PI / 2)
    assert R.shape == (3, 3, 1)
    np.testing.assert_allclose(R[:, :, 0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], **TOL)
    assert M.rotation_matrix(np.zeros((2, 2))).shape == (3, 3, 4)

    class Frozen:
        @staticmethod
        def now():
            import datetime
            return datetime.datetime(2024, 1, 2, 3, 4, 5)

    assert re.fullmatch(r"run_\d{4}(_\d{2}){5}\.npy", M.unique_filename("run"))
    monkeypatch.setattr(M, "datetime", Frozen)
    assert M.unique_filename("data/run") == "data/run_2024_01_02_03_04_05.npy"


def test_determine_font_size():
    class Stand:
        BOUNDARIES = np.array([-1.6, 1.6, -1.0, 1.0])

    r = Stand()
    r._fig = Figure(figsize=(6.8, 4.4), dpi=100)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    FigureCanvasAgg(r._fig)
    r._axes_handle = r._fig.add_subplot()
    # 4.4 in * 100 dpi = 440 px over a 2 m high arena: 0.1 m -> 22
    assert M.determine_font_size(r, 0.1) == pytest.approx(22.0, abs=1e-12)


def test_misc_namespace():
    import datetime as dt
    assert M.datetime is dt.datetime and M.random is random and M.np is np
    assert not hasattr(M, "plt")


# ------------------------------------------------------------------------ sensors

ORIENT = np.array([[-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
                   [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
                   [PI, PI / 2, PI / 4, 0.0, -PI / 4, -PI / 2, -PI]])
WALL = np.array([[[0.5, -1.0], [0.5, 1.0]]])  # the line x = 0.5
EXACT = (0.0, 0.0, 0.0)  # error, dropout, outlier


def test_distance_to_wall_without_robots():
    d = S.simulate_distance_sensors_without_robots(col(0, 0, 0), WALL, ORIENT, 1.2, *EXACT)
    # sensor 3 at (0.05, 0) looks along +x: 0.45; sensors 2 and 4 at x = 0.04 look
    # +-45 deg: 0.46 * sqrt(2); sensor 1 runs parallel to the wall; 0, 5, 6 look away
    s45 = 0.46 * np.sqrt(2)
    np.testing.assert_allclose(d[:, 0], [-1, -1, s45, 0.45, s45, -1, -1], rtol=0, atol=1e-12)
    assert d.shape == (7, 1) and d.dtype == np.float64
    far = S.simulate_distance_sensors_without_robots(col(-0.85, 0, 0), WALL, ORIENT, 1.2, *EXACT)
    assert far[3, 0] == -1  # 1.3 m away: beyond the 1.2 m range
    for nothing in (None, np.zeros((0, 2, 2))):
        assert (S.simulate_distance_sensors_without_robots(col(0, 0, 0), nothing, ORIENT, 1.2, *EXACT) == -1).all()


def test_distance_with_robots_and_centre_offset():
    poses = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, PI]])
    before = poses.copy()
    d = S.simulate_distance_sensors(poses, None, ORIENT, 0.11, 0.01, 1.2, *EXACT)
    # centres move 0.01 forward: (0.01, 0) and (0.49, 0); robot 0's front sensor starts
    # at 0.06 and meets the other disc (radius 0.055) at 0.49 - 0.055 - 0.06 = 0.375;
    # robot 1 faces back: start 0.44, the other disc's edge at 0.065 -> 0.375 too
    np.testing.assert_allclose(d[3], [0.375, 0.375], rtol=0, atol=1e-12)
    assert np.array_equal(poses, before)
    assert (S.simulate_distance_sensors_without_robots(poses, None, ORIENT, 1.2, *EXACT) == -1).all()
    # robot 1 stands on the wall line: robot 0 sees its disc (0.375) before the wall (0.44)
    d = S.simulate_distance_sensors(poses, WALL, ORIENT, 0.11, 0.01, 1.2, *EXACT)
    assert d[3, 0] == pytest.approx(0.375, abs=1e-12)
    # with the centre offset the front sensor of a lone robot reads 0.5 - 0.06 = 0.44
    lone = S.simulate_distance_sensors(col(0, 0, 0), WALL, ORIENT, 0.11, 0.01, 1.2, *EXACT)
    assert lone[3, 0] == pytest.approx(0.44, abs=1e-12)


def test_sensor_noise_model_draws():
    pose = col(0, 0, 0)  # three hits (sensors 2, 3, 4) as above
    np.random.seed(7)
    S.simulate_distance_sensors_without_robots(pose, WALL, ORIENT, 1.2, *EXACT)
    after = np.random.rand()
    np.random.seed(7)
    for _ in range(3):  # dropout test, outlier test, noise: per hit, in sensor order
        np.random.rand(), np.random.rand(), np.random.randn()
    assert np.random.rand() == after

    np.random.seed(7)  # every hit an outlier: uniform(0, range) after the two tests
    d = S.simulate_distance_sensors_without_robots(pose, WALL, ORIENT, 1.2, 0.0, 0.0, 1.0)
    np.random.seed(7)
    expect = []
    for _ in range(3):
        np.random.rand(), np.random.rand()
        expect.append(np.random.uniform(0, 1.2))
    np.testing.assert_array_equal(d[2:5, 0], expect)

    np.random.seed(7)  # Gaussian noise, sigma = 3 % of the distance
    d = S.simulate_distance_sensors_without_robots(pose, WALL, ORIENT, 1.2, 0.03, 0.0, 0.0)
    np.random.seed(7)
    z = []
    for _ in range(3):
        np.random.rand(), np.random.rand()
        z.append(np.random.randn())
    s45 = 0.46 * np.sqrt(2)
    np.testing.assert_allclose(d[2:5, 0], np.array([s45, 0.45, s45]) * (1 + 0.03 * np.array(z)), rtol=1e-12)
    assert (S.simulate_distance_sensors_without_robots(pose, WALL, ORIENT, 1.2, 0.0, 1.0, 0.0) == -1).all()
