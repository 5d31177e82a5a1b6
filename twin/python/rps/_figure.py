"""The script's matplotlib figure: the robots drawn on it, and its artists
sent to the twin so the video shows them on the arena, as the testbed's
projector does.

The twin draws the robots itself; here they are simple patches (marked with
the gid ``twin-robot``) so that a script that saves its figure sees them.
What the script drew goes to the twin as a transparent PNG of the axes'
data limits, whenever the figure has changed and at most every
:data:`SEND_EVERY` iterations.
"""

from __future__ import annotations

import io
from typing import Optional

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from rps._link import Link

ROBOT_GID = "twin-robot"

#: Iterations between two figures sent to the twin (10 Hz at 0.033 s).
SEND_EVERY = 3

#: Resolution of the images sent (dots per inch of the figure).
SEND_DPI = 80


class RobotPatches:
    """One disc and heading line per robot, on ``axes``."""

    def __init__(self, axes: Axes, poses: np.ndarray, diameter: float) -> None:
        self._discs: list[Circle] = []
        self._headings: list[Line2D] = []
        self._radius = diameter / 2
        for i in range(poses.shape[1]):
            disc = Circle((poses[0, i], poses[1, i]), self._radius, facecolor="#FFD700", edgecolor="k", zorder=2)
            disc.set_gid(ROBOT_GID)
            axes.add_patch(disc)
            (line,) = axes.plot([], [], color="k", linewidth=1.5, zorder=3)
            line.set_gid(ROBOT_GID)
            self._discs.append(disc)
            self._headings.append(line)
        self.update(poses)

    def update(self, poses: np.ndarray) -> None:
        """Moves the patches to ``poses`` (3 x N)."""
        for i, (disc, line) in enumerate(zip(self._discs, self._headings)):
            x, y, th = poses[0, i], poses[1, i], poses[2, i]
            disc.set_center((x, y))
            line.set_data([x, x + self._radius * np.cos(th)], [y, y + self._radius * np.sin(th)])


class FigureLink:
    """Sends ``figure``'s drawing (robots left out) to the twin."""

    def __init__(self, figure: Figure, axes: Axes) -> None:
        self._figure = figure
        self._axes = axes
        self._last_sent: Optional[int] = None
        self._dirty = True

    def note_changes(self) -> None:
        """Remembers whether the script changed the figure since the last
        call; call it before the package moves its own robot patches, and
        :meth:`settle` after."""
        self._dirty |= bool(self._figure.stale)

    def settle(self) -> None:
        """Marks the figure clean after the package's own changes."""
        self._axes.stale = False
        self._figure.stale = False

    def maybe_send(self, iteration: int, force: bool = False) -> bool:
        """Sends the figure if the script changed it since it was last sent
        and :data:`SEND_EVERY` iterations have passed (or ``force``)."""
        self.note_changes()
        if not self._dirty:
            return False
        if not force and self._last_sent is not None and iteration - self._last_sent < SEND_EVERY:
            return False
        png = self.render()
        if png is None:
            return False
        x0, x1 = self._axes.get_xlim()
        y0, y1 = self._axes.get_ylim()
        Link.get().figure(iteration, (float(x0), float(x1), float(y0), float(y1)), png)
        self._last_sent = iteration
        self._dirty = False
        return True

    def render(self) -> Optional[bytes]:
        """The axes' content as a transparent PNG, robots hidden."""
        fig, ax = self._figure, self._axes
        hidden = [a for a in ax.get_children() if a.get_gid() == ROBOT_GID and a.get_visible()]
        face = (fig.get_facecolor(), ax.get_facecolor())
        try:
            for a in hidden:
                a.set_visible(False)
            fig.patch.set_alpha(0.0)
            ax.patch.set_alpha(0.0)
            fig.canvas.draw()
            bbox = ax.get_window_extent().transformed(fig.dpi_scale_trans.inverted())
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=SEND_DPI, transparent=True, bbox_inches=bbox, pad_inches=0)
            return buf.getvalue()
        except Exception:  # a figure a script broke is not the twin's concern
            return None
        finally:
            for a in hidden:
                a.set_visible(True)
            fig.set_facecolor(face[0])
            ax.set_facecolor(face[1])
            self.settle()
