"""Environment configuration: one flat, frozen dataclass whose fields are the ``gym.make`` kwargs.

Every quantity is SI / radians. Defaults follow the paper where it gives a value (sampling time
0.1 s) and ``../shared/paper-notes.md`` where it gives a range (DGPS noise 1-3 m, gyro < 0.1 deg).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dp_gym.envs.validation import (
    CONFIG_RULES,
    InvalidInputError,
    InvalidTypeError,
    UnknownKeyError,
    check_config_consistency,
    check_trajectory,
    resolve_failed_group,
)
from dp_gym.vessel import Vessel, get_vessel

MAX_SETPOINTS = 16
"""Length of the per-episode set-point schedule (later set-points are ignored)."""


@dataclass(frozen=True)
class DPEnvConfig:
    """Configuration of a DP environment (all fields can be passed to ``gym.make``).

    Vessel and integration:
        vessel: built-in vessel name (``"supply"``, ``"tanker"``) or a :class:`~dp_gym.vessel.Vessel`.
        physics: ``"paper"`` (the -v0/-v1 loads: the paper's model, current through ``D (nu - nu_c)``, the
            two-harmonic wind, the mooring force of (1) as written) or ``"v2"`` (the -v2 loads of
            :mod:`dp_gym.loads`: Blendermann wind, current through the quadratic drag and Munk moment of
            ``nu_r``, DNV-ST-0111 wave drift, directional wave-frequency motion, the mooring force rotated into
            the body frame; needs a built-in vessel, whose hull data the loads use).
        dt: control step [s] (zero-order hold on tau); the paper's sampling time is 0.1 s.
        substeps: RK4 steps per control step.
    Reference:
        reference: ``"setpoint"`` (piecewise-constant set-points, raw steps, zero rates),
            ``"trajectory"`` (smooth ``eta_r(t) = eta_c + a * (1 - cos(w t))`` per DOF, exact rates) or
            ``"path"`` (the same set-point schedule, each move made along a rate-limited path with exact
            rates: :mod:`dp_gym.envs.path`).
        path_speed [m/s], path_accel [m/s^2], path_turn_rate [rad/s], path_turn_accel [rad/s^2]: peak speed,
            acceleration, rate of turn and its rate along a ``"path"`` move (ignored otherwise).
        setpoint_range: half-width [m] of the square in which random set-points are drawn (around 0).
        setpoint_heading_range: half-width [rad] of the random set-point headings.
        setpoint_interval: time [s] between random set-point changes (the first set-point holds at t=0).
        trajectory_amplitude: a [m, m, rad] of the tracking trajectory.
        trajectory_period: 2 pi / w [s] per DOF.
        trajectory_jitter: relative uniform jitter of amplitude and period drawn per episode.
    Initial state (drawn around the first reference point):
        init_position_range: half-width [m] of the uniform initial position offset.
        init_heading_range: half-width [rad] of the uniform initial heading offset.
        init_velocity_range: half-width [m/s, m/s, rad/s] of the uniform initial velocity.
    Sensors:
        position_std: DGPS noise standard deviation [m] (paper: 1-3 m).
        heading_std: gyro-compass noise standard deviation [rad] (paper: below 0.1 deg).
        position_bias_std [m], position_bias_time_constant [s]: DGPS error as a first-order Gauss-Markov
            process per horizontal axis (0: none), added to the white ``position_std``
            (:mod:`dp_gym.disturbances.dgps`).
        position_rate_hz, heading_rate_hz: measurement rates [Hz]; 1/(rate*dt) must be an integer.
            Between fixes the last measurement is held.
        outage_start, outage_end: DGPS outage window [s] (position fix held); ``outage_end <= outage_start``
            means no outage.
    Process noise and environment:
        process_noise: standard deviation of a body-frame force held over each step, as a fraction
            of ``vessel.tau_max`` per DOF (the paper's "white noise added to the ship dynamics"). It is a
            per-step std: its effect on the motion scales with sqrt(dt), so changing ``dt`` changes it.
        current_speed [m/s], current_direction [rad, earth frame, direction the current goes to]:
            constant ocean current entering the damping through the relative velocity.
    Disturbances (all off by default; see :mod:`dp_gym.disturbances` for the models):
        current_speed_std [m/s], current_direction_std [rad], current_time_constant [s]: first-order
            Gauss-Markov variation of the current speed and direction around their means.
        bias_mean, bias_std: earth-frame slowly varying bias force, mean and stationary std as
            fractions of ``tau_max`` per DOF; bias_time_constant [s].
        wind_speed [m/s], wind_direction [rad, the direction the air moves to], wind_gust_std [m/s],
            wind_gust_time_constant [s], wind_area_frontal, wind_area_lateral [m^2] (0: 0.03 L^2, 0.12 L^2);
            wind_gust_model: ``"first_order"`` (std and time constant as given) or ``"npd"`` (``physics="v2"``
            only: the NPD / ISO 19901-1 gust spectrum at the mean speed, realised as two first-order
            components; ``wind_gust_std`` must then be 0).
        wave_height (significant, H_s) [m] (0: no waves), wave_period (peak, T_p) [s], wave_damping
            (relative damping of the shaping filter): wave-frequency motion added to the measurement;
            wave_direction [rad, the direction the waves travel to] (``physics="v2"``: the direction of the
            wave-frequency response and of the mean drift).
    Actuators (see :mod:`dp_gym.actuators`):
        actuation: ``"generalized"`` (action = tau / tau_max), ``"allocated"`` (the same action,
            distributed over the vessel's thrusters with saturation) or ``"thrusters"`` (action =
            each thruster's force / its limit).
        thrust_time_constant [s] (0: instantaneous), thrust_rate_limit [fraction of the limit per s]
            (0: none): first-order thrust dynamics, per thruster or per DOF.
        failed_thrusters (indices into the thruster list), failure_time [s]: thrusters lost from then on.
        failed_group: a redundancy group of the vessel (``dp_gym.vessel.REDUNDANCY_GROUPS``, e.g.
            ``"switchboard A"``) lost at ``failure_time``: sets ``failed_thrusters`` to its thrusters ("": none).
    Allowed values: :data:`dp_gym.envs.validation.CONFIG_RULES` (one rule per field; bool, str and None are
    not numbers, NaN/inf are refused); a bad value raises ``InvalidInputError`` (a ``ValueError``) naming it.
    Reward and termination:
        watch_radius: drift-off radius [m] around the reference position; leaving it terminates.
        reward_weights: weights of the (position, heading, thrust) terms; each term is in [0, 1].
        position_scale [m], heading_scale [rad]: error at which a term has dropped to 1/2.
    """

    # a built-in name or a Vessel goes in; after __post_init__ (CONFIG_RULES) the field always holds a Vessel
    vessel: Vessel = "supply"  # type: ignore[assignment]
    physics: str = "paper"
    dt: float = 0.1
    substeps: int = 1
    reference: str = "setpoint"
    setpoint_range: float = 5.0
    setpoint_heading_range: float = math.radians(30.0)
    setpoint_interval: float = 100.0
    path_speed: float = 0.3
    path_accel: float = 0.01
    path_turn_rate: float = math.radians(1.0)
    path_turn_accel: float = math.radians(0.05)
    trajectory_amplitude: tuple[float, float, float] = (20.0, 0.0, math.radians(20.0))
    trajectory_period: tuple[float, float, float] = (300.0, 300.0, 300.0)
    trajectory_jitter: float = 0.2
    init_position_range: float = 2.0
    init_heading_range: float = math.radians(5.0)
    init_velocity_range: tuple[float, float, float] = (0.05, 0.05, 0.001)
    position_std: float = 1.0
    heading_std: float = math.radians(0.05)
    position_bias_std: float = 0.0
    position_bias_time_constant: float = 300.0
    position_rate_hz: float = 10.0
    heading_rate_hz: float = 10.0
    outage_start: float = 0.0
    outage_end: float = 0.0
    process_noise: float = 0.01
    current_speed: float = 0.0
    current_direction: float = 0.0
    current_speed_std: float = 0.0
    current_direction_std: float = 0.0
    current_time_constant: float = 600.0
    bias_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_time_constant: float = 1000.0
    wind_speed: float = 0.0
    wind_direction: float = 0.0
    wind_gust_std: float = 0.0
    wind_gust_time_constant: float = 30.0
    wind_gust_model: str = "first_order"
    wind_area_frontal: float = 0.0
    wind_area_lateral: float = 0.0
    wave_height: float = 0.0
    wave_period: float = 9.0
    wave_damping: float = 0.1
    wave_direction: float = 0.0
    actuation: str = "generalized"
    thrust_time_constant: float = 0.0
    thrust_rate_limit: float = 0.0
    failed_thrusters: tuple[int, ...] = ()
    failure_time: float = 0.0
    failed_group: str = ""
    watch_radius: float = 25.0
    reward_weights: tuple[float, float, float] = (0.6, 0.3, 0.1)
    position_scale: float = 2.0
    heading_scale: float = math.radians(5.0)

    def __post_init__(self) -> None:
        # every field through its rule (type, finiteness, range, shape; canonical Python value), then the
        # checks across fields; the allowed values are the table dp_gym.envs.validation.CONFIG_RULES
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, CONFIG_RULES[f.name](f.name, getattr(self, f.name)))
        if self.failed_group:
            object.__setattr__(self, "failed_thrusters", resolve_failed_group(self))
        check_config_consistency(self)

    def check_episode_length(self, max_episode_steps: int | None, options: Mapping[str, Any] | None = None) -> None:
        """Reset-time checks (before any draw): a ``trajectory`` option inside the observation space
        (:func:`~dp_gym.envs.validation.check_trajectory`), and no episode longer than the random set-point schedule
        covers: it holds :data:`MAX_SETPOINTS`
        set-points, one every ``setpoint_interval``, so it changes up to ``(MAX_SETPOINTS - 1) *
        setpoint_interval`` and covers ``MAX_SETPOINTS * setpoint_interval`` seconds; a longer episode would see
        the set-point freeze silently. Not checked without a time limit, for trajectory envs, or when the reset
        options give the reference (``setpoint``, ``setpoints``, ``trajectory``)."""
        if options and "trajectory" in options:  # the option's reference stays inside the observation space
            tr = options["trajectory"]
            check_trajectory(tr.get("amplitude", self.trajectory_amplitude), tr.get("period", self.trajectory_period),
                             0.0, "reset option 'trajectory'")
        if max_episode_steps is None or self.reference != "setpoint":
            return
        if options and any(k in options for k in ("setpoint", "setpoints", "trajectory")):
            return
        duration = max_episode_steps * self.dt
        covered = MAX_SETPOINTS * self.setpoint_interval
        if duration > covered * (1.0 + 1e-12):
            raise InvalidInputError(
                f"setpoint_interval={self.setpoint_interval:g} s: the schedule holds {MAX_SETPOINTS} random set-points "
                f"(the last change at {(MAX_SETPOINTS - 1) * self.setpoint_interval:g} s), but the episode lasts "
                f"{duration:g} s (max_episode_steps {max_episode_steps} x dt {self.dt:g} s) and its set-point would "
                f"freeze; use setpoint_interval >= {duration / MAX_SETPOINTS:g} s, at most "
                f"{int(covered / self.dt + 1e-9)} steps, or reset options 'setpoint' / 'setpoints' / 'trajectory'")

    def measurement_period(self, name: str) -> int:
        """Number of control steps between fixes for ``position_rate_hz`` or ``heading_rate_hz``."""
        rate = getattr(self, name)
        steps = 1.0 / (rate * self.dt)
        n = round(steps)
        if n < 1 or abs(steps - n) > 1e-9 * max(1.0, steps):
            f32 = str(np.float32(self.dt))  # the shortest float32 repr ('0.1')
            hint = (f"; dt={self.dt!r} is np.float32({f32}) widened to float64: pass the Python float {f32}"
                    if float(np.float32(self.dt)) == self.dt and float(f32) != self.dt else "")
            raise InvalidInputError(
                f"{name}={rate} Hz with dt={self.dt!r} s gives {steps!r} steps between fixes; it must be a whole "
                f"number >= 1 (rates up to {1 / self.dt:g} Hz that divide the control rate){hint}"
            )
        return int(n)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None = None, **overrides: Any) -> DPEnvConfig:
        """Build from a mapping (and keyword overrides); unknown keys are refused by name."""
        if data is not None and not isinstance(data, Mapping):
            raise InvalidTypeError(f"config must be a DPEnvConfig, a mapping of its fields or None, got "
                                   f"{type(data).__name__}")
        merged = {**(data or {}), **overrides}
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(merged) - names)
        if unknown:
            raise UnknownKeyError.of("DPEnvConfig", unknown, sorted(names))
        return cls(**merged)

    def replace(self, **overrides: Any) -> DPEnvConfig:
        """A copy with some fields changed (unknown names refused).

        The same checks as building the config anew (``from_dict(self.to_dict(keep_vessel=True), **overrides)``,
        the test oracle): the overridden fields through their rules, ``failed_group`` re-resolved, the checks across
        fields; the other fields are already canonical (every rule returns a canonical value unchanged), so they are
        not run through their rules again (a randomised env's row builds one config per reset)."""
        unknown = sorted(set(overrides) - _FIELD_NAMES)
        if unknown:
            raise UnknownKeyError.of("DPEnvConfig", unknown, sorted(_FIELD_NAMES))
        new = object.__new__(DPEnvConfig)
        new.__dict__.update(self.__dict__)
        for name, v in overrides.items():
            object.__setattr__(new, name, CONFIG_RULES[name](name, v))
        if new.failed_group:
            object.__setattr__(new, "failed_thrusters", resolve_failed_group(new))
        check_config_consistency(new)
        return new

    def to_dict(self, keep_vessel: bool = False) -> dict[str, Any]:
        """Plain dict (the vessel as its name, or as its data if it is not a built-in one)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if not keep_vessel:
            v: Vessel = d["vessel"]
            d["vessel"] = v.name if get_vessel_or_none(v.name) is v else v.to_dict()
            d = {k: list(val) if isinstance(val, tuple) else val for k, val in d.items()}
        return d


_FIELD_NAMES = frozenset(f.name for f in dataclasses.fields(DPEnvConfig))


def get_vessel_or_none(name: str) -> Vessel | None:
    try:
        return get_vessel(name)
    except ValueError:
        return None


__all__ = ["MAX_SETPOINTS", "DPEnvConfig"]
