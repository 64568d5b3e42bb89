"""Vessel data: the two ships of Fossen & Grøvlen (1998) and the Bis scaling.

The paper gives its models as non-dimensional "Bis" matrices (Fossen, *Guidance and Control of
Ocean Vehicles*, 1994): mass unit ``m``, length unit ``L`` and time unit ``sqrt(L/g)``. The
simulator runs in SI units; the reference controller is designed on the Bis model and converts
its signals at the boundary (see ``../shared/paper-notes.md``, "Units").

Bis scaling with ``T = diag(1, 1, 1/L)``::

    M = m T^-1 M'' T^-1,   D = m sqrt(g/L) T^-1 D'' T^-1,   K = (m g / L) T^-1 K'' T^-1
    eta = diag(L, L, 1) eta'',   nu = diag(sqrt(gL), sqrt(gL), sqrt(g/L)) nu''
    tau = diag(m g, m g, m g L) tau'',   t = sqrt(L/g) t''

Eigenvalues of ``A2 = -M^-1 D`` scale by ``sqrt(g/L)``; time constants follow (73).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dp_gym.registry import lookup
from dp_gym.thrusters import ThrusterConfig, azimuth_column, supply_thrusters, tanker_thrusters

G: float = 9.81
"""Acceleration of gravity used by the Bis system [m/s^2] (the paper's value)."""


def _as_matrix(name: str, value: Any) -> np.ndarray:
    a = np.array(value, dtype=np.float64)
    if a.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has non-finite entries: {a.tolist()}")
    a.setflags(write=False)
    return a


def _as_positive_scalar(name: str, value: Any, hi: float = np.inf, unit: str = "") -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0.0 or v > hi:
        allowed = "finite and > 0" if hi == np.inf else f"in (0, {hi:g}] {unit}".rstrip()
        raise ValueError(f"{name} must be {allowed}, got {v}")
    return v


MASS_MAX: float = 1e10
"""Largest displacement mass [kg] (the largest ships displace ~7e8 kg); scale models down to grams are allowed."""
L_MAX: float = 1e4
"""Longest hull [m]."""
M_COND_MAX: float = 1e8
"""Largest condition number of ``M''`` (the paper's vessels: 15 and 17): beyond it ``M^-1`` is numerically
meaningless."""
MIN_FULL_THRUST_ACCEL: tuple[float, float, float] = (1e-6, 1e-6, 1e-8)
"""Least acceleration that full thrust in one DOF gives the vessel at rest, ``(M^-1)_ii tau_max_i``
[m/s^2, m/s^2, rad/s^2]: 1 mm/s gained in 1000 s (the paper's vessels: >= 0.027 m/s^2 and 5e-4 rad/s^2). Below
it full thrust does not move the ship (``mass=1e300`` or ``tau_max=1e-300`` made it bit-equal to zero thrust)."""


@dataclass(frozen=True)
class BisScale:
    """Bis normalisation for a hull of length ``L`` [m] and mass ``mass`` [kg].

    All ``to_bis``/``from_bis`` methods accept arrays whose last axis has length 3
    (``eta``: [x, y, psi], ``nu``: [u, v, r], ``tau``: [X, Y, N]).
    """

    L: float
    mass: float
    g: float = G

    @property
    def time(self) -> float:
        """Time unit sqrt(L/g) [s]."""
        return float(np.sqrt(self.L / self.g))

    @property
    def eta_unit(self) -> np.ndarray:
        """SI value of one Bis unit of eta: [m, m, rad]."""
        return np.array([self.L, self.L, 1.0])

    @property
    def nu_unit(self) -> np.ndarray:
        """SI value of one Bis unit of nu: [m/s, m/s, rad/s]."""
        v = np.sqrt(self.g * self.L)
        return np.array([v, v, np.sqrt(self.g / self.L)])

    @property
    def tau_unit(self) -> np.ndarray:
        """SI value of one Bis unit of tau: [N, N, N m]."""
        f = self.mass * self.g
        return np.array([f, f, f * self.L])

    # --- signals -------------------------------------------------------------------------
    def eta_to_bis(self, eta: np.ndarray) -> np.ndarray:
        return np.asarray(eta) / self.eta_unit

    def eta_from_bis(self, eta_bis: np.ndarray) -> np.ndarray:
        return np.asarray(eta_bis) * self.eta_unit

    def nu_to_bis(self, nu: np.ndarray) -> np.ndarray:
        return np.asarray(nu) / self.nu_unit

    def nu_from_bis(self, nu_bis: np.ndarray) -> np.ndarray:
        return np.asarray(nu_bis) * self.nu_unit

    def tau_to_bis(self, tau: np.ndarray) -> np.ndarray:
        return np.asarray(tau) / self.tau_unit

    def tau_from_bis(self, tau_bis: np.ndarray) -> np.ndarray:
        return np.asarray(tau_bis) * self.tau_unit

    def time_to_bis(self, t: float | np.ndarray) -> float | np.ndarray:
        return t / self.time

    def time_from_bis(self, t_bis: float | np.ndarray) -> float | np.ndarray:
        return t_bis * self.time

    # --- matrices ------------------------------------------------------------------------
    @property
    def _Tinv(self) -> np.ndarray:
        return np.diag([1.0, 1.0, self.L])

    def M_from_bis(self, M_bis: np.ndarray) -> np.ndarray:
        return self.mass * self._Tinv @ M_bis @ self._Tinv

    def D_from_bis(self, D_bis: np.ndarray) -> np.ndarray:
        return self.mass * np.sqrt(self.g / self.L) * self._Tinv @ D_bis @ self._Tinv

    def K_from_bis(self, K_bis: np.ndarray) -> np.ndarray:
        return self.mass * self.g / self.L * self._Tinv @ K_bis @ self._Tinv

    def M_to_bis(self, M: np.ndarray) -> np.ndarray:
        T = np.diag([1.0, 1.0, 1.0 / self.L])
        return T @ M @ T / self.mass

    def D_to_bis(self, D: np.ndarray) -> np.ndarray:
        T = np.diag([1.0, 1.0, 1.0 / self.L])
        return T @ D @ T / (self.mass * np.sqrt(self.g / self.L))

    def K_to_bis(self, K: np.ndarray) -> np.ndarray:
        T = np.diag([1.0, 1.0, 1.0 / self.L])
        return T @ K @ T / (self.mass * self.g / self.L)


@dataclass(frozen=True, eq=False)
class Vessel:
    """A 3-DOF DP vessel model (1)-(5), stored as Bis data plus SI matrices derived from it.

    Attributes:
        name: short identifier.
        L: length between perpendiculars [m] (the Bis length unit).
        mass: displacement mass [kg] (the Bis mass unit).
        M_bis, D_bis, K_bis: non-dimensional inertia, damping and mooring matrices.
        tau_max: thrust limits per DOF [N, N, N m]; the env scales actions in [-1, 1] by these.
        description: provenance of the data and of the thrust limits.
        thrusters: the vessel's :class:`ThrusterConfig` (None: generalised-force actuation only); copies made
            with :meth:`with_model_error` or :meth:`renamed` keep it.

    Derived (SI): ``M, D, K`` [kg, kg m^2, ...], ``M_inv``, ``A1 = -M^-1 K``, ``A2 = -M^-1 D``,
    ``B = M^-1`` (8), and the same triple in Bis units (``A1_bis``, ``A2_bis``, ``B_bis``).

    Construction refuses wrong shapes, non-finite values, a non-symmetric or non-positive-definite (or
    ill-conditioned: :data:`M_COND_MAX`) M, a K that is not symmetric positive semi-definite, L, mass or limits
    outside their ranges (:data:`L_MAX`, :data:`MASS_MAX`), a D with a negative diagonal entry, a D whose
    symmetric part is not positive definite (motion that gains energy without thrust) unless the vessel is
    declared ``dissipative=False``, and thrust limits that cannot move the ship
    (:data:`MIN_FULL_THRUST_ACCEL`); each with a :class:`ValueError` naming the field and the rule.

    ``dissipative``: True (default) requires ``x^T D x > 0`` for every ``x != 0``; False declares a linear model
    that is not (a course-unstable hull's linearised sway-yaw damping, as the paper's tanker (70), whose D has
    the eigenvalue -0.020, or a frictionless test body with D = 0): then only D's diagonal must be >= 0.
    """

    name: str
    L: float
    mass: float
    M_bis: np.ndarray
    D_bis: np.ndarray
    K_bis: np.ndarray
    tau_max: np.ndarray
    description: str = ""
    g: float = G
    thrusters: ThrusterConfig | None = None
    dissipative: bool = True
    # derived, filled in __post_init__
    bis: BisScale = field(init=False, repr=False)
    M: np.ndarray = field(init=False, repr=False)
    D: np.ndarray = field(init=False, repr=False)
    K: np.ndarray = field(init=False, repr=False)
    M_inv: np.ndarray = field(init=False, repr=False)
    A1: np.ndarray = field(init=False, repr=False)
    A2: np.ndarray = field(init=False, repr=False)
    B: np.ndarray = field(init=False, repr=False)
    A1_bis: np.ndarray = field(init=False, repr=False)
    A2_bis: np.ndarray = field(init=False, repr=False)
    B_bis: np.ndarray = field(init=False, repr=False)
    fastest_mode: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        s = object.__setattr__
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("vessel name must be a non-empty string")
        s(self, "L", _as_positive_scalar("L", self.L, L_MAX, "m"))
        s(self, "mass", _as_positive_scalar("mass", self.mass, MASS_MAX, "kg"))
        if not isinstance(self.dissipative, bool | np.bool_):
            raise TypeError(f"vessel dissipative must be true or false, got {self.dissipative!r}")
        s(self, "dissipative", bool(self.dissipative))
        s(self, "g", _as_positive_scalar("g", self.g))
        M = _as_matrix("M_bis", self.M_bis)
        D = _as_matrix("D_bis", self.D_bis)
        K = _as_matrix("K_bis", self.K_bis)
        if not np.allclose(M, M.T, rtol=0.0, atol=1e-12):
            raise ValueError(f"M_bis must be symmetric (low-speed DP assumption), got {M.tolist()}")
        eig_m = np.linalg.eigvalsh(M)
        if eig_m.min() <= 0.0:
            raise ValueError(f"M_bis must be positive definite; its eigenvalues are {eig_m.tolist()}")
        if eig_m.max() / eig_m.min() > M_COND_MAX:
            raise ValueError(f"M_bis is ill-conditioned (condition number {eig_m.max() / eig_m.min():.3g} > "
                             f"{M_COND_MAX:g}); its eigenvalues are {eig_m.tolist()}")
        d_diag = np.diag(D)
        if np.any(d_diag < 0.0):
            raise ValueError(f"D_bis must have a non-negative diagonal (no negative damping), got {d_diag.tolist()}")
        eig_d = np.linalg.eigvalsh(0.5 * (D + D.T))
        if self.dissipative and eig_d.min() <= 0.0:
            raise ValueError(f"D_bis must be positive definite in its symmetric part (x^T D x > 0: no motion gains "
                             f"energy without thrust); eigenvalues of (D + D^T)/2: {eig_d.tolist()}. A linearised "
                             f"course-unstable hull may declare dissipative=False")
        if not np.allclose(K, K.T, rtol=0.0, atol=1e-12):
            raise ValueError(f"K_bis must be symmetric, got {K.tolist()}")
        eig_k = np.linalg.eigvalsh(K)
        if eig_k.min() < -1e-15:
            raise ValueError(f"K_bis must be positive semi-definite; its eigenvalues are {eig_k.tolist()}")
        tmax = np.array(self.tau_max, dtype=np.float64)
        if tmax.shape != (3,):
            raise ValueError(f"tau_max must have shape (3,), got {tmax.shape}")
        if not np.all(np.isfinite(tmax)) or np.any(tmax <= 0.0):
            raise ValueError(f"tau_max must be finite and > 0 in every DOF, got {tmax.tolist()}")
        tmax.setflags(write=False)
        s(self, "M_bis", M)
        s(self, "D_bis", D)
        s(self, "K_bis", K)
        s(self, "tau_max", tmax)
        bis = BisScale(self.L, self.mass, self.g)
        s(self, "bis", bis)

        def ro(a: np.ndarray) -> np.ndarray:
            a = np.ascontiguousarray(a, dtype=np.float64)
            a.setflags(write=False)
            return a

        M_si, D_si, K_si = bis.M_from_bis(M), bis.D_from_bis(D), bis.K_from_bis(K)
        M_inv = np.linalg.inv(M_si)
        s(self, "M", ro(M_si))
        s(self, "D", ro(D_si))
        s(self, "K", ro(K_si))
        s(self, "M_inv", ro(M_inv))
        s(self, "A1", ro(-M_inv @ K_si))  # (8)
        s(self, "A2", ro(-M_inv @ D_si))  # (8)
        s(self, "B", ro(M_inv))  # (8)
        M_bis_inv = np.linalg.inv(M)
        accel = np.abs(np.diag(M_inv)) * tmax
        if not np.all(accel >= MIN_FULL_THRUST_ACCEL):
            raise ValueError(f"tau_max {tmax.tolist()} cannot move vessel {self.name!r} (mass {self.mass:g} kg): "
                             f"full thrust accelerates it by {accel.tolist()} [m/s^2, m/s^2, rad/s^2], at least "
                             f"{list(MIN_FULL_THRUST_ACCEL)} needed")
        s(self, "A1_bis", ro(-M_bis_inv @ K))
        s(self, "A2_bis", ro(-M_bis_inv @ D))
        s(self, "B_bis", ro(M_bis_inv))
        # the fastest mode of the unforced linear model (8), x' = [[0, I], [A1, A2]] x [rad/s]: bounds the RK4 step
        s(self, "fastest_mode", float(np.abs(np.linalg.eigvals(np.block([[np.zeros((3, 3)), np.eye(3)],
                                                                         [self.A1, self.A2]]))).max()))

    # ---------------------------------------------------------------------------------------
    @classmethod
    def from_bis(
        cls,
        name: str,
        M: Any,
        D: Any,
        K: Any | None = None,
        *,
        L: float,
        mass: float,
        tau_max: Any,
        description: str = "",
        thrusters: ThrusterConfig | None = None,
        dissipative: bool = True,
    ) -> Vessel:
        """Build a vessel from any Bis data set (K defaults to zero: no mooring)."""
        return cls(
            name=name,
            L=L,
            mass=mass,
            M_bis=M,
            D_bis=D,
            K_bis=np.zeros((3, 3)) if K is None else K,
            tau_max=tau_max,
            description=description,
            thrusters=thrusters,
            dissipative=dissipative,
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Vessel:
        """Build from a mapping with keys ``name, L, mass, M, D, K, tau_max, description, thrusters`` (``K``
        absent or None: no mooring; ``thrusters`` absent or None: generalised-force actuation only).

        Unknown keys, entries that are not real numbers and a negative damping (diagonal of ``D``) are refused
        with a message naming them; construction then checks shapes, finiteness and a positive definite ``M``.
        """
        allowed = {"name", "L", "mass", "M", "D", "K", "tau_max", "description", "thrusters", "dissipative"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"unknown vessel keys {unknown}; allowed: {sorted(allowed)}")
        missing = sorted({"name", "L", "mass", "M", "D", "tau_max"} - set(data))
        if missing:
            raise ValueError(f"vessel data is missing {missing}")
        for key in ("L", "mass", "M", "D", "K", "tau_max"):  # real numbers only: no bool, str or None entries
            if key == "K" and data.get("K") is None:
                continue
            bad = [x for x in np.ravel(np.array(data[key], dtype=object))
                   if isinstance(x, bool | np.bool_) or not isinstance(x, int | float | np.integer | np.floating)]
            if bad:
                raise TypeError(f"vessel {key} must hold real numbers, got {bad[0]!r} ({type(bad[0]).__name__})")
        d_diag = np.diag(np.array(data["D"], dtype=np.float64)) if np.shape(data["D"]) == (3, 3) else np.zeros(3)
        if np.any(d_diag < 0):
            raise ValueError(f"vessel D must have a non-negative diagonal (no negative damping), got {d_diag.tolist()}")
        return cls.from_bis(
            data["name"],
            data["M"],
            data["D"],
            data.get("K"),
            L=data["L"],
            mass=data["mass"],
            tau_max=data["tau_max"],
            description=data.get("description", ""),
            thrusters=None if data.get("thrusters") is None else ThrusterConfig.from_dict(data["thrusters"]),
            dissipative=data.get("dissipative", True),
        )

    def with_model_error(self, m_scale: float = 1.0, d_scale: float = 1.0, name: str | None = None) -> Vessel:
        """A copy with M and D scaled (for model-mismatch studies of model-based controllers); each scale a finite
        number > 0 (a ValueError naming it otherwise: ``d_scale=-1`` would be a damping that feeds energy in)."""
        for key, v in (("m_scale", m_scale), ("d_scale", d_scale)):
            if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.integer | np.floating) \
                    or not np.isfinite(v) or v <= 0:
                raise ValueError(f"with_model_error: {key} must be a finite number > 0, got {v!r}")
        return Vessel(
            name=name or f"{self.name}-M{m_scale:g}-D{d_scale:g}",
            L=self.L,
            mass=self.mass,
            M_bis=self.M_bis * m_scale,
            D_bis=self.D_bis * d_scale,
            K_bis=self.K_bis,
            tau_max=self.tau_max,
            description=f"{self.description} (M x {m_scale:g}, D x {d_scale:g})",
            g=self.g,
            thrusters=self.thrusters,
            dissipative=self.dissipative,
        )

    def renamed(self, name: str) -> Vessel:
        """The same vessel (thrusters included) under another name."""
        return dataclasses.replace(self, name=name)

    @property
    def eig_A2_bis(self) -> np.ndarray:
        """Eigenvalues of the non-dimensional A2 = -M''^-1 D'' (72), sorted by real part."""
        ev = np.linalg.eigvals(self.A2_bis)
        return ev[np.argsort(ev.real)]

    @property
    def time_constants(self) -> np.ndarray:
        """Dimensional time constants T_i = -sqrt(L/g) / lambda_i (73) [s], order of eig_A2_bis."""
        return -self.bis.time / self.eig_A2_bis.real

    @property
    def course_stable(self) -> bool:
        """True when A2 is Hurwitz (the paper's observer assumption)."""
        return bool(np.all(self.eig_A2_bis.real < 0.0))

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "L": self.L,
            "mass": self.mass,
            "M": self.M_bis.tolist(),
            "D": self.D_bis.tolist(),
            "K": self.K_bis.tolist(),
            "tau_max": self.tau_max.tolist(),
            "description": self.description,
            **({} if self.thrusters is None else {"thrusters": self.thrusters.to_dict()}),
            **({} if self.dissipative else {"dissipative": False}),
        }

    def __reduce__(self):  # pickle through the public constructor (derived fields are recomputed)
        return (
            _rebuild_vessel,
            (self.name, self.L, self.mass, self.M_bis, self.D_bis, self.K_bis, self.tau_max, self.description, self.g,
             self.thrusters, self.dissipative),
        )


