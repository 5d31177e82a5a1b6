"""Graph Laplacians and neighbour queries (classic API, V1; same in 5ec16db and 8f00bdc).

A Laplacian is an ``N x N`` float64 array ``L = D - A``. The random generators
draw from numpy's global RNG exactly as the testbed's simulator does. Kept
from the reference on purpose: :func:`topological_neighbors` zeroes the
agent's diagonal entry of the Laplacian it is given (it writes through a
view), the index checks accept ``agent == N`` (then numpy's IndexError), and
:func:`randomGL` has no checks (a negative ``e`` drops that many edges from
the end of the draw). The namespace is ``np`` and the functions below.
"""

import numpy as np

_R = "Recieved"  # sic


def _check_nodes(fn: str, N: object) -> None:
    assert isinstance(N, int), (f"In the {fn} function, the number of nodes (N) must be an integer. "
                                f"{_R} type {type(N).__name__!r}.")
    assert N > 0, f"In the {fn} function, number of nodes (N) must be positive. {_R} {N!r}."


def _band(N: int) -> np.ndarray:
    off = np.ones(N - 1)
    return 2 * np.identity(N) - np.diag(off, 1) - np.diag(off, -1)


def cycle_GL(N: int) -> np.ndarray:
    """Laplacian of the cycle on ``N`` nodes (int > 0).

    For N = 1 the result is ``[[-1]]`` and for N = 2 ``[[2, -1], [-1, 2]]`` (the
    reference's arithmetic, kept).
    """
    _check_nodes("cycle_GL", N)
    laplacian = _band(N)
    laplacian[N - 1, 0] = laplacian[0, N - 1] = -1
    return laplacian


def lineGL(N: int) -> np.ndarray:
    """Laplacian of the path on ``N`` nodes (int > 0); N = 1 gives ``[[1]]``."""
    _check_nodes("lineGL", N)
    laplacian = _band(N)
    laplacian[0, 0] = laplacian[N - 1, N - 1] = 1
    return laplacian


def completeGL(N: int) -> np.ndarray:
    """Laplacian of the complete graph on ``N`` nodes (int > 0): ``N I - 1 1^T``."""
    _check_nodes("completeGL", N)
    return N * np.identity(N) - np.ones((N, N))


def _link(laplacian: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
    laplacian[rows, cols] = -1
    laplacian[cols, rows] = -1
    np.add.at(laplacian, (rows, rows), 1)
    np.add.at(laplacian, (cols, cols), 1)


def _extra_edges(laplacian: np.ndarray, e: int) -> np.ndarray:
    """Add ``e`` random non-edges (upper triangle, row-major) chosen by ``np.random.permutation``."""
    free_rows, free_cols = np.nonzero(np.triu(laplacian == 0, 1))
    chosen = np.random.permutation(len(free_rows))[:min(e, len(free_rows))]
    _link(laplacian, free_rows[chosen], free_cols[chosen])
    return laplacian


def random_connectedGL(v: int, e: int) -> np.ndarray:
    """Laplacian of a random connected graph: a random tree plus ``e`` extra edges.

    Node ``i = 1..v-1`` joins ``np.random.randint(i, size=(1, 1))``; then, if
    ``min(e, free) > 0``, ``np.random.permutation(free)`` picks the extra edges
    among the non-edges. ``v`` int > 0, ``e`` int >= 0.
    """
    where = "In the random_connectedGL function"
    assert isinstance(v, int), f"{where}, the number of verticies (v) must be an integer. {_R} type {type(v).__name__!r}."
    assert isinstance(e, int), (f"{where}, the number of additional edges (e) must be an integer. "
                                f"{_R} type {type(e).__name__!r}.")
    assert v > 0, f"{where}, number of verticies (v) must be positive. {_R} {v!r}."
    assert e >= 0, f"{where}, number of additional edges (e) must be greater than or equal to zero. {_R} {e!r}."
    laplacian = np.zeros((v, v))
    children = np.arange(1, v)
    parents = np.array([np.random.randint(i, size=(1, 1))[0, 0] for i in children], dtype=np.int64)
    _link(laplacian, children, parents)
    if min(e, int(np.count_nonzero(np.triu(laplacian == 0, 1)))) <= 0:
        return laplacian
    return _extra_edges(laplacian, e)


def randomGL(v: int, e: int) -> np.ndarray:
    """Laplacian of a random graph on ``v`` nodes with ``e`` edges (no checks).

    Always draws ``np.random.permutation(v (v - 1) / 2)`` and keeps the first
    ``min(e, v (v - 1) / 2)`` pairs of the upper triangle (row-major order).
    """
    return _extra_edges(np.zeros((v, v)), e)


def topological_neighbors(L: np.ndarray, agent: int) -> np.ndarray:
    """Indices (int64) of ``agent``'s neighbours: the nonzero off-diagonal entries of its row.

    Side effect kept from the reference: ``L[agent, agent]`` is set to 0.

    Args:
        L: N x N Laplacian (numpy array).
        agent: int, 0 <= agent <= N.
    """
    where = "In the topological_neighbors function"
    assert isinstance(L, np.ndarray), (f"{where}, the graph Laplacian (L) must be a numpy ndarray. "
                                       f"{_R} type {type(L).__name__!r}.")
    assert isinstance(agent, int), (f"{where}, the agent number (agent) must be an integer. "
                                    f"{_R} type {type(agent).__name__!r}.")
    assert agent >= 0, f"{where}, the agent number (agent) must be greater than or equal to zero. {_R} {agent!r}."
    assert agent <= L.shape[0], (f"{where}, the agent number (agent) must be within the dimension of the provided "
                                 f"Laplacian (L). {_R} agent number {agent!r} and Laplactian size "
                                 f"{L.shape[0]!r} by {L.shape[1]!r}.")
    L[agent, agent] = 0
    return np.flatnonzero(L[agent, :] != 0)


def delta_disk_neighbors(poses: np.ndarray, agent: int, delta: float) -> np.ndarray:
    """Indices (int64) of the robots within ``delta`` (m, inclusive) of ``agent``, itself excluded.

    Args:
        poses: 3 x N (x, y used, m).
        agent: int, 0 <= agent <= N.
        delta: int or float >= 0 (its type check's message names ``agent``, sic).
    """
    where = "In the delta_disk_neighbors function"
    assert isinstance(poses, np.ndarray), (f"{where}, the robot poses (poses) must be a numpy ndarray. "
                                           f"{_R} type {type(poses).__name__!r}.")
    agent_msg = f"{where}, the agent number (agent) must be an integer. {_R} type {type(agent).__name__!r}."
    assert isinstance(agent, int), agent_msg
    assert isinstance(delta, (int, float)), agent_msg
    assert agent >= 0, f"{where}, the agent number (agent) must be greater than or equal to zero. {_R} {agent!r}."
    assert delta >= 0, (f"{where}, the sensing/communication radius (delta) must be greater than or equal to "
                        f"zero. {_R} {delta!r}.")
    assert agent <= poses.shape[1], (f"{where}, the agent number (agent) must be within the dimension of the "
                                     f"provided poses. {_R} agent number {agent!r} and poses for "
                                     f"{poses.shape[1]!r} agents.")
    agents = np.arange(poses.shape[1])
    near = np.linalg.norm(poses[:2, :] - poses[:2, [agent]], axis=0) <= delta
    near[agent] = False
    return agents[near]
