"""rps._v1 utilities (the classic API at 8f00bdc): controllers, transformations, graph, misc.

Hand-worked values in the comments; the reference's quirks are pinned on purpose.
"""

import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rps._v1 import controllers as C
from rps._v1 import graph as G
from rps._v1 import misc as M
from rps._v1 import transformations as T

PI = np.pi
TOL = dict(rtol=0, atol=1e-12)


def col(*values: float) -> np.ndarray:
    return np.array(values, dtype=float).reshape(-1, 1)


# ---------------------------------------------------------------- transformations

def test_si_to_uni_dynamics_uses_gained_speed_in_bearing():
    f = T.create_si_to_uni_dynamics(linear_velocity_gain=2, angular_velocity_limit=1)
    # heading 0, u = (0.1, 0.1): v = 2 * 0.1 = 0.2; omega = atan2(0.1, v = 0.2) / (pi/2)
    # (V2 uses atan2(0.1, 0.1) = pi/4 here, giving 0.5)
    np.testing.assert_allclose(f(col(0.1, 0.1), col(0, 0, 0)), col(0.2, np.arctan(0.5) / (PI / 2)), **TOL)
    g = T.create_si_to_uni_dynamics()
    # straight behind: v = -0.1, atan2(0, -0.1) = pi -> omega = pi * pi / (pi/2) = 2 pi
    np.testing.assert_allclose(g(col(-0.1, 0), col(0, 0, 0)), col(-0.1, 2 * PI), **TOL)


def test_backwards_motion_is_the_forward_map():
    f = T.create_si_to_uni_dynamics_with_backwards_motion()
    dxi, poses = np.array([[-0.1, 0.05], [0.0, -0.2]]), np.array([[0, 1], [0, 1], [0, 2.5]])
    np.testing.assert_array_equal(f(dxi, poses), T.create_si_to_uni_dynamics()(dxi, poses))
    # its own checks name create_si_to_uni_dynamics (sic), its function's checks name itself
    with pytest.raises(AssertionError, match=re.escape(
            "In the function create_si_to_uni_dynamics, the linear velocity gain (linear_velocity_gain) "
            "must be positive. Recieved 0.")):
        T.create_si_to_uni_dynamics_with_backwards_motion(0)
    with pytest.raises(AssertionError, match=re.escape(
            "In the si_to_uni_dyn function created by the create_si_to_uni_dynamics_with_backwards_motion "
            "function, the dimension of the single integrator velocity inputs (dxi) must be 2 ([x_dot;y_dot]). "
            "Recieved dimension 3.")):
        f(np.zeros((3, 1)), np.zeros((3, 1)))


def test_si_to_uni_mapping_caps_omega():
    dyn, states = T.create_si_to_uni_mapping()  # d 0.05, cap pi
    # heading 0: u = (0, 0.1) -> omega 0.1 / 0.05 = 2; u = (0, 1) -> 20, capped at pi
    np.testing.assert_allclose(dyn(np.array([[0, 0, 0.1], [0.1, 1, 0]]), np.zeros((3, 3))),
                               [[0, 0, 0.1], [2, PI, 0]], **TOL)
    np.testing.assert_allclose(states(col(1, 2, PI / 2)), col(1, 2.05), **TOL)
    T.create_si_to_uni_mapping(0.05, -1)  # the limit is never range-checked (sic)
    with pytest.raises(AssertionError, match=re.escape(
            "In the function create_si_to_uni_mapping, the maximum angular velocity command "
            "(angular_velocity_limit) must be an integer or float. Recieved type 'str'.")):
        T.create_si_to_uni_mapping(0.05, "fast")
    with pytest.raises(AssertionError, match=re.escape(
            "the number of single integrator velocity inputs must be equal to the number of current robot poses. "
            "Recieved a single integrator velocity input array of size 2 x 2 and current pose array of size 3 x 1.")):
        dyn(np.zeros((2, 2)), np.zeros((3, 1)))


