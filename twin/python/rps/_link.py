"""The link to the twin: one Unix stream socket, length-prefixed messages.

The wire format is documented in ``docs/script-link.md``. Inside ``twin run``
the socket is inherited as the descriptor named by ``TWIN_LINK_FD``; outside
it (a plain ``python script.py``, or tests) the first use starts
``twin link`` (``TWIN_BIN``, default ``twin`` on ``PATH``) with a socket pair.
"""

from __future__ import annotations

import atexit
import json
import os
import platform
import shutil
import socket
import struct
import subprocess
import sys
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from rps._api import API

PROTOCOL_VERSION = 1

# Child -> twin.
HELLO, INIT, STEP, BARRIER, QP, VERDICT, FIGURE, BYE = range(1, 9)
# Twin -> child.
WELCOME, READY, OBS, BARRIER_RESULT, QP_RESULT, VERDICT_TEXT = 0x81, 0x82, 0x83, 0x84, 0x85, 0x86
END, ERROR = 0x8E, 0x8F

#: Solve outcomes of BARRIER_RESULT and QP_RESULT.
SOLVED, INFEASIBLE, FAILED, INVALID = 0, 1, 2, 3

_STEP_HEAD = struct.Struct("<IBQBI")
_OBS_HEAD = struct.Struct("<QdIB")


class TwinError(RuntimeError):
    """The twin refused a request (for example more robots than it runs)."""


@dataclass
class Observation:
    """What the twin reports at the start of a step."""

    #: The twin's index of the coming step.
    step: int
    #: Simulated time (s).
    time_s: float
    #: The camera's view of the robots, 3 x N ``[x; y; theta]`` (m, rad).
    poses: NDArray[np.float64]
    #: True forward and angular speeds over the last step, 2 x N (m/s, rad/s).
    speeds: NDArray[np.float64]
    #: Distance readings, 7 x N (m; -1 where nothing was seen), or None.
    distances: Optional[NDArray[np.float64]]


