"""Top-down rendering of a DP scene (matplotlib, created lazily on the first ``render``)."""

from __future__ import annotations

from collections import deque

import numpy as np

from dp_gym.vessel import Vessel


def hull_outline(L: float, B: float) -> np.ndarray:
    """Body-frame hull polygon (x forward, y starboard) [m], shape (n, 2): a pointed bow, square stern."""
    return np.array(
        [[0.5 * L, 0.0], [0.3 * L, 0.5 * B], [-0.5 * L, 0.5 * B], [-0.5 * L, -0.5 * B], [0.3 * L, -0.5 * B]]
    )


class Renderer:
    """Draws the hull (with heading), the reference, the watch circle and a trail.

    North (x) is up and East (y) to the right, as on a DP console. Returns an RGB array (H, W, 3).
    """

    def __init__(self, vessel: Vessel, watch_radius: float, human: bool = False, trail: int = 600) -> None:
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self._plt = plt
        self.human = human
        self.vessel = vessel
        self.watch_radius = watch_radius
        self.trail: deque[tuple[float, float]] = deque(maxlen=trail)
        self.fig, self.ax = plt.subplots(figsize=(5, 5), dpi=100)
        self.outline = hull_outline(vessel.L, vessel.L / 4.5)

    def clear(self) -> None:
        self.trail.clear()

    def draw(self, eta: np.ndarray, eta_d: np.ndarray, y: np.ndarray) -> np.ndarray:
        ax = self.ax
        ax.clear()
        self.trail.append((float(eta[0]), float(eta[1])))
        c, s = np.cos(eta[2]), np.sin(eta[2])
        R = np.array([[c, -s], [s, c]])
        hull = self.outline @ R.T + eta[:2]
        # plot East (y) horizontally, North (x) vertically
        ax.fill(hull[:, 1], hull[:, 0], color="tab:blue", alpha=0.6, label="vessel")
        bow = eta[:2] + R @ np.array([0.7 * self.vessel.L, 0.0])
        ax.plot([eta[1], bow[1]], [eta[0], bow[0]], color="tab:blue", lw=1)
        tr = np.array(self.trail)
        ax.plot(tr[:, 1], tr[:, 0], color="tab:gray", lw=0.8, label="trail")
        ax.plot(eta_d[1], eta_d[0], marker="x", color="tab:red", ms=10, label="reference")
        ref_dir = eta_d[:2] + 0.4 * self.vessel.L * np.array([np.cos(eta_d[2]), np.sin(eta_d[2])])
        ax.plot([eta_d[1], ref_dir[1]], [eta_d[0], ref_dir[0]], color="tab:red", lw=1)
        ax.plot(y[1], y[0], marker=".", color="tab:green", ms=6, label="DGPS fix")
        th = np.linspace(0.0, 2.0 * np.pi, 120)
        ax.plot(eta_d[1] + self.watch_radius * np.sin(th), eta_d[0] + self.watch_radius * np.cos(th),
                color="tab:orange", ls="--", lw=1, label="watch circle")
        span = max(self.watch_radius, 0.8 * self.vessel.L) * 1.3
        ax.set_xlim(eta_d[1] - span, eta_d[1] + span)
        ax.set_ylim(eta_d[0] - span, eta_d[0] + span)
        ax.set_aspect("equal")
        ax.set_xlabel("East y [m]")
        ax.set_ylabel("North x [m]")
        ax.legend(loc="upper right", fontsize=7)
        self.fig.canvas.draw()
        frame = np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()
        if self.human:
            self._plt.pause(0.001)
        return frame

    def close(self) -> None:
        self._plt.close(self.fig)