def _rebuild_vessel(name, L, mass, M, D, K, tau_max, description, g, thrusters=None, dissipative=True) -> Vessel:
    return Vessel(name, L, mass, M, D, K, tau_max, description, g, thrusters, dissipative)


# --- the paper's two vessels ----------------------------------------------------------------

SUPPLY_VESSEL = Vessel.from_bis(
    "supply",
    M=[[1.1274, 0.0, 0.0], [0.0, 1.8902, -0.0744], [0.0, -0.0744, 0.1278]],  # (74)
    D=[[0.0358, 0.0, 0.0], [0.0, 0.1183, -0.0124], [0.0, -0.0041, 0.0308]],  # (75)
    K=None,
    L=76.2,
    mass=6.0e6,
    # Marine Systems Simulator thruster set for this hull: 4 tunnel thrusters of 200 kN at
    # x = 30, 22, -22, -30 m and 2 main propellers of ~799 kN at x = -L/2, y = +-8 m.
    # |X| <= 2 * 799 kN, |Y| <= 4 * 200 kN, |N| <= 200 kN * (30 + 22 + 22 + 30) m (tunnels alone).
    tau_max=[1.598e6, 0.8e6, 20.8e6],
    description=(
        "Offshore supply vessel, Fossen & Grovlen (1998) eqs. (74)-(75), L = 76.2 m; mass 6.0e6 kg as in "
        "the Marine Systems Simulator's supply.m for the same Bis data; thrust limits from its thruster "
        "configuration (2 x 799 kN main propellers, 4 x 200 kN tunnel thrusters)."
    ),
    thrusters=supply_thrusters(),
)

