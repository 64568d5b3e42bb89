"""Test oracle: the extended policy's step in batched numpy (the pre-compiled policy: the passive observer by its
15 x 15 ``F_matrix``, the paper policy's reference, law and saturation). Tests check
:class:`baselines.extended.ExtendedReferencePolicy` against it to 1e-10."""

from __future__ import annotations

import numpy as np

from baselines.extended import EST, REF, TAU_PREV, Y_PREV, ExtendedReferencePolicy
from dp_gym.envs.observation import split
from dp_gym.policy import fix_mask, rotate_T


def oracle_predict(p: ExtendedReferencePolicy, obs: np.ndarray, state: np.ndarray | None,
                   start: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(actions, next state, unsaturated tau)`` of one call, as the numpy policy computed them."""
    f = split(obs, extra=True, version=p.observation_version)
    y = f.y
    if state is None:
        st = p.initial_state(obs)
    else:
        st = np.array(state)
        st[:, EST] = p.observer.step(st[:, EST], y, st[:, TAU_PREV], fix_mask(f))  # an outage: dead reckoning
        if start.any():
            st[start] = p.initial_state(obs[start])
    eta_hat, nu_hat = p.observer.estimate(st[:, EST])
    b_hat = p.observer.bias_estimate(st[:, EST])
    yy = st[:, Y_PREV]
    eta_d, eta_d_dot, eta_d_ddot, ref_next = p.paper.reference_signals(obs, eta_hat[:, 2], st[:, REF])
    x_hat = np.concatenate([eta_hat, nu_hat], axis=1)
    tau_cmd = p.controller.tau(x_hat, yy, eta_d, eta_d_dot, eta_d_ddot)
    if p.bias_feedforward:
        tau_cmd = tau_cmd - rotate_T(yy[:, 2], b_hat)
    a, tau_applied = p.paper.saturate(tau_cmd)
    new_state = np.empty_like(st)
    new_state[:, EST] = st[:, EST]
    new_state[:, TAU_PREV] = tau_applied
    new_state[:, REF] = ref_next
    return a, new_state, tau_cmd