def test_uni_to_si_dynamics():
    f = T.create_uni_to_si_dynamics()  # d 0.05
    # heading pi/2, v 0.1, omega 2: v e_fwd + d omega e_left = (0, 0.1) + 0.1 (-1, 0)
    np.testing.assert_allclose(f(col(0.1, 2), col(0, 0, PI / 2)), col(-0.1, 0.1), **TOL)
    # a non-array dxu: the reference's message reads an unassigned local
    with pytest.raises(UnboundLocalError, match="dxi"):
        f([[0.1], [2]], col(0, 0, 0))
    with pytest.raises(AssertionError, match=re.escape(
            "In the uni_to_si_dyn function created by the create_uni_to_si_dynamics function, the current robot "
            "poses (poses) must be a numpy array. Recieved type 'list'.")):
        f(col(0.1, 2), [0, 0, 0])


# -------------------------------------------------------------------- controllers

def test_si_position_controller():
    f = C.create_si_position_controller()  # gains 1, limit 0.15
    np.testing.assert_allclose(f(col(0, 0), col(0.1, 0)), col(0.1, 0), **TOL)
    # (0.3, 0.4) has norm 0.5 -> scaled by 0.15/0.5: (0.09, 0.12)
    np.testing.assert_allclose(f(col(0, 0), col(0.3, 0.4)), col(0.09, 0.12), **TOL)
    # the limit's type check reports the type of y_velocity_gain (sic)
    with pytest.raises(AssertionError, match=re.escape(
            "In the function create_si_position_controller, the velocity magnitude limit (y_velocity_gain) must "
            "be an integer or float. Recieved type 'int'.")):
        C.create_si_position_controller(1, 2, "fast")
    with pytest.raises(AssertionError, match=re.escape(
            "the y linear velocity gain (y_velocity_gain) must be positive. Recieved 0.")):
        C.create_si_position_controller(1, 0)
    with pytest.raises(AssertionError, match=re.escape(
            "must be equal to the number of robot goal points (positions). Recieved a single integrator current "
            "position input array of size 2 x 1 and desired position array of size 2 x 2.")):
        f(np.zeros((2, 1)), np.zeros((2, 2)))


def test_clf_unicycle_position_controller():
    f = C.create_clf_unicycle_position_controller()  # 0.8, 3
    # goal 1 ahead: v 0.8, omega 0; goal 1 to the left: v 0.8 cos(pi/2) ~ 0, omega 3 sin(pi/2)
    np.testing.assert_allclose(f(np.zeros((3, 2)), np.array([[1, 0], [0, 1]])), [[0.8, 0], [0, 3]], **TOL)
    with pytest.raises(AssertionError, match=re.escape(
            "In the function created by the create_clf_unicycle_position_controller function, the dimension of the "
            "robot goal positions (positions) must be 2 ([x_goal;y_goal]). Recieved dimension 3.")):
        f(np.zeros((3, 1)), np.zeros((3, 1)))


def test_clf_unicycle_pose_controller():
    f = C.create_clf_unicycle_pose_controller()  # 1, 2.7, 1; no wheel cap in V1
    # goal 0.1 to the left: e 0.1, theta = alpha = pi/2: v ~ 0, omega 2.7 pi / 2
    np.testing.assert_allclose(f(col(0, 0, 0), col(0, 0.1, 0)), col(0, 2.7 * PI / 2), rtol=0, atol=1e-9)
    # straight ahead alpha is exactly 0 and cos sin / alpha is 0/0: NaN, as in the reference
    with pytest.warns(RuntimeWarning):
        out = f(col(0, 0, 0), col(1, 0, 0))
    assert out[0, 0] == 1.0 and np.isnan(out[1, 0])