MOORED_TANKER = Vessel.from_bis(
    "tanker",
    M=[[1.0852, 0.0, 0.0], [0.0, 2.0575, -0.4087], [0.0, -0.4087, 0.2153]],  # (69)
    D=[[0.0865, 0.0, 0.0], [0.0, 0.0762, 0.1510], [0.0, 0.0151, 0.0031]],  # (70)
    K=np.diag([0.0389, 0.0266, 0.0]),  # (71)
    L=200.6,
    mass=7.0e7,
    # ASSUMPTION (no source gives the tanker's mass or thrusters): a 200 m tanker of ~70 000 t
    # displacement with a thruster-assisted mooring package of two 1.5 MN main propellers/azimuths
    # (|X| <= 3 MN) and four 0.6 MN tunnel thrusters at about +-80 m (|Y| <= 2.4 MN,
    # |N| <= 4 * 0.6 MN * 80 m = 192 MN m). With K (71) the mooring restoring force at a 10 m offset
    # is 1.33 MN in surge and 0.91 MN in sway, so these limits can hold the paper's (-10, 10) start.
    tau_max=[3.0e6, 2.4e6, 1.92e8],
    description=(
        "Moored tanker, Fossen & Grovlen (1998) eqs. (69)-(71), L = 200.6 m; ASSUMED mass 7.0e7 kg and "
        "thrust limits X 3 MN, Y 2.4 MN, N 192 MN m (2 x 1.5 MN main thrust, 4 x 0.6 MN tunnels at "
        "+-80 m); course-unstable (eig A2 = +0.0212 in Bis units)."
    ),
    thrusters=tanker_thrusters(),
    dissipative=False,  # (70) has the eigenvalue -0.020 (course-unstable hull)
)

