"""The nonlinear passive observer of Fossen & Grøvlen (1998), eqs. (10)-(26), and a course-unstable variant.

Model (6)-(9): ``eta_dot = J(eta) nu``, ``nu_dot = A1 eta + A2 nu + B tau``, ``y = eta``.

Observer (10)-(11)::

    eta_hat_dot = J(y) nu_hat + K1(y) eta_tilde                          (10)
    nu_hat_dot  = A1 eta_hat + A2 nu_hat + B tau + K2(y) eta_tilde        (11)
    eta_tilde   = y - eta_hat   (heading component wrapped to (-pi, pi])

Designs (``ObserverConfig.design``):

``"paper"`` (the paper, literal)
    ``K1 = P1^-1 Q1`` (25), ``P2`` from the Lyapunov equation (18) read as
    ``P2 A2 + A2^T P2 = -2 Q2`` (paper-notes: mind the 1/2), and
    ``K2(y) = P2^-1 J^T(y) P1 + A1`` (``K2_form="derived"``, from the paper's own condition (16);
    paper-notes erratum 1) or ``K2(y) = P2^-1 J^T(y) P1 - A1`` (``K2_form="printed"``, eq. (26) as
    printed). The two forms differ only when the mooring matrix K != 0. When ``A2`` is not Hurwitz
    (the moored tanker, eig +0.0212) the solution P2 of (18) is unique but indefinite and the
    error dynamics (12)-(13) have one unstable mode whatever the controller does (paper-notes
    erratum 5); this design stays available and :mod:`baselines.design_check` reports it.

``"riccati"`` (variant for course-unstable vessels; not in the paper, which points to [8])
    ``K1(y) = J(y) K1b J(y)^T`` and ``K2(y) = A1 + K2b J(y)^T``. In body coordinates
    ``e = J^T eta_tilde`` the error obeys ``e_dot = nu_tilde - K1b e - S(r) e``,
    ``nu_tilde_dot = -K2b e + A2 nu_tilde``, so the constant ``[K1b; K2b]`` is the steady-state
    Kalman gain of ``A_lin = [[0, I], [0, A2]]``, ``C = [I, 0]`` (``scipy.linalg.solve_continuous_are``
    with weights ``q_eta I, q_nu I`` on the state and ``r I`` on the measurement, all Bis). At frozen
    heading (``r = 0``) the error matrix ``A_lin - L C`` is Hurwitz without needing ``A2`` Hurwitz.
    The ``S(r) e`` term is a slow rotation (|r| is at most a few deg/s in DP) and is not covered by
    the Riccati Lyapunov function; we claim exponential stability at frozen heading only.

``"auto"`` picks ``"paper"`` when ``A2`` is Hurwitz and ``"riccati"`` otherwise.

Units: the observer runs on the Bis-scaled model (non-dimensional, paper-notes "Units"); every
public function whose name ends in ``_si`` and the :class:`NonlinearObserver` class take and return
SI signals (m, rad, m/s, rad/s, N, N m, s) and convert at the boundary with ``vessel.bis``.

Integration: over one sample ``dt`` the measurement ``y`` and the force ``tau`` are held, so (10)-(11)
is linear time-invariant, ``x_hat_dot = F(y) x_hat + g(y, tau)``; it is integrated with classical RK4
(a 4th-order Taylor step of the exact solution; with the paper's gains ``|F h| < 0.05`` at 0.1 s, so
the local error is below 1e-8 relative). Everything is batched over a leading axis of N envs.

Sample timing used by :class:`baselines.reference.ReferencePolicy`, :class:`dp_gym.wrappers.ObserverWrapper`
and the reproduction: when ``y_{k+1}`` arrives the estimate is propagated from ``t_k`` to ``t_{k+1}`` with the
applied ``tau_k`` held and ``y`` held at the sample midpoint ``(y_k + y_{k+1}) / 2``
(:func:`midpoint_measurement`). Holding ``y_k`` instead delays the measurement by ``dt/2`` on average (a
steady estimate lag of ``|eta_dot| dt / 2``, 2 cm at 0.4 m/s); the midpoint hold is second-order accurate and
still causal (``tau_{k+1}`` is computed after ``y_{k+1}`` arrives).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from dp_gym.dynamics import rotation
from dp_gym.vessel import Vessel

DESIGNS = ("paper", "riccati", "auto")
K2_FORMS = ("derived", "printed")


def wrap(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles to (-pi, pi] [rad] (numpy, any shape)."""
    return np.pi - np.remainder(np.pi - np.asarray(a, dtype=np.float64), 2.0 * np.pi)


