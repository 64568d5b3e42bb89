"""Vectorial observer backstepping control law of Fossen & Grøvlen (1998), eqs. (28)-(50).

All functions are pure and batched over a leading axis N, and run in Bis (non-dimensional) units
(paper-notes "Units"); :class:`BacksteppingController` adds the SI boundary. Damaged equations are
read as in ``paper-notes.md`` (the notes win where they disagree with the converted text)::

    z1      = eta_hat - eta_d                                              (28)
    z1_dot  = J(y) nu_hat + K1 eta_tilde - eta_d_dot                       (29) (notes: not J nu_hat_dot)
    xi_1    = J(y) nu_hat = z2 + alpha_1                                   (30) (notes: not J nu_hat_dot)
    alpha_1 = -(C1 + D1) z1 + eta_d_dot                                    (32)
    D1      = diag(d_i k_i^T k_i),  k_i the rows of K1                     (33)-(34)
    phi     = -(C1+D1)^2 z1 + (C1+D1) z2 - eta_d_ddot
              + J(y) A1 eta_hat + J(y) (A2 + S(r_hat)) nu_hat              (44) (notes: eta_d_ddot)
    tau     = -B^-1 J^T(y) (phi + C2 z2 + D2 z2 + z1)                      (45)
    Omega1  = (C1 + D1) K1 + J(y) K2(y),   Omega2 = J(y) T(nu_hat)         (47)-(48)
    D2      = diag(d4 (w1.w1 + w4.w4), d5 (w2.w2 + w5.w5), d6 w3.w3)       (49)-(50)
    S(r)    = [[0, -r, 0], [r, 0, 0], [0, 0, 0]]                           (38)
    T(nu)   = [[0, 0, -v], [0, 0, u], [0, 0, 0]]                           (41)

with ``w_i`` the rows of Omega1 (i = 1..3) and of Omega2 (w4, w5). Closed loop (51):
``z1_dot = -(C1+D1) z1 + z2 + K1 eta_tilde``, ``z2_dot = -(C2+D2) z2 - z1 + Omega1 eta_tilde + Omega2 nu_tilde``.

Deviation (documented): the heading component of z1 is wrapped to (-pi, pi] so that a heading
reference given modulo 2 pi does not command a full turn; the paper's headings stay small, so this
changes nothing there.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from dp_gym.dynamics import rotation
from dp_gym.observer import ObserverConfig, ObserverGains, as_diag3, observer_gains, wrap
from dp_gym.vessel import Vessel


@dataclass(frozen=True, eq=False)
class ControllerGains:
    """Backstepping design values (Bis, non-dimensional). Defaults are the paper's (Section V).

    Attributes:
        C1, C2: strictly positive feedback matrices (3-vectors are diagonals); 0.1 I in the paper.
        d: (6,) nonlinear-damping constants d_1..d_6 > 0; (10, 10, 1, 1, 1, 1) in the paper.

    Construction checks shapes and finiteness only; whether the values satisfy the paper's
    conditions is the job of :func:`baselines.design_check.check_design` (it warns, never refuses).
    """

    C1: np.ndarray = field(default_factory=lambda: 0.1 * np.eye(3))
    C2: np.ndarray = field(default_factory=lambda: 0.1 * np.eye(3))
    d: np.ndarray = field(default_factory=lambda: np.array([10.0, 10.0, 1.0, 1.0, 1.0, 1.0]))

    def __post_init__(self) -> None:
        object.__setattr__(self, "C1", as_diag3("C1", self.C1))
        object.__setattr__(self, "C2", as_diag3("C2", self.C2))
        d = np.asarray(self.d, dtype=np.float64)
        if d.shape != (6,) or not np.all(np.isfinite(d)):
            raise ValueError(f"d must be 6 finite numbers d_1..d_6, got {np.asarray(self.d)!r}")
        d.setflags(write=False)
        object.__setattr__(self, "d", d)

    def to_dict(self) -> dict[str, object]:
        def v(m: np.ndarray) -> list:
            return np.diag(m).tolist() if np.all(m == np.diag(np.diag(m))) else m.tolist()

        return {"C1": v(self.C1), "C2": v(self.C2), "d": self.d.tolist()}


# --- building blocks (batched, Bis) -----------------------------------------------------------


def S_matrix(r: np.ndarray | float) -> np.ndarray:
    """Skew matrix S(rho), rho = [0, 0, r] (38) -> (..., 3, 3)."""
    r = np.asarray(r, dtype=np.float64)
    S = np.zeros((*r.shape, 3, 3))
    S[..., 0, 1] = -r
    S[..., 1, 0] = r
    return S


def T_matrix(nu_hat: np.ndarray) -> np.ndarray:
    """T(nu_hat) of (41), with S(rho_tilde) nu_hat = T(nu_hat) nu_tilde -> (..., 3, 3)."""
    nu_hat = np.asarray(nu_hat, dtype=np.float64)
    T = np.zeros((*nu_hat.shape[:-1], 3, 3))
    T[..., 0, 2] = -nu_hat[..., 1]
    T[..., 1, 2] = nu_hat[..., 0]
    return T


def D1_matrix(k_row_sq: np.ndarray, d: np.ndarray) -> np.ndarray:
    """D1 = diag(d_i k_i^T k_i), i = 1..3 (33), from the squared row norms of K1 -> (3, 3)."""
    return np.diag(np.asarray(d, dtype=np.float64)[:3] * np.asarray(k_row_sq, dtype=np.float64))


def Omega1_matrix(C1: np.ndarray, D1: np.ndarray, K1: np.ndarray, J: np.ndarray, K2: np.ndarray) -> np.ndarray:
    """Omega1 = (C1 + D1) K1 + J(y) K2(y) (47) -> (..., 3, 3)."""
    return (C1 + D1) @ K1 + J @ K2


def Omega2_matrix(J: np.ndarray, nu_hat: np.ndarray) -> np.ndarray:
    """Omega2 = J(y) T(nu_hat) (48) -> (..., 3, 3); its third row is zero."""
    return J @ T_matrix(nu_hat)


def D2_matrix(Omega1: np.ndarray, Omega2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """D2 of (50) from the rows w1..w3 of Omega1 and w4, w5 of Omega2 (49) -> (..., 3, 3)."""
    w_sq = (Omega1 * Omega1).sum(axis=-1) + (Omega2 * Omega2).sum(axis=-1)  # w_i.w_i (+ w_{i+3}.w_{i+3}, i<3)
    d = np.asarray(d, dtype=np.float64)
    D2 = np.zeros((*w_sq.shape[:-1], 3, 3))
    D2[..., 0, 0] = d[3] * w_sq[..., 0]
    D2[..., 1, 1] = d[4] * w_sq[..., 1]
    D2[..., 2, 2] = d[5] * w_sq[..., 2]  # the third row of Omega2 is zero
    return D2


class BacksteppingTerms(NamedTuple):
    """Every intermediate of one evaluation of the control law (Bis, batched (N, ...))."""

    tau: np.ndarray  # (45)
    z1: np.ndarray  # (28)
    z2: np.ndarray  # (30)
    alpha1: np.ndarray  # (32)
    phi: np.ndarray  # (44)
    D1: np.ndarray  # (33)
    D2: np.ndarray  # (50)
    Omega1: np.ndarray  # (47)
    Omega2: np.ndarray  # (48)
    J: np.ndarray  # J(y)
    K1: np.ndarray
    K2: np.ndarray


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.matmul(A, np.asarray(x)[..., None])[..., 0]


@functools.lru_cache(maxsize=256)
def _law_constants(obs: ObserverGains, ctrl: ControllerGains) -> tuple[np.ndarray, ...]:
    """Constant matrices of the law for one (observer, controller) pair (cached by identity)."""
    D1 = D1_matrix(obs.k_row_sq, ctrl.d)  # (33)
    CD1 = ctrl.C1 + D1
    Binv = np.linalg.inv(obs.B)
    return D1, CD1, CD1.T, (CD1 @ CD1).T, obs.A1.T, obs.A2.T, ctrl.C2.T, Binv.T


def control_law(
    eta_hat: np.ndarray,
    nu_hat: np.ndarray,
    psi_y: np.ndarray,
    eta_d: np.ndarray,
    eta_d_dot: np.ndarray,
    eta_d_ddot: np.ndarray,
    obs: ObserverGains,
    ctrl: ControllerGains,
) -> BacksteppingTerms:
    """Evaluate (28)-(50) in Bis units for N vessels at once.

    Args:
        eta_hat, nu_hat: (N, 3) observer estimates (Bis).
        psi_y: (N,) measured heading [rad] (enters J(y), K1(y), K2(y)).
        eta_d, eta_d_dot, eta_d_ddot: (N, 3) reference and its derivatives (Bis, earth frame).
        obs: observer gains (the same the observer uses).
        ctrl: controller design values.

    Returns:
        :class:`BacksteppingTerms`; ``.tau`` (N, 3) is the commanded generalised force (Bis).
    """
    eta_hat = np.asarray(eta_hat, dtype=np.float64)
    nu_hat = np.asarray(nu_hat, dtype=np.float64)
    psi_y = np.asarray(psi_y, dtype=np.float64)
    D1, CD1, CD1T, CD1sqT, A1T, A2T, C2T, BinvT = _law_constants(obs, ctrl)
    J = rotation(psi_y)
    K1 = obs.K1(psi_y)
    K2 = obs.K2(psi_y)
    z1 = eta_hat - eta_d  # (28)
    z1[..., 2] = wrap(z1[..., 2])
    alpha1 = eta_d_dot - z1 @ CD1T  # (32)
    z2 = _mv(J, nu_hat) - alpha1  # (30)
    S_nu = np.zeros_like(nu_hat)  # S(r_hat) nu_hat (38)
    S_nu[..., 0] = -nu_hat[..., 2] * nu_hat[..., 1]
    S_nu[..., 1] = nu_hat[..., 2] * nu_hat[..., 0]
    phi = z2 @ CD1T - z1 @ CD1sqT - eta_d_ddot + _mv(J, eta_hat @ A1T + nu_hat @ A2T + S_nu)  # (44)
    Omega1 = CD1 @ K1 + J @ K2  # (47)
    Omega2 = Omega2_matrix(J, nu_hat)  # (48)
    D2 = D2_matrix(Omega1, Omega2, ctrl.d)  # (50)
    v = phi + z2 @ C2T + _mv(D2, z2) + z1
    tau = _mv(np.swapaxes(J, -1, -2), v) @ BinvT  # (45), with the sign below
    return BacksteppingTerms(-tau, z1, z2, alpha1, phi, D1, D2, Omega1, Omega2, J, K1, K2)


def lyapunov_V(
    z1: np.ndarray, z2: np.ndarray, eta_tilde: np.ndarray, nu_tilde: np.ndarray, P1: np.ndarray, P2: np.ndarray
) -> np.ndarray:
    """Combined Lyapunov function (58), ``V = 1/2 (z^T z + eta_tilde^T P1 eta_tilde + nu_tilde^T P2 nu_tilde)``
    (Bis; batched over leading axes)."""
    q = lambda x, P: np.einsum("...i,ij,...j->...", x, P, x)  # noqa: E731
    return 0.5 * (np.sum(z1**2, -1) + np.sum(z2**2, -1) + q(eta_tilde, P1) + q(nu_tilde, P2))


# --- SI boundary --------------------------------------------------------------------------------


class DesignWarning(UserWarning):
    """A controller was built with design values that fail a condition of the paper's proof."""