# --- the offshore supply vessel with azimuth thrusters (Fossen's MSS osv.m) -----------------------------------
# Marine Systems Simulator, VESSELS/osv.m and VESSELS/SIMosv.m (T. I. Fossen, 2024-03-25); 3-DOF (surge, sway,
# yaw) part of its 6-DOF model, linear low-speed damping (the DP regime).
OSV_L = 83.0  # length [m] (osv.m)
OSV_B, OSV_T, OSV_CB, OSV_RHO = 18.0, 5.0, 0.65, 1025.0  # beam, draught [m], block coefficient, rho (osv.m)
OSV_MASS = OSV_RHO * OSV_CB * OSV_L * OSV_B * OSV_T  # m = rho nabla, nabla = Cb L B T (osv.m) = 4.977e6 kg
_OSV_XG = -4.5  # x of the centre of gravity from the origin [m] (osv.m r_bg)
_OSV_R66 = 0.25 * OSV_L  # radius of gyration in yaw [m] (osv.m R66)
# M = MRB + MA in the origin: MRB(2,6) = m x_g, I_z = m (R66^2 + x_g^2) (MSS rbody.m); MA 3-DOF entries of
# osv.m's MA = 1e10 * [0.0001 ..; 0.0003 .. -0.0006; .. 0.1156] (zero-frequency added mass of a look-alike hull)
_OSV_M = np.array([
    [OSV_MASS + 1e6, 0.0, 0.0],
    [0.0, OSV_MASS + 3e6, OSV_MASS * _OSV_XG - 6e6],
    [0.0, OSV_MASS * _OSV_XG - 6e6, OSV_MASS * (_OSV_R66**2 + _OSV_XG**2) + 1.156e9],
])
# D = diag(M11 / T1, M22 / T2, M66 / T6), T1 = T2 = 100 s, T6 = 1 s (osv.m via MSS Dmtrx.m; the surge entry is
# the low-speed limit of osv.m's blended forceSurgeDamping, sigma = 1; the quadratic and cross-flow drag of osv.m
# are left out: the linear DP model of the paper)
_OSV_D = np.diag([_OSV_M[0, 0] / 100.0, _OSV_M[1, 1] / 100.0, _OSV_M[2, 2] / 1.0])
OSV_AZIMUTH_LIMIT = math.radians(60.0)  # |alpha| <= 60 deg (SIMosv.m az_max)
OSV_AZIMUTH_RATE = 0.3  # [rad/s] (SIMosv.m max_rate_alpha)
OSV_THRUST_RATE = 0.3  # [fraction of the limit per s] (SIMosv.m max_rate_u, on the normalised thrust)
OSV_AZIMUTH_ANGLE0 = math.radians(28.0)  # SIMosv.m alpha0 = [-28, 28] deg (minimises cond T(alpha))