def test_hybrid_unicycle_pose_controller_is_stateless():
    f = C.create_hybrid_unicycle_pose_controller()  # pos err 0.05, eps 0.03, rot err 0.05
    # far: (1, 0) clamped to (0.15, 0) -> v 0.15 (gain 1)
    np.testing.assert_allclose(f(col(-1, 0, 0), col(0, 0, 0)), col(0.15, 0), **TOL)
    # on the point with heading error 1: turn at 2 * 1
    np.testing.assert_allclose(f(col(0, 0, 0), col(0, 0, 1.0)), col(0, 2.0), **TOL)
    # 0.025 away (> 0.05 - 0.03): flags start at ones on every call, so it approaches
    # again: offset (-0.025, 0) behind -> v -0.025, omega 2 pi (V2 would keep turning)
    np.testing.assert_allclose(f(col(0.025, 0, 0), col(0, 0, 1.0)), col(-0.025, 2 * PI), **TOL)
    with pytest.raises(IndexError):
        f(col(0, 0, 0), col(0, 0, 1.0), np.ones(1))  # a 1-D flag array has no shape[1]


def test_hybrid_flags_replaced_by_int_bug():
    # with a negative epsilon a turning robot can be farther than position_error; the
    # reference then sets the whole flag array to 1 and the next robot's lookup fails
    f = C.create_hybrid_unicycle_pose_controller(position_epsilon=-0.1)  # approach beyond 0.15
    states = np.array([[0.1, 0.5], [0, 0], [0, 0]])
    goals = np.array([[0, 0], [0, 0], [1.0, 0]])
    with pytest.raises(TypeError, match="'int' object is not subscriptable"):
        f(states, goals)
    out = f(states[:, :1], goals[:, :1])  # alone it just turns
    np.testing.assert_allclose(out, col(0, 2.0), **TOL)


def test_controllers_namespace():
    assert C.create_uni_to_si_dynamics is T.create_uni_to_si_dynamics and C.np is np


# -------------------------------------------------------------------------- graph

def test_fixed_laplacians_and_small_cases():
    assert G.cycle_GL(4).tolist() == [[2, -1, 0, -1], [-1, 2, -1, 0], [0, -1, 2, -1], [-1, 0, -1, 2]]
    assert G.cycle_GL(2).tolist() == [[2, -1], [-1, 2]]
    assert G.cycle_GL(1).tolist() == [[-1]]  # 2, then both wrap-around writes hit [0, 0]
    assert G.lineGL(1).tolist() == [[1]]
    assert G.lineGL(3).tolist() == [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]
    assert G.completeGL(2).tolist() == [[1, -1], [-1, 1]]
    with pytest.raises(AssertionError, match=re.escape(
            "In the cycle_GL function, the number of nodes (N) must be an integer. Recieved type 'float'.")):
        G.cycle_GL(3.0)
    with pytest.raises(AssertionError, match=re.escape(
            "In the lineGL function, number of nodes (N) must be positive. Recieved 0.")):
        G.lineGL(0)


def test_random_connected_gl_seeded():
    # seed 0: randint(i, size=(1, 1)) for i = 1..4 gives 0, 0, 1, 0 -> tree 1-0, 2-0, 3-1, 4-0;
    # permutation(6) of the free pairs (0,3) (1,2) (1,4) (2,3) (2,4) (3,4) picks (0,3), (1,4)
    np.random.seed(0)
    L = G.random_connectedGL(5, 2)
    assert L.tolist() == [[4, -1, -1, -1, -1], [-1, 3, 0, -1, -1], [-1, 0, 1, 0, 0],
                          [-1, -1, 0, 2, 0], [-1, -1, 0, 0, 2]]
    after = np.random.rand()
    np.random.seed(0)
    for i in range(1, 5):
        np.random.randint(i, size=(1, 1))
    np.random.permutation(6)
    assert np.random.rand() == after
    np.random.seed(0)
    tree = G.random_connectedGL(5, 0)  # e = 0: the tree alone, no permutation drawn
    assert tree.trace() == 8 and tree[0].tolist() == [3, -1, -1, 0, -1]
    after = np.random.rand()
    np.random.seed(0)
    for i in range(1, 5):
        np.random.randint(i, size=(1, 1))
    assert np.random.rand() == after
    with pytest.raises(AssertionError, match=re.escape(
            "In the random_connectedGL function, number of additional edges (e) must be greater than or equal "
            "to zero. Recieved -1.")):
        G.random_connectedGL(3, -1)