def unwrap_to(angle: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The branch of ``angle`` closest to ``reference`` [rad]: ``reference + wrap(angle - reference)``."""
    reference = np.asarray(reference, dtype=np.float64)
    return reference + wrap(np.asarray(angle, dtype=np.float64) - reference)


def midpoint_measurement(y_prev: np.ndarray, y_next: np.ndarray) -> np.ndarray:
    """``(y_prev + y_next) / 2`` [m, m, rad] with the heading averaged on the short arc (batched)."""
    y_prev = np.asarray(y_prev, dtype=np.float64)
    y_next = np.asarray(y_next, dtype=np.float64)
    out = 0.5 * (y_prev + y_next)
    out[..., 2] = y_prev[..., 2] + 0.5 * wrap(y_next[..., 2] - y_prev[..., 2])
    return out


def as_diag3(name: str, value: object) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a 3-vector (diagonal) or a finite 3x3 matrix, got {np.asarray(value)!r}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ObserverConfig:
    """Observer design values (non-dimensional, Bis). Defaults are the paper's (Section V).

    Attributes:
        design: ``"paper"`` (25)-(26), ``"riccati"`` (course-unstable variant) or ``"auto"``.
        K2_form: ``"derived"`` (``+A1``, from (16); default, paper-notes erratum 1) or ``"printed"``
            (``-A1``, eq. (26) as printed).
        P1, Q1, Q2: positive definite design matrices (3-vectors are diagonals); P1 = diag(3, 3, 1),
            Q1 = Q2 = I in the paper.
        q_eta, q_nu, r: Riccati weights of the variant (state noise on eta and nu, measurement
            noise), Bis units; chosen so that the variant's error poles (about -0.23 to -0.29 Bis)
            are as fast as the paper design's slowest ones on the supply vessel (-0.18 to -0.62).
    """

    design: str = "paper"
    K2_form: str = "derived"
    P1: np.ndarray = field(default_factory=lambda: np.diag([3.0, 3.0, 1.0]))
    Q1: np.ndarray = field(default_factory=lambda: np.eye(3))
    Q2: np.ndarray = field(default_factory=lambda: np.eye(3))
    q_eta: float = 0.01
    q_nu: float = 0.01
    r: float = 1.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        if self.design not in DESIGNS:
            raise ValueError(f"observer design must be one of {DESIGNS}, got {self.design!r}")
        if self.K2_form not in K2_FORMS:
            raise ValueError(f"K2_form must be one of {K2_FORMS}, got {self.K2_form!r}")
        for name in ("P1", "Q1", "Q2"):
            m = as_diag3(name, getattr(self, name))
            if not np.allclose(m, m.T) or np.linalg.eigvalsh(m).min() <= 0.0:
                raise ValueError(f"{name} must be symmetric positive definite, got {m.tolist()}")
            s(self, name, m)
        for name in ("q_eta", "q_nu", "r"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v < 0.0 or (name == "r" and v == 0.0):
                raise ValueError(f"{name} must be finite and {'> 0' if name == 'r' else '>= 0'}, got {v}")
            s(self, name, v)

    def resolved_design(self, vessel: Vessel) -> str:
        """``"paper"`` or ``"riccati"`` for this vessel (resolves ``"auto"`` by A2 Hurwitz)."""
        if self.design != "auto":
            return self.design
        return "paper" if vessel.course_stable else "riccati"

    def to_dict(self) -> dict[str, object]:
        return {
            "design": self.design,
            "K2_form": self.K2_form,
            "P1": np.diag(self.P1).tolist() if _is_diag(self.P1) else self.P1.tolist(),
            "Q1": np.diag(self.Q1).tolist() if _is_diag(self.Q1) else self.Q1.tolist(),
            "Q2": np.diag(self.Q2).tolist() if _is_diag(self.Q2) else self.Q2.tolist(),
            "q_eta": self.q_eta,
            "q_nu": self.q_nu,
            "r": self.r,
        }


def _is_diag(m: np.ndarray) -> bool:
    return bool(np.all(m == np.diag(np.diag(m))))


def lyapunov_P2(A2: np.ndarray, Q2: np.ndarray) -> np.ndarray:
    """Solve (18), ``P2 A2 + A2^T P2 = -2 Q2``, for the symmetric P2 (Bis).

    The solution is unique when no two eigenvalues of A2 sum to zero; it is positive definite iff A2
    is Hurwitz (for the course-unstable tanker it is indefinite). scipy solves ``a X + X a^H = q``.
    """
    P2 = scipy.linalg.solve_continuous_lyapunov(np.asarray(A2, dtype=np.float64).T, -2.0 * np.asarray(Q2))
    return 0.5 * (P2 + P2.T)


def riccati_gains(A2: np.ndarray, q_eta: float, q_nu: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman gain ``[K1b; K2b]`` of ``A_lin = [[0, I], [0, A2]]``, ``C = [I, 0]`` (Bis).

    Filter Riccati equation ``A X + X A^T - X C^T R^-1 C X + Qn = 0`` with ``Qn = diag(q_eta I, q_nu I)``,
    ``R = r I``; gain ``L = X C^T R^-1``. Returns ``(K1b, K2b)``, each 3x3.
    """
    A_lin = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), np.asarray(A2, dtype=np.float64)]])
    C = np.hstack([np.eye(3), np.zeros((3, 3))])
    Qn = np.diag([q_eta] * 3 + [q_nu] * 3)
    # tiny regularisation keeps the ARE well posed if a weight is zero
    Qn = Qn + 1e-12 * np.eye(6)
    R = r * np.eye(3)
    X = scipy.linalg.solve_continuous_are(A_lin.T, C.T, Qn, R)
    L = X @ C.T / r
    return L[:3].copy(), L[3:].copy()