class BacksteppingController:
    """Observer-backstepping law (45) for one vessel model, SI at its boundary.

    Builds the observer gains from ``observer`` (they must be shared with the observer that feeds the
    controller) and runs :func:`baselines.design_check.check_design` on construction: if a condition
    fails it warns (:class:`DesignWarning`) with the full report; it never refuses.

    Args:
        vessel: model used by the law (certainty equivalence).
        observer: observer design (default: the paper's).
        gains: controller design (default: the paper's).
        check: run the design checker (default True).
    """

    def __init__(
        self,
        vessel: Vessel,
        observer: ObserverConfig | None = None,
        gains: ControllerGains | None = None,
        check: bool = True,
    ) -> None:
        self.vessel = vessel
        self.observer_config = observer or ObserverConfig()
        self.gains = gains or ControllerGains()
        self.obs_gains = observer_gains(vessel, self.observer_config)
        self.report = None
        if check:
            from baselines.design_check import check_design

            self.report = check_design(vessel, self.observer_config, self.gains)
            if not self.report.ok:
                warnings.warn(DesignWarning(self.report.text()), stacklevel=2)

    def terms(
        self,
        eta_hat: np.ndarray,
        nu_hat: np.ndarray,
        y: np.ndarray,
        eta_d: np.ndarray,
        eta_d_dot: np.ndarray,
        eta_d_ddot: np.ndarray,
    ) -> BacksteppingTerms:
        """All Bis intermediates for SI inputs (N, 3): estimates, measurement, reference [m, rad, s]."""
        bis = self.vessel.bis
        t = bis.time
        return control_law(
            bis.eta_to_bis(eta_hat),
            bis.nu_to_bis(nu_hat),
            np.asarray(y, dtype=np.float64)[..., 2],
            bis.eta_to_bis(eta_d),
            bis.nu_to_bis(eta_d_dot),  # eta_dot has the units of nu: [sqrt(gL), sqrt(gL), sqrt(g/L)]
            bis.nu_to_bis(np.asarray(eta_d_ddot, dtype=np.float64) * t),
            self.obs_gains,
            self.gains,
        )

    def tau(
        self,
        eta_hat: np.ndarray,
        nu_hat: np.ndarray,
        y: np.ndarray,
        eta_d: np.ndarray,
        eta_d_dot: np.ndarray,
        eta_d_ddot: np.ndarray,
    ) -> np.ndarray:
        """Commanded force (45) [N, N, N m], (N, 3), unsaturated, from SI inputs (see :meth:`terms`)."""
        return self.vessel.bis.tau_from_bis(self.terms(eta_hat, nu_hat, y, eta_d, eta_d_dot, eta_d_ddot).tau)


__all__ = [
    "BacksteppingController",
    "BacksteppingTerms",
    "ControllerGains",
    "D1_matrix",
    "D2_matrix",
    "DesignWarning",
    "Omega1_matrix",
    "Omega2_matrix",
    "S_matrix",
    "T_matrix",
    "control_law",
    "lyapunov_V",
]