class Link:
    """The process-wide connection to the twin (see :meth:`get`)."""

    _instance: Optional["Link"] = None

    def __init__(self, sock: socket.socket, process: Optional[subprocess.Popen[bytes]] = None) -> None:
        self._sock = sock
        self._buf = bytearray()
        self._process = process
        self._iteration = 0
        self._failure: Optional[str] = None
        self.debug_called = False
        self.welcome: dict[str, Any] = {}
        self._closed = False

    @classmethod
    def get(cls) -> "Link":
        """The link of this process, connected on first use."""
        if cls._instance is None:
            cls._instance = cls._connect()
            cls._instance._hello()
            atexit.register(cls._instance._at_exit)
            previous = sys.excepthook

            def hook(kind: type[BaseException], value: BaseException, tb: Any) -> None:
                if cls._instance is not None:
                    cls._instance._failure = f"{kind.__name__}: {value}"
                previous(kind, value, tb)

            sys.excepthook = hook
        return cls._instance

    @staticmethod
    def _connect() -> "Link":
        fd = os.environ.get("TWIN_LINK_FD")
        if fd is not None:
            return Link(socket.socket(fileno=int(fd)))
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        binary = os.environ.get("TWIN_BIN") or shutil.which("twin")
        if binary is None:
            raise TwinError(
                "this script needs the twin: run it with `twin run script.py`, or put the "
                "twin binary on PATH (or name it in TWIN_BIN)"
            )
        args = [binary, "link", "--fd", str(theirs.fileno()), "--rps-api", API]
        seed = os.environ.get("TWIN_SEED")
        if seed is not None:
            args += ["--seed", seed]
        process = subprocess.Popen(args, pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL)
        theirs.close()
        return Link(ours, process)

    # -- framing ---------------------------------------------------------

    def _send(self, kind: int, payload: bytes) -> None:
        self._sock.sendall(struct.pack("<IB", len(payload) + 1, kind) + payload)

    def _send_json(self, kind: int, value: dict[str, Any]) -> None:
        self._send(kind, json.dumps(value).encode())

    def _recv_exact(self, n: int) -> bytes:
        # One read usually brings a whole message (and its length).
        buf = self._buf
        while len(buf) < n:
            more = self._sock.recv(max(65536, n - len(buf)))
            if not more:
                raise ConnectionError("the twin closed the link")
            buf += more
        data = bytes(buf[:n])
        del buf[:n]
        return data

    def _recv(self, want: int) -> bytes:
        """The payload of the next message, which must be of kind ``want``;
        ERROR raises :class:`TwinError`, END ends the script."""
        (length,) = struct.unpack("<I", self._recv_exact(4))
        message = self._recv_exact(length)
        kind, payload = message[0], message[1:]
        if kind == want:
            return payload
        if kind == ERROR:
            raise TwinError(json.loads(payload)["message"])
        if kind == END:
            end = json.loads(payload)
            self._closed = True
            sys.stderr.write(f"twin: {end['message']}\n")
            sys.stderr.flush()
            os._exit(3)
        raise ConnectionError(f"unexpected message 0x{kind:02x} from the twin (wanted 0x{want:02x})")

    # -- messages --------------------------------------------------------

    def _hello(self) -> None:
        self._send_json(
            HELLO,
            {
                "protocol": PROTOCOL_VERSION,
                "api": API,
                "package": "twin-rps 0.1.0",
                "python": platform.python_version(),
            },
        )
        self.welcome = json.loads(self._recv(WELCOME))

    def init(
        self,
        number_of_robots: int,
        poses: NDArray[np.floating],
        initial_conditions: NDArray[np.floating],
        initialize: bool,
        use_distance_sensors: bool,
        obstacles: Optional[NDArray[np.floating]],
        show_figure: bool,
        sim_in_real_time: bool,
    ) -> Observation:
        """Places ``number_of_robots`` robots at ``poses`` (3 x N); returns the
        first observation."""
        segments: list[list[list[float]]] = []
        if obstacles is not None and np.size(obstacles) > 0:
            obs = np.asarray(obstacles, dtype=float)
            for k in range(obs.shape[0]):
                if np.all(np.isfinite(obs[k])):
                    segments.append([[float(obs[k, 0, 0]), float(obs[k, 0, 1])], [float(obs[k, 1, 0]), float(obs[k, 1, 1])]])
        ic = np.asarray(initial_conditions, dtype=float)
        self._send_json(
            INIT,
            {
                "number_of_robots": int(number_of_robots),
                "poses": np.asarray(poses, dtype=float).T.tolist(),
                "initial_conditions": ic.T.tolist() if ic.size else [],
                "initialize": bool(initialize),
                "use_distance_sensors": bool(use_distance_sensors),
                "obstacles": segments,
                "show_figure": bool(show_figure),
                "sim_in_real_time": bool(sim_in_real_time),
            },
        )
        self._recv(READY)
        return self._observation()

    def step(self, velocities: NDArray[np.floating], initializing: bool) -> Observation:
        """Sends one step's commands (2 x N, ``[v; omega]``); returns the next
        observation."""
        self._iteration += 1
        v = np.ascontiguousarray(np.asarray(velocities, dtype="<f8").T)
        n = v.shape[0]
        body = _STEP_HEAD.pack(1 + 8 + 1 + 4 + 16 * n, STEP, self._iteration, 1 if initializing else 0, n)
        self._sock.sendall(body + v.tobytes())
        return self._observation()

    def _observation(self) -> Observation:
        payload = self._recv(OBS)
        step, time_s, n, flags = _OBS_HEAD.unpack_from(payload)
        at = _OBS_HEAD.size
        robots = np.frombuffer(payload, dtype="<f8", count=5 * n, offset=at).reshape(n, 5)
        distances = None
        if flags & 1:
            distances = np.frombuffer(payload, dtype="<f8", count=7 * n, offset=at + 40 * n).reshape(n, 7).T.copy()
        return Observation(step, time_s, robots[:, :3].T.copy(), robots[:, 3:].T.copy(), distances)

    def barrier(
        self,
        points: NDArray[np.floating],
        nominal: NDArray[np.floating],
        safety_radius: float,
        gain: float,
        boundary: Optional[NDArray[np.floating]],
        faces: Optional[NDArray[np.floating]],
    ) -> tuple[int, NDArray[np.float64]]:
        """Solves the rps single-integrator barrier QP for points (2 x N)
        and nominal velocities (2 x N): pair rows ``gamma h^3``, walls
        ``0.4 gamma m^3`` when ``boundary`` is given, the octagon faces
        ``faces`` (8 offsets) when given. Returns (status, 2 x N)."""
        p = np.asarray(points, dtype="<f8")
        u = np.asarray(nominal, dtype="<f8")
        n = p.shape[1]
        flags = (1 if boundary is not None else 0) | (2 if faces is not None else 0)
        b = np.zeros(4) if boundary is None else np.asarray(boundary, dtype="<f8").reshape(4)
        f = np.zeros(8) if faces is None else np.asarray(faces, dtype="<f8").reshape(8)
        head = struct.pack("<Bdd", flags, float(safety_radius), float(gain))
        body = head + b.astype("<f8").tobytes() + f.astype("<f8").tobytes() + struct.pack("<I", n)
        body += np.ascontiguousarray(p.T).tobytes() + np.ascontiguousarray(u.T).tobytes()
        self._send(BARRIER, body)
        payload = self._recv(BARRIER_RESULT)
        status, m = struct.unpack_from("<BI", payload)
        x = np.frombuffer(payload, dtype="<f8", count=2 * m, offset=5).reshape(m, 2).T.copy()
        return status, x

    def qp(
        self,
        h: Optional[NDArray[np.floating]],
        f: NDArray[np.floating],
        a: NDArray[np.floating],
        b: NDArray[np.floating],
    ) -> tuple[int, NDArray[np.float64]]:
        """Solves ``min 1/2 x^T H x + f^T x`` s.t. ``A x <= b`` (``H`` None:
        the identity). Returns (status, x)."""
        f = np.asarray(f, dtype="<f8").reshape(-1)
        n = f.size
        a = np.asarray(a, dtype="<f8").reshape(-1, n) if np.size(a) else np.zeros((0, n))
        b = np.asarray(b, dtype="<f8").reshape(-1)
        body = struct.pack("<BII", 1 if h is None else 0, n, b.size)
        if h is not None:
            body += np.ascontiguousarray(np.asarray(h, dtype="<f8").reshape(n, n)).tobytes()
        body += f.tobytes() + np.ascontiguousarray(a).tobytes() + b.tobytes()
        self._send(QP, body)
        payload = self._recv(QP_RESULT)
        status, m = struct.unpack_from("<BI", payload)
        return status, np.frombuffer(payload, dtype="<f8", count=m, offset=5).copy()

    def verdict(self) -> dict[str, Any]:
        """The testbed's verdict on the run so far, from the twin's checks."""
        self.debug_called = True
        self._send_json(VERDICT, {})
        return json.loads(self._recv(VERDICT_TEXT))

    def figure(self, iteration: int, extent: tuple[float, float, float, float], png: bytes) -> None:
        """Sends the script's figure (a PNG of the arena ``extent``)."""
        self._send(FIGURE, struct.pack("<Q4d", iteration, *extent) + png)

    def _at_exit(self) -> None:
        if self._closed:
            return
        self._closed = True
        reason = "exception" if self._failure else "exit"
        try:
            self._send_json(BYE, {"reason": reason, "message": self._failure or "", "debug_called": self.debug_called})
            self._sock.shutdown(socket.SHUT_WR)
        except OSError:
            pass
        if self._process is not None:
            try:
                self._process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self._process.kill()