def osv_thrusters() -> ThrusterConfig:
    """The OSV's two bow tunnel thrusters (300 kN at x = 37, 35 m) and two stern azimuths (655 kN at
    x = -L/2, y = +-7 m), reversible (SIMosv.m: K_max, l_x, l_y, u in [-1, 1]; one version of osv.m itself lists
    420 kN for the starboard azimuth, SIMosv.m's allocation uses 655 kN for both, taken here).

    The azimuths turn at most 0.3 rad/s and never point more than 60 deg off the x axis (SIMosv.m ``az_max``),
    written as the forbidden sector of half width 120 deg centred aft; with reversible thrust that leaves the
    directions within 60 deg of ahead and astern. The sector also keeps each stern azimuth's race off the other
    (they sit on one transverse line; forbidden sectors for thruster-thruster interaction: Johansen & Fossen
    2013). Initial angles -28 deg (y = +7 m, starboard) and +28 deg (y = -7 m, port): SIMosv.m's ``alpha0``.
    """
    x_az = -OSV_L / 2.0
    pos = np.array([[37.0, 0.0], [35.0, 0.0], [x_az, 7.0], [x_az, -7.0]])  # SIMosv.m l_x, l_y
    angle = np.array([math.pi / 2.0, math.pi / 2.0, -OSV_AZIMUTH_ANGLE0, OSV_AZIMUTH_ANGLE0])
    cols = [[0.0, 1.0, 37.0], [0.0, 1.0, 35.0],
            azimuth_column(angle[2], *pos[2]), azimuth_column(angle[3], *pos[3])]
    sector = ((math.pi, math.pi - OSV_AZIMUTH_LIMIT),)
    return ThrusterConfig(
        names=("bow tunnel 1 (x=37m)", "bow tunnel 2 (x=35m)", "stern azimuth starboard (y=7m)",
               "stern azimuth port (y=-7m)"),
        B=np.array(cols).T,
        f_max=np.array([300e3, 300e3, 655e3, 655e3]),  # SIMosv.m K_max [N]
        kinds=("fixed", "fixed", "azimuth", "azimuth"),
        position=pos,
        angle=angle,
        angle_rate=np.array([0.0, 0.0, OSV_AZIMUTH_RATE, OSV_AZIMUTH_RATE]),
        forbidden=((), (), sector, sector),
    )