@dataclass(frozen=True, eq=False)
class ObserverGains:
    """Resolved observer gains for one vessel model (all Bis).

    Use :func:`observer_gains` to build. ``K1(psi)`` and ``K2(psi)`` return the gains at measured heading
    ``psi`` (batched: ``psi`` of shape (N,) gives (N, 3, 3)).

    Attributes:
        design: ``"paper"`` or ``"riccati"`` (``"auto"`` already resolved).
        K2_form: ``"derived"`` or ``"printed"`` (paper design only).
        A1, A2, B: Bis model matrices (8).
        P1, Q1, Q2: design matrices (paper design; kept for the riccati design for reference).
        P2: solution of (18) (paper design; None for the riccati design).
        K1b, K2b: paper: ``K1 = P1^-1 Q1`` (25) and ``P2^-1``; riccati: body-frame gains.
        k_row_sq: (3,) values ``|k_i|^2`` used in D1 (33). Paper: the squared row norms of the constant
            K1. Riccati: their maximum over heading (so D1 stays constant and alpha_1's derivative
            (37) keeps its form; this dominates ``d_i |k_i(y)|^2`` so the completion of squares in
            the appendix still holds).
    """

    design: str
    K2_form: str
    A1: np.ndarray
    A2: np.ndarray
    B: np.ndarray
    P1: np.ndarray
    Q1: np.ndarray
    Q2: np.ndarray
    P2: np.ndarray | None
    K1b: np.ndarray
    K2b: np.ndarray
    k_row_sq: np.ndarray

    def K1(self, psi: np.ndarray | float) -> np.ndarray:
        """K1 at measured heading ``psi`` [rad] -> (..., 3, 3): ``J K1b J^T`` (riccati), or the constant
        (3, 3) ``P1^-1 Q1`` (25) of the paper design (it broadcasts against any batch)."""
        if self.design == "paper":
            return self.K1b
        J = rotation(psi)
        return J @ self.K1b @ np.swapaxes(J, -1, -2)

    def K2(self, psi: np.ndarray | float) -> np.ndarray:
        """K2 at measured heading ``psi`` [rad] -> (..., 3, 3): (26) (derived or printed) or ``A1 + K2b J^T``."""
        J = rotation(psi)
        JT = np.swapaxes(J, -1, -2)
        if self.design == "paper":
            sign = 1.0 if self.K2_form == "derived" else -1.0
            return self.K2b @ JT @ self.P1 + sign * self.A1  # (26), P2^-1 J^T P1 +- A1
        return self.A1 + self.K2b @ JT

    def error_matrix(self, psi: float) -> np.ndarray:
        """(6, 6) matrix of the estimation-error dynamics (12)-(13) at frozen heading ``psi`` (Bis).

        ``[eta_tilde; nu_tilde]_dot = [[-K1, J], [A1 - K2, A2]] [eta_tilde; nu_tilde]``.
        """
        J = rotation(float(psi))
        return np.block([[-self.K1(float(psi)), J], [self.A1 - self.K2(float(psi)), self.A2]])

    def error_eigenvalues(self, psi: float) -> np.ndarray:
        """Eigenvalues of :meth:`error_matrix` [Bis 1/time], sorted by real part."""
        ev = np.linalg.eigvals(self.error_matrix(psi))
        return ev[np.argsort(ev.real)]


