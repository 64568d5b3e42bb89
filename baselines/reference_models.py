"""Reference models: smooth ``eta_d, eta_d_dot, eta_d_ddot`` (earth frame, SI) from set-points ``r``.

* :class:`LowPass2` — the paper's (Section V-A): three decoupled 2nd-order low-pass filters
  ``eta_d_ddot + 2 zeta omega eta_d_dot + omega^2 eta_d = omega^2 r`` with ``zeta = 1``,
  ``omega = 0.5 rad/s`` (physical). Discretised exactly (zero-order hold on ``r``). A set-point step
  makes ``eta_d_ddot`` jump by ``omega^2 * step`` (0.25 m/s^2 per metre at 0.5 rad/s), which asks
  for forces far beyond any thruster (paper-notes "Forces and actuators").
* :class:`Smooth3` — for thrust-limited use: the 3rd-order filter of Fossen's textbooks,
  ``eta_d''' + (2 zeta + 1) omega eta_d'' + (2 zeta + 1) omega^2 eta_d' + omega^3 eta_d = omega^3 r``,
  with the acceleration clipped to ``a_max`` and the velocity to ``v_max`` per DOF (when the velocity
  is at its limit the reported acceleration is zero, so the triple stays consistent). Integrated with
  ``substeps`` semi-implicit Euler steps per sample. ``eta_d_ddot`` is bounded and starts from zero at a
  set-point step (jerk-limited); it is continuous except where the velocity limit engages (the acceleration
  then drops to zero within one substep).

Both models are pure functions of an explicit state ``(N, 9) = [eta_d, eta_d_dot, eta_d_ddot]`` so a
policy can carry them in its SB3 ``state`` array. Heading set-points are moved to the branch nearest the
current ``psi_d`` before filtering (shortest turn), so a set-point given modulo 2 pi never commands a
full turn.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import scipy.linalg

from dp_gym.observer import unwrap_to
from dp_gym.vessel import Vessel

KINDS = ("lowpass2", "smooth3")
STATE_DIM = 9


@dataclass(frozen=True)
class LowPass2Config:
    """Paper reference model: natural frequency ``omega`` [rad/s] and damping ratio ``zeta`` [-]."""

    omega: float = 0.5
    zeta: float = 1.0

    def __post_init__(self) -> None:
        for name in ("omega", "zeta"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0.0:
                raise ValueError(f"lowpass2 {name} must be finite and > 0, got {v}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True, eq=False)
class Smooth3Config:
    """3rd-order reference model with limits.

    Attributes:
        omega: bandwidth [rad/s] (our choice 0.1 rad/s: a 5 m step takes about a minute).
        zeta: damping ratio [-].
        v_max: velocity limits [m/s, m/s, rad/s].
        a_max: acceleration limits [m/s^2, m/s^2, rad/s^2]; ``None`` derives them from the vessel as
            ``accel_fraction * tau_max_i / M_ii`` (SI), leaving the rest of the thrust for feedback,
            damping and mooring.
        accel_fraction: share of the thrust limit the feedforward may use when ``a_max`` is None.
        substeps: Euler substeps per sample.
    """

    omega: float = 0.1
    zeta: float = 1.0
    v_max: np.ndarray = field(default_factory=lambda: np.array([0.5, 0.5, np.radians(2.0)]))
    a_max: np.ndarray | None = None
    accel_fraction: float = 0.25
    substeps: int = 10

    def __post_init__(self) -> None:
        s = object.__setattr__
        for name in ("omega", "zeta", "accel_fraction"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0.0:
                raise ValueError(f"smooth3 {name} must be finite and > 0, got {v}")
            s(self, name, v)
        vm = np.asarray(self.v_max, dtype=np.float64)
        if vm.shape != (3,) or not np.all(np.isfinite(vm)) or np.any(vm <= 0):
            raise ValueError(f"smooth3 v_max must be 3 positive numbers, got {self.v_max!r}")
        s(self, "v_max", vm)
        if self.a_max is not None:
            am = np.asarray(self.a_max, dtype=np.float64)
            if am.shape != (3,) or not np.all(np.isfinite(am)) or np.any(am <= 0):
                raise ValueError(f"smooth3 a_max must be 3 positive numbers or None, got {self.a_max!r}")
            s(self, "a_max", am)
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"smooth3 substeps must be a positive integer, got {self.substeps}")
        s(self, "substeps", int(self.substeps))

    def resolved_a_max(self, vessel: Vessel) -> np.ndarray:
        """Acceleration limits [m/s^2, m/s^2, rad/s^2] for ``vessel``."""
        if self.a_max is not None:
            return self.a_max.copy()
        return self.accel_fraction * vessel.tau_max / np.diag(vessel.M)

    def to_dict(self) -> dict[str, object]:
        d: dict[str, object] = {
            "omega": self.omega,
            "zeta": self.zeta,
            "v_max": self.v_max.tolist(),
            "accel_fraction": self.accel_fraction,
            "substeps": self.substeps,
        }
        if self.a_max is not None:
            d["a_max"] = self.a_max.tolist()
        return d


def init_state(eta0: np.ndarray) -> np.ndarray:
    """Reference state (N, 9) at rest at ``eta0`` (N, 3) or (3,) [m, m, rad]."""
    eta0 = np.atleast_2d(np.asarray(eta0, dtype=np.float64))
    out = np.zeros((*eta0.shape[:-1], STATE_DIM))
    out[..., :3] = eta0
    return out


class LowPass2:
    """The paper's three 2nd-order low-pass filters, exact ZOH discretisation for step ``dt`` [s]."""

    kind = "lowpass2"

    def __init__(self, config: LowPass2Config | None = None, dt: float = 0.1) -> None:
        self.config = config or LowPass2Config()
        self.dt = float(dt)
        w, z = self.config.omega, self.config.zeta
        A = np.array([[0.0, 1.0], [-(w**2), -2.0 * z * w]])
        Bc = np.array([0.0, w**2])
        aug = np.zeros((3, 3))
        aug[:2, :2] = A
        aug[:2, 2] = Bc
        E = scipy.linalg.expm(aug * self.dt)
        self._Phi = E[:2, :2]
        self._Gam = E[:2, 2]

    def step(self, state: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Outputs at the current sample for set-point ``r`` (N, 3) and the state one ``dt`` later.

        Returns ``(eta_d, eta_d_dot, eta_d_ddot, next_state)`` [SI], each (N, 3) and (N, 9).
        """
        w, z = self.config.omega, self.config.zeta
        eta, v = state[..., 0:3], state[..., 3:6]
        r = np.array(r, dtype=np.float64)
        r[..., 2] = unwrap_to(r[..., 2], eta[..., 2])
        acc = w**2 * (r - eta) - 2.0 * z * w * v
        nxt = np.empty_like(state)
        nxt[..., 0:3] = self._Phi[0, 0] * eta + self._Phi[0, 1] * v + self._Gam[0] * r
        nxt[..., 3:6] = self._Phi[1, 0] * eta + self._Phi[1, 1] * v + self._Gam[1] * r
        nxt[..., 6:9] = acc
        return eta.copy(), v.copy(), acc, nxt


@numba.njit(cache=True)
def _smooth3_substeps(eta, v, a, r, v_max, a_max, k1, k2, k3, h, n):
    """In place: ``n`` semi-implicit Euler substeps of the limited 3rd-order filter, rows (N, 3)."""
    for i in range(eta.shape[0]):
        for j in range(3):
            e, vv, aa, rr = eta[i, j], v[i, j], a[i, j], r[i, j]
            for _ in range(n):
                jerk = k3 * (rr - e) - k2 * vv - k1 * aa
                aa = min(max(aa + h * jerk, -a_max[j]), a_max[j])
                v_new = vv + h * aa
                if abs(v_new) >= v_max[j]:  # velocity limit: hold it, no acceleration beyond it
                    v_new = min(max(v_new, -v_max[j]), v_max[j])
                    if aa * v_new > 0.0:
                        aa = 0.0
                e += 0.5 * h * (vv + v_new)
                vv = v_new
            eta[i, j], v[i, j], a[i, j] = e, vv, aa


class Smooth3:
    """3rd-order reference filter with velocity and acceleration limits (see module doc)."""

    kind = "smooth3"

    def __init__(self, config: Smooth3Config | None = None, dt: float = 0.1, vessel: Vessel | None = None) -> None:
        self.config = config or Smooth3Config()
        self.dt = float(dt)
        if self.config.a_max is None and vessel is None:
            raise ValueError("Smooth3 needs a vessel to derive a_max (or give a_max explicitly)")
        self.a_max = self.config.resolved_a_max(vessel) if self.config.a_max is None else self.config.a_max.copy()
        self.v_max = self.config.v_max.copy()

    def step(self, state: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Outputs at the current sample (the state itself) and the state one ``dt`` later (see LowPass2)."""
        c = self.config
        w, z = c.omega, c.zeta
        k3, k2, k1 = w**3, (2.0 * z + 1.0) * w**2, (2.0 * z + 1.0) * w
        eta, v, a = state[..., 0:3].copy(), state[..., 3:6].copy(), state[..., 6:9].copy()
        out = (eta.copy(), v.copy(), a.copy())
        r = np.array(r, dtype=np.float64)
        r[..., 2] = unwrap_to(r[..., 2], eta[..., 2])
        eta2 = np.ascontiguousarray(eta.reshape(-1, 3))
        v2 = np.ascontiguousarray(v.reshape(-1, 3))
        a2 = np.ascontiguousarray(a.reshape(-1, 3))
        _smooth3_substeps(eta2, v2, a2, np.ascontiguousarray(r.reshape(-1, 3)), self.v_max, self.a_max,
                          k1, k2, k3, self.dt / c.substeps, c.substeps)
        eta, v, a = eta2.reshape(eta.shape), v2.reshape(v.shape), a2.reshape(a.shape)
        nxt = np.concatenate([eta, v, a], axis=-1)
        return out[0], out[1], out[2], nxt


def make_reference_model(
    kind: str,
    dt: float,
    vessel: Vessel | None = None,
    lowpass2: LowPass2Config | None = None,
    smooth3: Smooth3Config | None = None,
) -> LowPass2 | Smooth3:
    """Build the reference model ``kind`` (``"lowpass2"`` or ``"smooth3"``) for sample time ``dt`` [s]."""
    if kind == "lowpass2":
        return LowPass2(lowpass2, dt)
    if kind == "smooth3":
        return Smooth3(smooth3, dt, vessel)
    raise ValueError(f"unknown reference model {kind!r}; valid: {KINDS}")


__all__ = [
    "KINDS",
    "STATE_DIM",
    "LowPass2",
    "LowPass2Config",
    "Smooth3",
    "Smooth3Config",
    "init_state",
    "make_reference_model",
]