_OSV_BIS = BisScale(OSV_L, OSV_MASS)
OSV_VESSEL = Vessel.from_bis(
    "osv",
    M=_OSV_BIS.M_to_bis(_OSV_M),
    D=_OSV_BIS.D_to_bis(_OSV_D),
    K=None,
    L=OSV_L,
    mass=OSV_MASS,
    # per-DOF maxima of the thrusters (each DOF alone, the others free): |X| <= 2 x 655 kN (azimuths ahead),
    # |Y| <= 2 x 300 kN + 2 x 655 kN sin 60 deg, |N| <= 300 kN (37 + 35) m + 2 x 655 kN (41.5 sin 60 + 7 cos 60) m
    tau_max=[1.31e6, 0.6e6 + 1.31e6 * math.sin(OSV_AZIMUTH_LIMIT),
             300e3 * 72.0 + 1.31e6 * (41.5 * math.sin(OSV_AZIMUTH_LIMIT) + 7.0 * math.cos(OSV_AZIMUTH_LIMIT))],
    description=(
        "Offshore supply vessel of the Marine Systems Simulator (osv.m, SIMosv.m; Fossen 2021): L = 83 m, "
        "B = 18 m, T = 5 m, m = 4.98e6 kg; M = MRB + MA and linear damping (T1 = T2 = 100 s, T6 = 1 s) of its "
        "3-DOF part; two 300 kN bow tunnels, two 655 kN stern azimuths (|alpha| <= 60 deg, 0.3 rad/s)."
    ),
    thrusters=osv_thrusters(),
)