def observer_gains(vessel: Vessel, config: ObserverConfig | None = None) -> ObserverGains:
    """Build the observer gains for ``vessel`` (its Bis model) and ``config`` (default: the paper's)."""
    cfg = config or ObserverConfig()
    design = cfg.resolved_design(vessel)
    A1, A2, B = vessel.A1_bis, vessel.A2_bis, vessel.B_bis
    if design == "paper":
        K1 = np.linalg.solve(cfg.P1, cfg.Q1)  # (25)
        P2 = lyapunov_P2(A2, cfg.Q2)  # (18)
        K2b = np.linalg.inv(P2)
        k_row_sq = np.sum(K1**2, axis=1)  # |k_i|^2, k_i = rows of K1 (34)
        return ObserverGains(design, cfg.K2_form, A1, A2, B, cfg.P1, cfg.Q1, cfg.Q2, P2, K1, K2b, k_row_sq)
    K1b, K2b = riccati_gains(A2, cfg.q_eta, cfg.q_nu, cfg.r)
    # max over heading of |row_i(J K1b J^T)|^2 = |K1b^T J^T e_i|^2: for i = 1, 2 the unit vector J^T e_i
    # sweeps the horizontal plane, so the bound is lambda_max of the upper-left 2x2 block of K1b K1b^T.
    G = K1b @ K1b.T
    lam = float(np.linalg.eigvalsh(G[:2, :2]).max())
    k_row_sq = np.array([lam, lam, G[2, 2]])
    return ObserverGains(design, cfg.K2_form, A1, A2, B, cfg.P1, cfg.Q1, cfg.Q2, None, K1b, K2b, k_row_sq)


# --- dynamics and integration (Bis) ---------------------------------------------------------


