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

* :class:`TrackingSmooth3` — the 3rd-order model in *error coordinates* around a moving reference (the PID
  and KF+LQR baselines): a smooth tracking reference passes through with its exact derivatives, only jumps
  are smoothed (critically damped ``(s + omega)^3``, velocity/acceleration limited, semi-implicit Euler at
  ``dt``). It differs from :class:`Smooth3` in what it filters: ``Smooth3`` filters the set-point itself and
  ignores the reference's own derivatives.

``LowPass2`` and ``Smooth3`` are pure functions of an explicit state ``(N, 9) = [eta_d, eta_d_dot,
eta_d_ddot]`` so a policy can carry them in its SB3 ``state`` array; they run compiled per row
(:func:`reference_row`, constants in :class:`ReferenceConstants`), which the reference policy's compiled
closed loop calls too. ``TrackingSmooth3`` carries (N, 18). Heading set-points are moved to the branch nearest the
current ``psi_d`` before filtering (shortest turn), so a set-point given modulo 2 pi never commands a
full turn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np
import scipy.linalg

from dp_gym.policy import rotate_T, unwrap_to, wrap, wrap_scalar
from dp_gym.vessel import Vessel

KINDS = ("lowpass2", "smooth3")
STATE_DIM = 9
_S = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # S in dJ^T/dpsi = -S J^T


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


class ReferenceConstants(NamedTuple):
    """Constants of one :class:`LowPass2` or :class:`Smooth3` for the compiled :func:`reference_row`.

    ``kind``: 0 lowpass2, 1 smooth3. lowpass2: ``Phi`` (2, 2), ``Gam`` (2,) its exact ZOH step, ``omega``,
    ``zeta``. smooth3: ``v_max``, ``a_max`` (3,), the filter coefficients ``k1, k2, k3``, the substep ``h`` [s]
    and ``substeps``.
    """

    kind: int
    Phi: np.ndarray
    Gam: np.ndarray
    omega: float
    zeta: float
    v_max: np.ndarray
    a_max: np.ndarray
    k1: float
    k2: float
    k3: float
    h: float
    substeps: int


@numba.njit(cache=True, inline="always", error_model="numpy")
def reference_row(state, r, R, eta_d, eta_d_dot, eta_d_ddot, nxt):
    """One sample of the reference model ``R`` for one row: the outputs at the current sample into ``eta_d,
    eta_d_dot, eta_d_ddot`` (3,) and the state one ``dt`` later into ``nxt`` (9,) (not aliasing ``state``).
    ``r`` (3,) the set-point [m, m, rad] (its heading is moved to the branch nearest ``psi_d``)."""
    if R.kind == 0:  # LowPass2: eta_d_ddot + 2 zeta omega eta_d_dot + omega^2 eta_d = omega^2 r, exact ZOH
        w, z = R.omega, R.zeta
        for j in range(3):
            e, v = state[j], state[3 + j]
            rr = r[j] if j < 2 else e + wrap_scalar(r[j] - e)
            acc = w**2 * (rr - e) - 2.0 * z * w * v
            eta_d[j] = e
            eta_d_dot[j] = v
            eta_d_ddot[j] = acc
            nxt[j] = R.Phi[0, 0] * e + R.Phi[0, 1] * v + R.Gam[0] * rr
            nxt[3 + j] = R.Phi[1, 0] * e + R.Phi[1, 1] * v + R.Gam[1] * rr
            nxt[6 + j] = acc
        return
    # Smooth3: semi-implicit Euler substeps of the limited 3rd-order filter, the three axes side by side (three
    # independent dependency chains per substep instead of one; the same operations per axis, in the same order)
    for j in range(3):
        eta_d[j] = state[j]
        eta_d_dot[j] = state[3 + j]
        eta_d_ddot[j] = state[6 + j]
    e0, v0, a0 = state[0], state[3], state[6]
    e1, v1, a1 = state[1], state[4], state[7]
    e2, v2, a2 = state[2], state[5], state[8]
    r0, r1, r2 = r[0], r[1], e2 + wrap_scalar(r[2] - e2)
    for _ in range(R.substeps):
        e0, v0, a0 = _smooth3_substep(e0, v0, a0, r0, R.k1, R.k2, R.k3, R.h, R.a_max[0], R.v_max[0])
        e1, v1, a1 = _smooth3_substep(e1, v1, a1, r1, R.k1, R.k2, R.k3, R.h, R.a_max[1], R.v_max[1])
        e2, v2, a2 = _smooth3_substep(e2, v2, a2, r2, R.k1, R.k2, R.k3, R.h, R.a_max[2], R.v_max[2])
    nxt[0], nxt[3], nxt[6] = e0, v0, a0
    nxt[1], nxt[4], nxt[7] = e1, v1, a1
    nxt[2], nxt[5], nxt[8] = e2, v2, a2


