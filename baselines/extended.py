"""Extended reference policy: passive observer (waves + bias) + the paper's backstepping law with bias feedforward.

Beyond Fossen & Grøvlen (1998), who note that "extensions to wave filtering and bias state estimation also must be
made": the observer is the passive nonlinear observer of Fossen & Strand (1999) (:mod:`dp_gym.estimators.passive`),
and the control law is the paper's vectorial observer backstepping (28)-(50) (:mod:`baselines.backstepping`, the
same design values as :class:`baselines.reference.ReferencePolicy`) with the estimated bias entering the model::

    nu_dot = A1 eta + A2 nu + B tau + B J^T(y) b                  (7) + the bias of (FS-4)
    phi_b  = phi (44) + J(y) B J^T(y) b_hat                        (44) with the bias term
    tau    = -B^-1 J^T(y) (phi_b + C2 z2 + D2 z2 + z1)             (45)
           = tau_paper - J^T(y) b_hat                              (feedforward cancellation of the bias)

fed with the wave-filtered estimates ``eta_hat``, ``nu_hat`` of (FS-2), (FS-4) (Bis inside the law, SI outside, as
in the reference policy). With ``b_hat -> b`` the closed loop is the paper's, so a constant current or wind force no
longer leaves a position offset (the paper's law does: with no integral action its steady state needs ``z1 != 0``).

Protocol: SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)``, batched over N envs, the
observer and reference-model state carried in ``state`` (N, 30)::

    state[:, 0:15]   passive-observer state [xi_1, xi_2, eta_hat, b_hat, nu_hat] (see dp_gym.estimators.passive) SI
    state[:, 15:18]  the last call's measurement y = [x, y, psi]                 [m, m, rad] (psi continuous)
    state[:, 18:21]  the force applied after the last call                       [N, N, N m]
    state[:, 21:30]  reference-model state [eta_d, eta_d_dot, eta_d_ddot]        SI

Rows where ``episode_start`` is True (all rows when ``state`` is None) restart from the observation: ``eta_hat = y``,
``nu_hat = b_hat = xi = 0``, the reference model at rest at ``y``. One call follows the reference policy's timing:
the observer is propagated ``t_{k-1} -> t_k`` with ``tau_{k-1}`` and the midpoint measurement held, the reference is
the reference policy's (the limited 3rd-order model on set-points, the observed trajectory otherwise), and
``a = clip(tau / tau_max, -1, 1)`` (or ``"scale"``, from the reference config). In a DGPS outage (``-v1`` / ``-v2``
observations: the fix flag; the last fix is held) the observer dead-reckons in position: no innovation from the
held fix, the gyro still corrects the heading, as the paper policy's observer does (before this round's fix the
compiled step fed the stale fix to the observer, which then held the vessel's *estimate* on station while it
drifted).

The whole step is one compiled loop over rows (:func:`extended_step_rows`: the compiled passive observer
:func:`dp_gym.estimators.passive_rows.passive_step_row`, the reference policy's compiled reference, law and
saturation); its numpy form, observer by ``F_matrix``, is the test oracle ``tests/oracle/extended_policy.py``.

Observer tuning (:class:`dp_gym.estimators.passive.PassiveObserverConfig`): the wave peak frequency ``w0`` is
``2 pi / wave_period`` when the env has waves, otherwise the observer is a pure bias observer (no wave states).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numba
import numpy as np

from baselines.backstepping import law_row, law_work
from baselines.reference import ReferenceConfig, ReferencePolicy
from baselines.reference_loop import reference_signals_row, saturate_row
from baselines.reference_models import STATE_DIM as REF_DIM
from baselines.reference_models import init_state
from dp_gym.envs.observation import split
from dp_gym.estimators.passive import (
    PassiveObserver,
    PassiveObserverConfig,
    PassiveObserverGains,
    wave_frequency_from_env,
)
from dp_gym.estimators.passive_rows import passive_constants, passive_step_row, passive_work
from dp_gym.layout import Layout
from dp_gym.policy import BatchedPolicy, PredictArgs, env_attr, fix_mask
from dp_gym.vessel import Vessel

#: the policy state (SI), one row per env
STATE = Layout("extended_policy.state", (
    ("x_hat", 15),  # passive-observer state [xi_1, xi_2, eta_hat, b_hat, nu_hat]
    ("y_prev", 3),  # the last call's measurement (heading continuous)
    ("tau_prev", 3),  # the force applied after the last call [N, N, N m]
    ("ref", REF_DIM),  # reference-model state [eta_d, eta_d_dot, eta_d_ddot]
))
EST = slice(0, PassiveObserver.state_size)  # the passive observer's state [x_hat (15), y_prev (3)]
Y_PREV = STATE.sl("y_prev")
TAU_PREV = STATE.sl("tau_prev")
REF = STATE.sl("ref")
STATE_SIZE = STATE.dim
assert EST.stop == Y_PREV.stop and STATE.off("y_prev") == 15
_X, _YP, _TP, _REF = (STATE.off(f) for f in ("x_hat", "y_prev", "tau_prev", "ref"))


@numba.njit(cache=True, error_model="numpy")
def extended_step_rows(y, eta_r, eta_r_dot, eta_r_ddot, state, start, PG, h, substeps, G, L, R, mode, tau_max, rule,
                       bias_ff, out_state, out_action, out_tau_cmd, fix):
    """One ``predict`` of :class:`ExtendedReferencePolicy` for every row (see module doc): the decoded observation
    (``y``, ``eta_r``, ``eta_r_dot``, ``eta_r_ddot``, (N, 3) each) and ``state`` (N, 30) are read; ``out_state``
    (N, 30), ``out_action`` (N, 3) float32 and ``out_tau_cmd`` (N, 3) [N, N, N m] are written. ``PG``:
    :func:`dp_gym.estimators.passive_rows.passive_constants`; ``G``, ``L``, ``R``, ``mode``, ``rule``: the paper
    policy's observer, law and reference constants, reference mode and saturation rule. ``fix`` (N,) bool: rows
    with a valid DGPS fix; in an outage the observer dead-reckons in position (no innovation from the held fix)."""
    Wp = passive_work()
    Wl = law_work()
    V = np.empty((3, 3))  # eta_d, eta_d_dot, eta_d_ddot
    ed, edd, eddd = V[0], V[1], V[2]
    r9 = np.empty(9)  # the reference state of a starting row
    x6 = np.empty(6)
    z = np.empty(6)
    for i in range(y.shape[0]):
        o = out_state[i]
        if start[i]:  # eta_hat = y, nu_hat = b_hat = xi = 0, the reference model at rest at y
            for j in range(STATE_SIZE):
                o[j] = 0.0
            for j in range(9):
                r9[j] = 0.0
            for j in range(3):
                o[_X + 6 + j] = y[i, j]
                o[_YP + j] = y[i, j]
                r9[j] = y[i, j]
            ref_state = r9
        else:  # (FS-1)-(FS-5): t_{k-1} -> t_k with tau_{k-1} and the midpoint measurement held
            st = state[i]
            passive_step_row(st[_X : _X + 15], st[_YP : _YP + 3], y[i], st[_TP : _TP + 3], PG, h, substeps, Wp,
                             o[_X : _X + 15], o[_YP : _YP + 3], fix[i])
            ref_state = st[_REF : _REF + 9]
        for j in range(3):
            x6[j] = o[_X + 6 + j]
            x6[3 + j] = o[_X + 12 + j]
        reference_signals_row(eta_r[i], eta_r_dot[i], eta_r_ddot[i], o[_X + 8], ref_state, mode, R, ed, edd, eddd,
                              o[_REF : _REF + 9])
        tc = out_tau_cmd[i]
        law_row(x6, o[_YP : _YP + 3], ed, edd, eddd, G, L, Wl, tc, z)  # (45)
        if bias_ff:  # tau_paper - J^T(y) b_hat
            c = math.cos(o[_YP + 2])
            s = math.sin(o[_YP + 2])
            b0, b1, b2 = o[_X + 9], o[_X + 10], o[_X + 11]
            tc[0] = tc[0] - (c * b0 + s * b1)
            tc[1] = tc[1] - (-s * b0 + c * b1)
            tc[2] = tc[2] - b2
        saturate_row(tc, tau_max, rule, out_action[i], o[_TP : _TP + 3])


class ExtendedReferencePolicy(BatchedPolicy):
    """Passive observer + backstepping with bias feedforward as an SB3-style policy (see module doc).

    Args:
        paper: the paper-literal :class:`baselines.reference.ReferencePolicy` that supplies the vessel model
            (certainty equivalence), thrust limits, control step, reference mode, the law (45), its design
            check and the reference model.
        observer: :class:`PassiveObserverConfig` (default: no wave filter; :meth:`from_env` sets ``w0``).
        bias_feedforward: subtract ``J^T b_hat`` from the paper's tau (default True; False gives the paper's law
            on the passive observer's estimates, for ablation).
    """

    state_size = STATE_SIZE
    accepts_extra = True

    def __init__(
        self, paper: ReferencePolicy, observer: PassiveObserverConfig | None = None, bias_feedforward: bool = True
    ) -> None:
        self.paper = paper
        self.config = paper.config
        self.vessel = paper.vessel
        self.tau_max = paper.tau_max
        self.dt = paper.dt
        self.reference_mode = paper.reference_mode
        self.controller = paper.controller
        self.reference = paper.reference
        self.observer_config = observer or PassiveObserverConfig()
        self.observer = PassiveObserver(self.vessel, self.observer_config, self.dt)
        self.obs_gains: PassiveObserverGains = self.observer.gains
        self.bias_feedforward = bool(bias_feedforward)
        self._pg = passive_constants(self.obs_gains)
        self.last_tau_command: np.ndarray | None = None  # (N, 3) unsaturated tau of the last call [N, N, N m]

    @classmethod
    def from_env(
        cls,
        env: Any,
        vessel: Vessel | None = None,
        config: ReferenceConfig | None = None,
        observer: PassiveObserverConfig | None = None,
        bias_feedforward: bool = True,
    ) -> ExtendedReferencePolicy:
        """Build from a dp_gym env (or a VecEnv): :meth:`ReferencePolicy.from_env` (its vessel unless given, dt,
        thrust limits, reference type) and the wave peak frequency (``w0 = 2 pi / wave_period`` if
        ``wave_height > 0``; overrides ``observer.w0``)."""
        w0 = wave_frequency_from_env(env_attr(env, "config"))
        obs_cfg = dataclasses.replace(observer or PassiveObserverConfig(), w0=w0)
        return cls(ReferencePolicy.from_env(env, vessel, config), obs_cfg, bias_feedforward)

    def initial_state(self, obs: np.ndarray) -> np.ndarray:
        """State (N, 30) for episodes starting at observation ``obs`` (N, >=14)."""
        y = split(obs, extra=True).y
        st = np.zeros((y.shape[0], STATE_SIZE))
        st[:, EST] = self.observer.initial_state(y)
        st[:, REF] = init_state(y)
        return st

    @staticmethod
    def estimate(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(eta_hat [m, m, rad], nu_hat [m/s, m/s, rad/s])``, each (N, 3), from a policy state (N, 30)."""
        return PassiveObserver.estimate(np.atleast_2d(state)[:, EST])

    @staticmethod
    def bias_estimate(state: np.ndarray) -> np.ndarray:
        """Earth-frame bias estimate ``b_hat`` [N, N, N m] (N, 3) from a policy state."""
        return PassiveObserver.bias_estimate(np.atleast_2d(state)[:, EST])

    @staticmethod
    def wave_estimate(state: np.ndarray) -> np.ndarray:
        """Estimated wave-frequency motion ``C_w xi_hat`` [m, m, rad] (N, 3) from a policy state."""
        return PassiveObserver.wave_estimate(np.atleast_2d(state)[:, EST])

    def act(self, args: PredictArgs) -> tuple[np.ndarray, np.ndarray]:
        f = args.fields
        n = f.y.shape[0]
        if args.state is None:
            st, start = np.zeros((n, STATE_SIZE)), np.ones(n, dtype=np.bool_)
        else:
            st, start = args.state, args.start
        new_state = np.empty((n, STATE_SIZE))
        a = np.empty((n, 3), dtype=np.float32)
        tau_cmd = np.empty((n, 3))
        g = self.obs_gains
        paper = self.paper
        extended_step_rows(f.y, f.eta_r, f.eta_r_dot, f.eta_r_ddot, st, start, self._pg, self.observer.dt / g.substeps,
                           g.substeps, paper.observer.constants, paper.controller.constants, paper._ref_constants,
                           paper.reference_code, self.tau_max, paper.saturation_code, self.bias_feedforward, new_state,
                           a, tau_cmd, fix_mask(f))
        self.last_tau_command = tau_cmd
        return a, new_state


__all__ = ["STATE", "STATE_SIZE", "ExtendedReferencePolicy", "extended_step_rows"]