def observer_derivative(
    eta_hat: np.ndarray, nu_hat: np.ndarray, y: np.ndarray, tau: np.ndarray, gains: ObserverGains
) -> tuple[np.ndarray, np.ndarray]:
    """Right-hand side of (10)-(11) in Bis units, batched over leading axes.

    ``y`` is the measured eta; its heading is used as given in ``J(y)`` and ``eta_tilde`` takes the
    wrapped heading difference. Returns ``(eta_hat_dot, nu_hat_dot)``.
    """
    eta_hat = np.asarray(eta_hat, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    eta_tilde = y - eta_hat
    eta_tilde[..., 2] = wrap(eta_tilde[..., 2])
    psi = y[..., 2]
    J = rotation(psi)
    K1 = gains.K1(psi)
    K2 = gains.K2(psi)
    mv = _matvec
    eta_hat_dot = mv(J, nu_hat) + mv(K1, eta_tilde)  # (10)
    nu_hat_dot = (
        eta_hat @ gains.A1.T + np.asarray(nu_hat) @ gains.A2.T + np.asarray(tau) @ gains.B.T + mv(K2, eta_tilde)
    )  # (11)
    return eta_hat_dot, nu_hat_dot


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.matmul(A, np.asarray(x)[..., None])[..., 0]


def observer_step(
    x_hat: np.ndarray, y: np.ndarray, tau: np.ndarray, h: float, gains: ObserverGains
) -> np.ndarray:
    """Advance ``x_hat = [eta_hat, nu_hat]`` (N, 6) by ``h`` (Bis time) with ``y``, ``tau`` (N, 3) held.

    With y and tau held, (10)-(11) is ``x_dot = F x + g`` with ``F = [[-K1, J], [A1 - K2, A2]]`` and
    ``g = [K1 y; K2 y + B tau]``. One classical RK4 step, which for a linear time-invariant system is
    exactly the 4th-order Taylor step ``x + h (w + h/2 F (w + h/3 F (w + h/4 F w)))``, ``w = F x + g``
    (evaluated in that nested form). The heading of ``y`` is first moved to the branch nearest
    ``psi_hat`` so that the (continuous, unwrapped) estimate never jumps by 2 pi. Returns a new (N, 6) array.
    """
    x_hat = np.asarray(x_hat, dtype=np.float64)
    y = np.array(y, dtype=np.float64)
    y[..., 2] = unwrap_to(y[..., 2], x_hat[..., 2])
    psi = y[..., 2]
    J = rotation(psi)
    K1 = gains.K1(psi)
    K2 = gains.K2(psi)
    F = np.empty((*x_hat.shape[:-1], 6, 6))
    F[..., :3, :3] = -K1
    F[..., :3, 3:] = J
    F[..., 3:, :3] = gains.A1 - K2
    F[..., 3:, 3:] = gains.A2
    g = np.empty_like(x_hat)
    g[..., :3] = _matvec(K1, y)
    g[..., 3:] = _matvec(K2, y) + np.asarray(tau, dtype=np.float64) @ gains.B.T
    w = _matvec(F, x_hat) + g
    p = w + (0.25 * h) * _matvec(F, w)
    p = w + (h / 3.0) * _matvec(F, p)
    p = w + (0.5 * h) * _matvec(F, p)
    return x_hat + h * p


# --- SI boundary --------------------------------------------------------------------------------


def x_to_bis(vessel: Vessel, x: np.ndarray) -> np.ndarray:
    """``[eta, nu]`` (..., 6) SI -> Bis."""
    x = np.asarray(x, dtype=np.float64)
    return np.concatenate([vessel.bis.eta_to_bis(x[..., :3]), vessel.bis.nu_to_bis(x[..., 3:])], axis=-1)


def x_from_bis(vessel: Vessel, x_bis: np.ndarray) -> np.ndarray:
    """``[eta, nu]`` (..., 6) Bis -> SI."""
    x_bis = np.asarray(x_bis, dtype=np.float64)
    return np.concatenate([vessel.bis.eta_from_bis(x_bis[..., :3]), vessel.bis.nu_from_bis(x_bis[..., 3:])], axis=-1)


def observer_step_si(
    x_hat: np.ndarray, y: np.ndarray, tau: np.ndarray, dt: float, vessel: Vessel, gains: ObserverGains
) -> np.ndarray:
    """:func:`observer_step` with SI signals: ``x_hat`` (N, 6) [m, m, rad, m/s, m/s, rad/s], ``y`` (N, 3)
    [m, m, rad], ``tau`` (N, 3) [N, N, N m], ``dt`` [s]. Returns the new SI estimate (N, 6)."""
    bis = vessel.bis
    xb = observer_step(
        x_to_bis(vessel, x_hat), bis.eta_to_bis(y), bis.tau_to_bis(tau), float(bis.time_to_bis(dt)), gains
    )
    return x_from_bis(vessel, xb)


class NonlinearObserver:
    """Stateful, batched wrapper of (10)-(11) with an SI boundary.

    Example::

        obs = NonlinearObserver(SUPPLY_VESSEL, n=1)
        obs.reset(eta0)                       # eta_hat = eta0, nu_hat = 0
        obs.step(y, tau, dt=0.1)              # advance over one sample with y and tau held
        obs.eta_hat, obs.nu_hat               # (N, 3) SI estimates

    Args:
        vessel: the model the observer is built on (certainty equivalence; pass a different one to
            study model error).
        config: :class:`ObserverConfig` (default: the paper's values, ``design="paper"``).
        n: number of parallel estimates N.
    """

    def __init__(self, vessel: Vessel, config: ObserverConfig | None = None, n: int = 1) -> None:
        self.vessel = vessel
        self.config = config or ObserverConfig()
        self.gains = observer_gains(vessel, self.config)
        self.n = int(n)
        self.x_hat = np.zeros((self.n, 6))

    @property
    def eta_hat(self) -> np.ndarray:
        """(N, 3) position/heading estimate [m, m, rad] (heading continuous)."""
        return self.x_hat[:, :3].copy()

    @property
    def nu_hat(self) -> np.ndarray:
        """(N, 3) body velocity estimate [m/s, m/s, rad/s]."""
        return self.x_hat[:, 3:].copy()

    def reset(self, eta0: np.ndarray, nu0: np.ndarray | None = None, mask: np.ndarray | None = None) -> None:
        """Set ``eta_hat = eta0`` (N, 3) or (3,) and ``nu_hat = nu0`` (default 0) where ``mask`` (N,) is True."""
        eta0 = np.broadcast_to(np.asarray(eta0, dtype=np.float64), (self.n, 3))
        nu0 = np.zeros((self.n, 3)) if nu0 is None else np.broadcast_to(np.asarray(nu0, dtype=np.float64), (self.n, 3))
        m = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.x_hat[m, :3] = eta0[m]
        self.x_hat[m, 3:] = nu0[m]

    def step(self, y: np.ndarray, tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance by ``dt`` [s] with measurement ``y`` [m, m, rad] and applied ``tau`` [N, N, N m] held
        (pass :func:`midpoint_measurement` of consecutive samples for the second-order accurate timing).

        Returns the new ``(eta_hat, nu_hat)``, each (N, 3) SI.
        """
        y = np.broadcast_to(np.asarray(y, dtype=np.float64), (self.n, 3))
        tau = np.broadcast_to(np.asarray(tau, dtype=np.float64), (self.n, 3))
        self.x_hat = observer_step_si(self.x_hat, y, tau, dt, self.vessel, self.gains)
        return self.eta_hat, self.nu_hat


__all__ = [
    "DESIGNS",
    "K2_FORMS",
    "NonlinearObserver",
    "ObserverConfig",
    "ObserverGains",
    "lyapunov_P2",
    "midpoint_measurement",
    "observer_derivative",
    "observer_gains",
    "observer_step",
    "observer_step_si",
    "riccati_gains",
    "unwrap_to",
    "wrap",
    "x_from_bis",
    "x_to_bis",
]