def test_random_gl_draws_even_for_zero_edges():
    np.random.seed(0)
    assert G.randomGL(4, 3).tolist() == [[2, 0, -1, -1], [0, 0, 0, 0], [-1, 0, 2, -1], [-1, 0, -1, 2]]
    np.random.seed(5)
    assert not G.randomGL(3, 0).any()
    after = np.random.rand()
    np.random.seed(5)
    np.random.permutation(3)
    assert np.random.rand() == after
    np.random.seed(5)
    assert np.trace(G.randomGL(3, -1)) == 4  # no checks: [:-1] keeps 2 of the 3 pairs


def test_topological_neighbors_zeroes_the_diagonal():
    L = G.completeGL(3)
    assert G.topological_neighbors(L, 1).tolist() == [0, 2]
    assert L[1, 1] == 0 and L[0, 0] == 2  # the reference writes through a row view (kept)
    with pytest.raises(IndexError, match="index 3 is out of bounds"):
        G.topological_neighbors(G.completeGL(3), 3)  # agent == N passes the check
    with pytest.raises(AssertionError, match=re.escape(
            "In the topological_neighbors function, the agent number (agent) must be an integer. "
            "Recieved type 'float'.")):
        G.topological_neighbors(L, 1.0)


def test_delta_disk_neighbors():
    poses = np.array([[0, 0.3, 0.5, 0], [0, 0, 0, 0.4], [0, 0, 0, 0]])
    assert G.delta_disk_neighbors(poses, 0, 0.4).tolist() == [1, 3]
    assert G.delta_disk_neighbors(poses, 2, 0.25).tolist() == [1]
    with pytest.raises(AssertionError, match=re.escape(
            "In the delta_disk_neighbors function, the agent number (agent) must be an integer. "
            "Recieved type 'int'.")):
        G.delta_disk_neighbors(poses, 1, "far")  # the radius's type check names the agent (sic)


# --------------------------------------------------------------------------- misc

def test_generate_initial_conditions_draw_order():
    np.random.seed(3)
    u = np.random.rand(6)
    heading = np.random.uniform(-PI, PI, 3)
    np.random.seed(3)
    poses = M.generate_initial_conditions(3, spacing=1e-9, width=2, height=1)
    np.testing.assert_array_equal(poses[0], (u[0::2] - 0.5) * 2)
    np.testing.assert_array_equal(poses[1], (u[1::2] - 0.5) * 1)
    np.testing.assert_array_equal(poses[2], heading)
    np.random.seed(3)
    big = M.generate_initial_conditions(10, 0.2, 2.5, 1.5)
    gaps = np.linalg.norm(big[:2, :, None] - big[:2, None, :], axis=0)[np.triu_indices(10, 1)]
    assert big.shape == (3, 10) and gaps.min() >= 0.2


def test_generate_initial_conditions_errors():
    with pytest.raises(ValueError, match=re.escape(
            "In the function generate_initial_conditions, Cannot fit 100 points with spacing 0.3 in a "
            "3m x 1.8m area. Max possible (approx): 60.")):
        M.generate_initial_conditions(100)
    np.random.seed(0)
    with pytest.raises(RuntimeError, match="Could not generate enough points with the given spacing."):
        M.generate_initial_conditions(55)  # 55 <= 60, but 200 candidates never fit them
    with pytest.raises(AssertionError, match=re.escape(
            "In the function generate_initial_conditions, the height of the area to place robots randomly "
            "(width) must be an integer or float. Recieved type 'str'.")):
        M.generate_initial_conditions(2, 0.3, 3, "tall")


