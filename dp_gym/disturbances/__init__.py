"""Environmental disturbances: the registered processes, composed into the env's blocks and compiled stage.

Every process is one module of this package (:mod:`~dp_gym.disturbances.current`,
:mod:`~dp_gym.disturbances.bias`, :mod:`~dp_gym.disturbances.wind`, :mod:`~dp_gym.disturbances.waves`)
that declares a :class:`~dp_gym.disturbances.process.Process`: its parameter and state fields, how many
standard normals it draws per step and at reset, its output (a body force, the current, or a measurement
offset) and its compiled step. :data:`PROCESSES` lists them; from that table this module composes, once
at import,

* :data:`PARAMS` and :data:`STATE`, the disturbance blocks of the env's parameter vector and state;
* the noise slots: each process's draws, in order, from the pairs :data:`dp_gym.noise.DIST_PAIRS`
  (processes with a ``gate`` draw in their own pairs, only in blocks where the gate is on);
* :func:`block_step`, the kernel's disturbance stage over one block of envs: generated source text
  (:data:`SOURCE`) that calls every process's step with compile-time offsets, so numba inlines them into
  :func:`dp_gym.envs.core._disturb` and the loops stay vectorised (numba cannot loop over a Python
  registry at run time).

All processes are seeded from the env's noise stream (:mod:`dp_gym.noise`) and are off by default (the
paper-faithful ids). Each is discretised *exactly* over the control step ``dt``, so statistics do not
depend on ``dt``. To add a process: a module here building a ``Process``, its entry in
:data:`PROCESSES`, its config fields in :class:`dp_gym.envs.config.DPEnvConfig` (the dataclass field and
its docstring line) and their rules in :data:`dp_gym.envs.validation.CONFIG_RULES`; nothing in the kernel.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numba
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from dp_gym.disturbances import bias, current, waves, wind
from dp_gym.disturbances.process import OUTPUTS, Process
from dp_gym.layout import Layout
from dp_gym.libm import sincos
from dp_gym.noise import DIST_PAIRS, SLOTS_PER_STEP, normal_pair

#: the registered processes, in order (the order of their noise draws and of their initial draws)
PROCESSES: tuple[Process, ...] = (current.PROCESS, bias.PROCESS, wind.PROCESS, waves.PROCESS)
#: the modules the compiled stage is built from (part of the kernel's cache fingerprint)
MODULES = tuple(dict.fromkeys(sys.modules[p.step.py_func.__module__] for p in PROCESSES))

#: the disturbance parameter block (inside the env parameter vector): the on flag, then every process's
PARAMS = Layout("disturbances.params", (("on", 1), *(f for p in PROCESSES for f in p.params.fields)))
#: per-env disturbance state (a block of the env state): every process's fields
STATE = Layout("disturbances.state", tuple(f for p in PROCESSES for f in p.state.fields))
D_ON = PARAMS.off("on")
D_DIM = PARAMS.dim
DS_DIM = STATE.dim
DS_CUR, DS_BIAS, DS_GUST, DS_WAVE = (STATE.off(f) for f in ("cur", "bias", "gust", "wave"))
#: the initial (stationary) draws of all processes at reset
N_INIT_DRAWS = sum(p.init_draws for p in PROCESSES)


def param_slice(p: Process) -> slice:
    o = PARAMS.off(p.params.fields[0][0])
    return slice(o, o + p.params.dim)


def state_slice(p: Process) -> slice:
    o = STATE.off(p.state.fields[0][0])
    return slice(o, o + p.state.dim)


@dataclass(frozen=True)
class Group:
    """Processes whose noise is drawn and whose steps run in one loop over a block's envs."""

    gate: int | None  # offset in PARAMS of the gate field, None: runs whenever disturbances are on
    processes: tuple[Process, ...]
    rows: tuple[int, ...]  # first scratch noise row of each process
    pairs: tuple[int, ...]  # noise slots of the group's normal pairs (draws slot, slot + 1)
    row0: int  # first scratch noise row of the group


def _groups() -> tuple[tuple[Group, ...], int]:
    """The ungated processes in one group, each gated one in its own; noise pairs handed out in order."""
    plan = [(None, tuple(p for p in PROCESSES if p.gate is None))]
    plan += [(PARAMS.off(p.gate), (p,)) for p in PROCESSES if p.gate is not None]
    groups, pair, row = [], 0, 0
    for gate, procs in plan:
        if not procs:
            continue
        rows, r = [], row
        for p in procs:
            rows.append(r)
            r += p.draws
        n_pairs = (r - row + 1) // 2
        if pair + n_pairs > len(DIST_PAIRS):
            raise ValueError(f"the disturbance processes draw more normals per step than dp_gym.noise.DIST_PAIRS "
                             f"holds ({2 * len(DIST_PAIRS)})")
        groups.append(Group(gate, procs, tuple(rows), DIST_PAIRS[pair : pair + n_pairs], row))
        pair += n_pairs
        row += 2 * n_pairs
    for kind in ("current", "measurement"):  # assigned outputs: every writer in one loop
        owners = {g.gate for g in groups for p in g.processes if p.output == kind}
        if len(owners) > 1:
            raise ValueError(f"the processes with output {kind!r} must share one gate (or have none)")
    return tuple(groups), row


GROUPS, N_DRAWS = _groups()


