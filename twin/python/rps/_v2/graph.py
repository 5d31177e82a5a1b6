"""Graph Laplacians and neighbour queries (API generation V2).

A Laplacian is an ``n x n`` float64 array ``L = D - A`` of an undirected,
unweighted graph. The random generators draw from numpy's global RNG
(``np.random``) exactly as the testbed's simulator does, so the same seed gives
the same graph. The star-import namespace is the reference's: ``np`` and the
functions below.
"""

import numpy as np


def _add_edges(laplacian: np.ndarray, edges: np.ndarray) -> None:
    """Add the undirected edges ``edges`` (k x 2 node indices) to ``laplacian``."""
    i, j = edges[:, 0], edges[:, 1]
    laplacian[i, j] = -1
    laplacian[j, i] = -1
    np.add.at(laplacian, (i, i), 1)
    np.add.at(laplacian, (j, j), 1)


def completeGL(n: int) -> np.ndarray:
    """Laplacian of the complete graph on ``n`` nodes (int > 0): ``n I - 1 1^T``."""
    assert isinstance(n, int) and n > 0, "n must be a positive integer."
    return n * np.eye(n) - np.ones((n, n))


def _ring(n: int) -> np.ndarray:
    off = np.ones(n - 1)
    return 2 * np.eye(n) - np.diag(off, 1) - np.diag(off, -1)


def cycleGL(n: int) -> np.ndarray:
    """Laplacian of the cycle ``0-1-...-(n-1)-0`` (``n`` an int >= 3): 2 on the diagonal."""
    assert isinstance(n, int) and n >= 3, "n must be an integer >= 3."
    laplacian = _ring(n)
    laplacian[0, n - 1] = laplacian[n - 1, 0] = -1
    return laplacian


def lineGL(n: int) -> np.ndarray:
    """Laplacian of the path ``0-1-...-(n-1)`` (``n`` an int >= 2); end nodes have degree 1."""
    assert isinstance(n, int) and n >= 2, "n must be an integer >= 2."
    laplacian = _ring(n)
    laplacian[0, 0] = laplacian[n - 1, n - 1] = 1
    return laplacian


def _check_v_e(v: int, e: int) -> None:
    assert isinstance(v, int) and v > 0, "v must be a positive integer."
    assert isinstance(e, int) and e >= 0, "e must be a non-negative integer."


def _pick(laplacian: np.ndarray, candidates: np.ndarray, e: int) -> np.ndarray:
    """Add ``min(e, len(candidates))`` of ``candidates`` (shuffled in place first)."""
    count = min(e, len(candidates))
    if count > 0:
        np.random.shuffle(candidates)
        _add_edges(laplacian, candidates[:count])
    return laplacian


def random_connectedGL(v: int, e: int) -> np.ndarray:
    """Laplacian of a random connected graph on ``v`` nodes with ``v - 1 + min(e, free)`` edges.

    A random tree first (node ``i = 1..v-1`` joins ``np.random.randint(0, i)``),
    then ``e`` (int >= 0) extra edges drawn without replacement from the
    non-edges (upper triangle, row-major order) by ``np.random.shuffle``.
    """
    _check_v_e(v, e)
    laplacian = np.zeros((v, v))
    parents = np.array([np.random.randint(0, i) for i in range(1, v)], dtype=np.int64)
    if v > 1:
        _add_edges(laplacian, np.column_stack((np.arange(1, v), parents)))
    return _pick(laplacian, np.argwhere(np.triu(laplacian == 0, 1)), e)


def randomGL(v: int, e: int) -> np.ndarray:
    """Laplacian of a random graph on ``v`` nodes with ``min(e, v (v - 1) / 2)`` edges.

    The edges are drawn uniformly without replacement (``np.random.shuffle`` of
    the upper-triangle pairs); the graph may be disconnected.
    """
    _check_v_e(v, e)
    laplacian = np.zeros((v, v))
    return _pick(laplacian, np.argwhere(np.triu(np.ones((v, v)), 1)), e)


def delta_disk_neighbors(poses: np.ndarray, agent: int, delta: float) -> np.ndarray:
    """Indices (int64, ascending) of the robots within ``delta`` of ``agent``, itself excluded.

    Args:
        poses: 2 x N or 3 x N (only rows x, y are used, m).
        agent: 0-based index, 0 <= agent < N.
        delta: radius (m); a neighbour at exactly ``delta`` counts.
    """
    n = poses.shape[1]
    assert 0 <= agent < n, f"agent ({agent}) must be between 0 and {n - 1}."
    others = np.concatenate((np.arange(agent), np.arange(agent + 1, n)))
    if len(others) == 0:
        return np.array([], dtype=int)
    distances = np.linalg.norm(poses[:2, others] - poses[:2, agent:agent + 1], axis=0)
    return others[distances <= delta]


def topological_neighbors(L: np.ndarray, agent: int) -> np.ndarray:
    """Indices (int64, ascending) of ``agent``'s neighbours: nonzero off-diagonal entries of its row.

    Args:
        L: N x N Laplacian (not modified).
        agent: 0-based index, 0 <= agent < N.
    """
    n = L.shape[0]
    assert 0 <= agent < n, f"agent ({agent}) must be between 0 and {n - 1}."
    row = np.array(L[agent, :], copy=True)
    row[agent] = 0
    return np.flatnonzero(row != 0)