VESSELS: dict[str, Vessel] = {v.name: v for v in (SUPPLY_VESSEL, MOORED_TANKER, OSV_VESSEL)}

#: Redundancy groups of the built-in vessels' thrusters (indices into ``vessel.thrusters``): what one worst-case
#: single failure loses ([2.4.7] of DNV-ST-0111: a switchboard, with everything it feeds). ASSUMPTION (neither the
#: paper nor the Marine Systems Simulator gives the power system): a two-way split, each switchboard feeding one
#: forward and one aft tunnel thruster and one main propeller, the usual DP2 layout of a supply vessel.
REDUNDANCY_GROUPS: dict[str, dict[str, tuple[int, ...]]] = {
    # supply: tunnels at x = 30, 22, -22, -30 m (0-3), mains at y = +8 (starboard, 4) and -8 m (port, 5)
    "supply": {"switchboard A": (0, 2, 4), "switchboard B": (1, 3, 5)},
    # tanker: tunnels at x = 84, 76, -76, -84 m (0-3), mains at y = +6 (4) and -6 m (5)
    "tanker": {"switchboard A": (0, 2, 4), "switchboard B": (1, 3, 5)},
}


def redundancy_groups(vessel: Vessel | str) -> dict[str, tuple[int, ...]]:
    """The redundancy groups of a built-in vessel (name -> thruster indices); ``{}`` for any other vessel."""
    name = vessel if isinstance(vessel, str) else vessel.name
    return dict(REDUNDANCY_GROUPS.get(name, {}))


def get_vessel(name: str | Vessel | Mapping[str, Any]) -> Vessel:
    """Look up a built-in vessel by name (``"supply"``, ``"tanker"``, ``"osv"``).

    A :class:`Vessel` passes through; a mapping is built with :meth:`Vessel.from_dict`.
    """
    if isinstance(name, Vessel):
        return name
    if isinstance(name, Mapping):
        return Vessel.from_dict(name)
    return lookup(VESSELS, name, "vessel")


__all__ = ["G", "L_MAX", "MASS_MAX", "MIN_FULL_THRUST_ACCEL", "MOORED_TANKER", "M_COND_MAX", "OSV_VESSEL",
           "REDUNDANCY_GROUPS", "SUPPLY_VESSEL", "VESSELS", "BisScale", "Vessel", "get_vessel", "osv_thrusters",
           "redundancy_groups"]