def _generate() -> str:
    """Source of :func:`block_step` for :data:`GROUPS` (every offset a literal)."""
    out = ["def block_step(W, m, K, ds, nd, key, k, x, force, current, measurement, B):"]
    for g in GROUPS:  # noise: the group's normal pairs, into its scratch rows
        ind = "    " if g.gate is None else "        "
        if g.gate is not None:
            out.append(f"    if K[{g.gate}] != 0.0:")
        out += [f"{ind}for j in range(m):", f"{ind}    kk = np.uint64(W[key + j])",
                f"{ind}    base = np.uint64({SLOTS_PER_STEP}) * np.uint64(W[k + j])"]
        for q, slot in enumerate(g.pairs):
            r = g.row0 + 2 * q
            out += [f"{ind}    a, b = normal_pair(kk, base + np.uint64({slot}))",
                    f"{ind}    W[nd + {r} * B + j] = a", f"{ind}    W[nd + {r + 1} * B + j] = b"]
    for g in GROUPS:  # steps: every process of the group, outputs summed by kind
        ind = "    " if g.gate is None else "        "
        if g.gate is not None:
            out.append(f"    if K[{g.gate}] != 0.0:")
        out += [f"{ind}for j in range(m):", f"{ind}    s, c = sincos(W[x + 2 * B + j])",
                f"{ind}    u = W[x + 3 * B + j]", f"{ind}    v = W[x + 4 * B + j]"]
        seen: set[str] = set()
        for p, r in zip(g.processes, g.rows, strict=True):
            i = PROCESSES.index(p)
            ps, ss = param_slice(p), state_slice(p)
            n = ", ".join(f"W[nd + {r + q} * B + j]" for q in range(p.draws)) + ("," if p.draws == 1 else "")
            res = [f"{p.output}_{q}_{i}" for q in range(OUTPUTS[p.output])]
            out.append(f"{ind}    {', '.join(res)} = step_{i}(W, ds + {ss.start} * B, B, j, K[{ps.start}:{ps.stop}], "
                       f"({n}), c, s, u, v)")
            for q, name in enumerate(res):
                acc = f"{p.output}_{q}"
                out.append(f"{ind}    {acc} = {acc} + {name}" if p.output in seen else f"{ind}    {acc} = {name}")
            seen.add(p.output)
        for kind in sorted(seen):
            op = "+=" if kind == "force" else "="
            out += [f"{ind}    W[{kind} + {q} * B + j] {op} {kind}_{q}" for q in range(OUTPUTS[kind])]
    return "\n".join(out) + "\n"


#: the generated source of :func:`block_step` (part of the kernel's cache fingerprint)
SOURCE = _generate()
_namespace = {"np": np, "normal_pair": normal_pair, "sincos": sincos, "__name__": __name__,
              **{f"step_{i}": p.step for i, p in enumerate(PROCESSES)}}
exec(compile(SOURCE, f"<{__name__}.block_step (generated)>", "exec"), _namespace)
#: the disturbance stage of one block: ``block_step(W, m, K, ds, nd, key, k, x, force, current, measurement,
#: B)`` with ``W`` the block scratch (field stride ``B``), ``K`` from :func:`coefficients`, and the scratch
#: offsets of the disturbance state, the noise rows, the noise key, the step index, the true state and
#: the three outputs (forces are added, the current and the measurement offset are written); inlined
#: into the kernel
block_step = numba.njit(inline="always", error_model="numpy")(_namespace["block_step"])


@dataclass(frozen=True, eq=False)
class DisturbanceSettings:
    """The disturbance fields of :class:`dp_gym.envs.config.DPEnvConfig`, resolved for one vessel."""

    active: bool
    block: np.ndarray  # (D_DIM,)


def resolve(cfg) -> DisturbanceSettings:
    """Pack the disturbance block for the kernel from a config."""
    blk = np.zeros(D_DIM)
    for p in PROCESSES:
        blk[param_slice(p)] = p.block(cfg)
    active = any(p.active(cfg) for p in PROCESSES)
    blk[D_ON] = 1.0 if active else 0.0
    return DisturbanceSettings(active=active, block=blk)


def initial_state(ds: DisturbanceSettings, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Initial disturbance state drawn from the stationary distributions (from ``rng``), and the
    measurement offset (3,) it gives at reset."""
    z = rng.standard_normal(N_INIT_DRAWS)
    st = np.zeros(DS_DIM)
    offset = None
    q = 0
    for p in PROCESSES:
        K = ds.block[param_slice(p)]
        x = p.initial(K, z[q : q + p.init_draws])
        st[state_slice(p)] = x
        q += p.init_draws
        if p.initial_output is not None:
            y = p.initial_output(K, x)
            offset = y if offset is None else offset + y
    return st, np.zeros(3) if offset is None else offset


@numba.njit(cache=True, inline="always")
def coefficients(blk):
    """The parameter block (D_DIM,) as a tuple of scalars: a compiled loop keeps them in registers."""
    return to_fixed_tuple(blk, D_DIM)


__all__ = [
    "D_DIM",
    "DS_DIM",
    "GROUPS",
    "PARAMS",
    "PROCESSES",
    "SOURCE",
    "STATE",
    "DisturbanceSettings",
    "Process",
    "block_step",
    "param_slice",
    "state_slice",
    "coefficients",
    "initial_state",
    "resolve",
]