@numba.njit(cache=True, inline="always", error_model="numpy")
def _smooth3_substep(e, vv, aa, rr, k1, k2, k3, h, a_max, v_max):
    """One semi-implicit Euler substep ``h`` [s] of one axis of :class:`Smooth3`: jerk of the 3rd-order filter
    towards ``rr``, acceleration limited to ``a_max``, velocity to ``v_max`` (at the limit: held, and no
    acceleration beyond it). Returns ``(e, v, a)``; branch-free (selects), so axes and rows interleave."""
    jerk = k3 * (rr - e) - k2 * vv - k1 * aa
    aa = min(max(aa + h * jerk, -a_max), a_max)
    v_raw = vv + h * aa
    v_new = min(max(v_raw, -v_max), v_max)  # = v_raw below the limit
    aa = 0.0 if (abs(v_raw) >= v_max and aa * v_new > 0.0) else aa
    return e + 0.5 * h * (vv + v_new), v_new, aa


@numba.njit(cache=True, error_model="numpy")
def _reference_rows(state, r, R, eta_d, eta_d_dot, eta_d_ddot, nxt):
    for i in range(state.shape[0]):
        reference_row(state[i], r[i], R, eta_d[i], eta_d_dot[i], eta_d_ddot[i], nxt[i])


class _Compiled:
    """Batched SI interface of :func:`reference_row` (shared by the two set-point filters)."""

    constants: ReferenceConstants

    def step(self, state: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Outputs at the current sample for set-point ``r`` (N, 3) and the state one ``dt`` later.

        Returns ``(eta_d, eta_d_dot, eta_d_ddot, next_state)`` [SI], each (N, 3) and (N, 9).
        """
        st = np.ascontiguousarray(np.asarray(state, dtype=np.float64).reshape(-1, STATE_DIM))
        n = st.shape[0]
        outs = np.empty((3, n, 3))
        nxt = np.empty_like(st)
        r2 = np.ascontiguousarray(np.asarray(r, dtype=np.float64).reshape(-1, 3))
        _reference_rows(st, r2, self.constants, outs[0], outs[1], outs[2], nxt)
        return outs[0], outs[1], outs[2], nxt


class LowPass2(_Compiled):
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
        z3 = np.zeros(3)
        self.constants = ReferenceConstants(0, np.ascontiguousarray(E[:2, :2]), np.ascontiguousarray(E[:2, 2]),
                                            w, z, z3, z3, 0.0, 0.0, 0.0, 0.0, 0)


class Smooth3(_Compiled):
    """3rd-order reference filter with velocity and acceleration limits (see module doc)."""

    kind = "smooth3"

    def __init__(self, config: Smooth3Config | None = None, dt: float = 0.1, vessel: Vessel | None = None) -> None:
        self.config = c = config or Smooth3Config()
        self.dt = float(dt)
        if c.a_max is None and vessel is None:
            raise ValueError("Smooth3 needs a vessel to derive a_max (or give a_max explicitly)")
        self.a_max = c.resolved_a_max(vessel) if c.a_max is None else c.a_max.copy()
        self.v_max = c.v_max.copy()
        w, z = c.omega, c.zeta
        k3, k2, k1 = w**3, (2.0 * z + 1.0) * w**2, (2.0 * z + 1.0) * w
        self.constants = ReferenceConstants(1, np.zeros((2, 2)), np.zeros(2), w, z, self.v_max, self.a_max,
                                            k1, k2, k3, self.dt / c.substeps, c.substeps)


class TrackingSmooth3:
    """Saturated third-order critically damped reference model in error coordinates.

    ``eta_d = r + eps`` with ``eps = [eps_eta, eps_v, eps_a]`` (each (N, 3)) obeying the cascade::

        v_c = sat_vmax(-omega/3 * eps_eta),  a_c = sat_amax(omega (v_c - eps_v)),
        eps_a_dot = 3 omega (a_c - eps_a),   eps_v_dot = eps_a,   eps_eta_dot = eps_v

    whose linear part is ``(s + omega)^3`` (critically damped, no overshoot), with
    ``|eta_d_dot - r_dot| <= v_max`` and ``|eta_d_ddot - r_ddot| <= a_max`` (up to the small
    overshoot of the inner loops). Integration: semi-implicit Euler at the control step ``dt``.

    Before each step the reference ``r`` and ``r_dot`` of the observation are compared with their
    Taylor prediction from the previous step; the difference (a set-point jump, or O(dt^2) for a
    smooth trajectory) is absorbed into ``eps`` so that ``eta_d`` and ``eta_d_dot`` are continuous.
    The reference acceleration passes through (``eta_d_ddot = r_ddot + eps_a``). The heading reference is unwrapped
    against the previous one, and ``eps_psi`` is wrapped, so heading changes take the short way.

    State per env (18): ``[eps_eta, eps_v, eps_a, r_prev, r_dot_prev, r_ddot_prev]``.
    """

    state_dim: int = 18

    def __init__(self, omega: float, v_max: np.ndarray, a_max: np.ndarray, dt: float) -> None:
        if not omega > 0.0 or not dt > 0.0:
            raise ValueError(f"omega and dt must be > 0, got {omega}, {dt}")
        self.omega = float(omega)
        self.v_max = np.broadcast_to(np.asarray(v_max, dtype=np.float64), (3,)).copy()
        self.a_max = np.broadcast_to(np.asarray(a_max, dtype=np.float64), (3,)).copy()
        if np.any(self.v_max <= 0.0) or np.any(self.a_max <= 0.0):
            raise ValueError("v_max and a_max must be > 0")
        self.dt = float(dt)

    def reset(self, eta0: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray) -> np.ndarray:
        """Initial state (N, 18) for the reference ``r`` (psi raw): ``eta_d = eta0`` with
        ``eta_d_dot = 0`` (the ship is taken to be at rest) and ``eta_d_ddot = r_ddot``."""
        r = r.copy()
        r[:, 2] = unwrap_to(r[:, 2], eta0[:, 2])
        eps = eta0 - r
        eps[:, 2] = wrap(eps[:, 2])
        return np.hstack([eps, -r_dot, np.zeros_like(r_ddot), r, r_dot, r_ddot])

    def update(
        self, state: np.ndarray, r: np.ndarray, r_dot: np.ndarray, r_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step.

        Returns ``(new_state, eta_d, eta_d_dot, eta_d_ddot)``: the desired motion at the current
        time and the state propagated to the next step.
        """
        dt = self.dt
        eps, eps_v, eps_a = state[:, 0:3], state[:, 3:6], state[:, 6:9]
        rp, rdp, rddp = state[:, 9:12], state[:, 12:15], state[:, 15:18]
        r = r.copy()
        r[:, 2] = unwrap_to(r[:, 2], rp[:, 2])
        # absorb the unpredicted part of r and r_dot (set-point jumps) into eps so that eta_d and
        # eta_d_dot stay continuous; r_ddot is not absorbed (eta_d_ddot = r_ddot + eps_a), since its
        # step-to-step change dt * r''' is systematic for a smooth trajectory and absorbing it would
        # feed -r''' into the filter (a lag of |r'''| / omega^3)
        eps = eps - (r - (rp + dt * rdp + 0.5 * dt * dt * rddp))
        eps_v = eps_v - (r_dot - (rdp + dt * rddp))
        eps[:, 2] = wrap(eps[:, 2])
        eta_d, eta_d_dot, eta_d_ddot = r + eps, r_dot + eps_v, r_ddot + eps_a
        # propagate the cascade to the next step
        w = self.omega
        v_c = np.clip(-w / 3.0 * eps, -self.v_max, self.v_max)
        a_c = np.clip(w * (v_c - eps_v), -self.a_max, self.a_max)
        eps_a = eps_a + dt * 3.0 * w * (a_c - eps_a)
        eps_v = eps_v + dt * eps_a
        eps = eps + dt * eps_v
        new_state = np.hstack([eps, eps_v, eps_a, r, r_dot, r_ddot])
        return new_state, eta_d, eta_d_dot, eta_d_ddot


def default_reference_limits(
    vessel: Vessel, accel_fraction: float, velocity_fraction: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Feasible reference-model limits ``(v_max, a_max)`` per DOF [m/s, m/s, rad/s] / [.../s].

    ``v_max_j = min(v_nom_j, velocity_fraction * min_i tau_max_i / |D_ij|)`` with the nominal
    ``v_nom = [0.5 m/s, 0.5 m/s, 1 deg/s]`` and ``a_max_j = accel_fraction * min_i tau_max_i / |M_ij|``:
    a reference moving at ``v_max`` (``a_max``) in DOF j needs at most that fraction of the thrust in
    every DOF, *including the coupling*. This matters for the tanker, whose sway-yaw damping
    ``d23 = 4.7e8 N s`` turns a 1 deg/s yaw rate into 8 MN of sway force (3.4 x its limit); its yaw
    reference rate is limited to ~0.07 deg/s.
    """
    tmax = vessel.tau_max[:, None]
    with np.errstate(divide="ignore"):
        v_cap = np.min(np.where(vessel.D != 0.0, tmax / np.abs(vessel.D), np.inf), axis=0)
        a_cap = np.min(np.where(vessel.M != 0.0, tmax / np.abs(vessel.M), np.inf), axis=0)
    v_max = np.minimum(np.array([0.5, 0.5, np.deg2rad(1.0)]), velocity_fraction * v_cap)
    a_max = accel_fraction * a_cap
    return v_max, a_max


def reference_feedforward(
    vessel: Vessel, eta_d: np.ndarray, eta_d_dot: np.ndarray, eta_d_ddot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame desired velocity/acceleration and model feedforward ``M nu_d_dot + D nu_d + K eta_d``.

    ``nu_d = J^T(psi_d) eta_d_dot``, ``nu_d_dot = J^T(psi_d) eta_d_ddot - r_d S J^T(psi_d) eta_d_dot``.
    Returns ``(nu_d, nu_d_dot, tau_ff)`` (N, 3).
    """
    psi_d = eta_d[:, 2]
    nu_d = rotate_T(psi_d, eta_d_dot)
    nu_d_dot = rotate_T(psi_d, eta_d_ddot) - eta_d_dot[:, 2:3] * (nu_d @ _S.T)
    tau_ff = nu_d_dot @ vessel.M.T + nu_d @ vessel.D.T + eta_d @ vessel.K.T
    return nu_d, nu_d_dot, tau_ff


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
    "ReferenceConstants",
    "TrackingSmooth3",
    "default_reference_limits",
    "reference_feedforward",
    "reference_row",
    "STATE_DIM",
    "LowPass2",
    "LowPass2Config",
    "Smooth3",
    "Smooth3Config",
    "init_state",
    "make_reference_model",
]