def test_at_pose_and_at_position_return_index_tuples():
    states = np.array([[0, 0.04, 0.06, 0], [0, 0, 0, 0], [0, 0.2, 0, 2 * PI - 0.1]])
    done = M.at_pose(states, np.zeros((3, 4)))  # 0.05 m, 0.2 rad, inclusive
    assert isinstance(done, tuple) and len(done) == 1 and done[0].tolist() == [0, 1, 3]
    near = M.at_position(states, np.array([[0.02, 0.05, 0.1, 0], [0, 0, 0, 0.03]]))  # 0.02 m
    assert near[0].tolist() == [0, 1]
    with pytest.raises(AssertionError, match=re.escape(
            "In the at_pose function, the robot current state and checked pose inputs must be the same size "
            "(3xN, where N is the number of robots being checked). Recieved a state array of size 3 x 4 and "
            "checked pose array of size 3 x 2.")):
        M.at_pose(states, np.zeros((3, 2)))
    with pytest.raises(AssertionError, match=re.escape(
            "In the at_position function, the desired pose argument (poses) must be a numpy ndarray. "
            "Recieved type 'list'.")):
        M.at_position(states, [[0], [0]])


def test_rotation_matrix_batch_first():
    R = M.rotation_matrix(np.array([PI / 2, 0.0]))
    assert R.shape == (2, 3, 3)
    np.testing.assert_allclose(R[0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], **TOL)
    np.testing.assert_array_equal(R[1], np.eye(3))
    with pytest.raises(AttributeError):
        M.rotation_matrix(0.5)  # needs an array (theta.size)


class _V1Stand:
    """The V1 Robotarium attributes the plotting helpers read."""

    def __init__(self):
        self.figure, self.axes = plt.subplots(figsize=(6.4, 4.8), dpi=100)
        self.boundaries = [-1.6, -1, 3.2, 2]
        self.axes.set_xlim(-1.6, 1.6)
        self.axes.set_ylim(-1, 1)


def test_determine_marker_and_font_size():
    r = _V1Stand()
    try:
        # 640 x 480 px; default axes box x 80..576 px, y 52.8..422.4 px.
        # marker: data x = 3.2 sits at 80 + 1.5 * 496 = 824 px -> (824 * 0.1 / 3.2)^2
        assert M.determine_marker_size(r, 0.1) == pytest.approx(25.75 ** 2, rel=1e-12)
        # font: 369.6 px / 3.2 (the arena width, sic) * 0.1
        assert M.determine_font_size(r, 0.1) == pytest.approx(11.55, rel=1e-12)
    finally:
        plt.close(r.figure)


def test_calculate_global_distance_points():
    class Stand:
        distance_sensors_orientation = np.array([[-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
                                                 [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
                                                 [PI, PI / 2, PI / 4, 0.0, -PI / 4, -PI / 2, -PI]])

    poses = np.array([[0, 1], [0, 1], [0, PI / 2]])
    dist = -np.ones((7, 2))
    dist[3] = [0.45, 0.2]
    pts = M.calculate_global_distance_points(Stand, poses, dist)
    assert pts.shape == (2, 7, 2)  # not 3 x 7 x N as its docstring says
    # robot 0: front sensor at (0.05, 0) + 0.45 along x; robot 1 faces +y: (1, 1.05) + 0.2 y
    np.testing.assert_allclose(pts[:, 3, 0], [0.5, 0], **TOL)
    np.testing.assert_allclose(pts[:, 3, 1], [1, 1.25], **TOL)
    assert np.isnan(np.delete(pts, 3, axis=1)).all()


def test_misc_namespace():
    from numpy.typing import NDArray
    assert M.plt is plt and M.np is np and M.NDArray is NDArray
