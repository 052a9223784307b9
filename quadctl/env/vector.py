"""N vehicles of ``quadctl/Track-v0`` stepped in one compiled call: a native Gymnasium ``VectorEnv``.

``gymnasium.make_vec("quadctl/Track-v0", num_envs=N, vectorization_mode="vector_entry_point", ...)``
(or :class:`TrackVectorEnv` itself) takes the options of the single environment
(:class:`quadctl.env.gym.TrackEnv`: a scenario or a :class:`~quadctl.FlightSpec` and its fields,
``seed``, ``randomize_vehicle``, ``normalize_actions``, ``action``, ``inner``, ``preview``,
``reward``) and is N of them, bit for bit: sub-environment i is ``gymnasium.make("quadctl/Track-v0",
seed=seed + i, ...)``, its observations, rewards, terminations and truncations those of that
environment stepped with the same actions and reset with the same seeds (tests/env/test_vector.py).

One ``step`` is one call of a compiled ``nogil`` kernel over the N vehicles (:func:`step_mujoco`,
:func:`step_eq6`), each vehicle stepped by the kernels the single environment steps one vehicle with:
the action normalised (``normalized_action``) and completed by the inner loops at the ``rates`` or
``attitude`` level (``complete_rates``, ``complete_attitude``), clamped to eq. (76) (``clamp_command``),
the control step's physics steps with their disturbance rows (:func:`quadctl.env.physics.mujoco_substeps`:
``xfrc_applied`` or ``qfrc_applied`` written as the flight's plant writes them, MuJoCo's ``mj_step``
through the shared library as the compiled flight calls it, the plant's reset check;
:func:`quadctl.env.physics.eq6_substeps` on the analytic plant), then the read-out, observation,
reward and divergence code (``observe``, ``observe_eq6``). On MuJoCo the N vehicles are N ``MjData``
of one ``MjModel`` (a copy per thread), each vehicle's few differing arrays written into it before
its steps (:class:`SharedModel`); on eq. (6) rows of per-vehicle arrays.
``threads`` > 1 splits the N vehicles over that many threads (the executor's
:class:`~quadctl.executor.gang.Gang`), each running the same kernel on its own slice.

Autoreset: Gymnasium's ``NEXT_STEP`` mode (``metadata["autoreset_mode"]``): the step after a
sub-environment's episode ended resets it (its action ignored, reward 0, neither terminated nor
truncated), drawing its next vehicle as the single environment's ``reset()`` does. Seeds:
``reset(seed=s)`` seeds sub-environment i with s + i (a list: one seed or None each), every seed within
the single environment's bound (:func:`quadctl.bounds.check_seed`). ``num_envs`` is bounded by the
flight memory bound (:func:`quadctl.bounds.check_num_envs`: N x a vehicle's state, known before the
first step). ``info`` holds, per sub-environment (Gymnasium's ``_name`` masks beside each), the time,
the vehicle seed and, where an episode failed, the flight's failure dict.
"""

from __future__ import annotations

import copy
import weakref
from typing import Any

import mujoco
import numpy as np
from numba import carray

from quadctl.bounds import check_num_envs, check_seed, check_threads
from quadctl.controllers.inner import INNER, complete_attitude, complete_rates
from quadctl.env.gym import SEED_RANGE, env_spec
from quadctl.env.levels import load
from quadctl.env.physics import ADDRESS_SLOTS, MJ_STEP_ADDRESS, _float64_at, _uint8_at, eq6_substeps, mujoco_addresses, mujoco_substeps
from quadctl.env.task import PLANTS, normalized_action, observe, observe_eq6, observe_into
from quadctl.errors import ConfigError, require
from quadctl.extras import require_extra
from quadctl.flight.record import failure_dict, failure_of
from quadctl.flight.step import UNCOUNTED_OPTIONS
from quadctl.frames import euler_to_quat
from quadctl.njit import njit
from quadctl.params import VEHICLE_BODY, params_from_model
from quadctl.plant.analytic import Eq6Plant
from quadctl.plant.base import clamp_command
from quadctl.plant.mujoco_plant import MJ_STEP, compiled_model, mujoco_measure, reset_error
from quadctl.plant.sensors import READOUT_SIZE
from quadctl.runner import vehicle_for_flight
from quadctl.state import REFERENCE

gymnasium = require_extra("gymnasium", "gym", "quadctl.env.vector (quadctl/Track-v0, vectorised)")
from gymnasium import spaces  # noqa: E402  after the extra's check
from gymnasium.utils import seeding  # noqa: E402
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

_LEVEL_CODES = {"wrench": 0, "rates": 1, "attitude": 2}
_DPSI = REFERENCE.dpsi


@njit(cache=True, nogil=True, inline="always")
def patch_model(addresses, sizes, offsets, values):
    """The vehicle's bytes of the shared model's patched arrays (:class:`SharedModel`) written in."""
    for f in range(sizes.shape[0]):
        target = carray(_uint8_at(addresses[f]), sizes[f])
        o = offsets[f]
        for b in range(sizes[f]):
            target[b] = values[o + b]


@njit(cache=True, nogil=True, inline="always")
def mujoco_measure_view(pose, twist, s):
    mujoco_measure(pose, twist, s)


@njit(cache=True, nogil=True)
def vehicle_command(action, normalize, mid, half, level, mem, par, s, dpsi_d, lower, upper, u, clamped):
    """The single environment's command of one action: normalised (``normalized_action``), completed at
    the ``rates`` (1) or ``attitude`` (2) level from the measured state ``s``, clamped to eq. (76) into
    ``clamped``; 0, or the channel (1..4) of the first NaN."""
    if normalize:
        normalized_action(action, mid, half, u)
    else:
        for c in range(4):
            u[c] = action[c]
    if level == 1:
        complete_rates(mem, 0, par, 0, s, u)
    elif level == 2:
        complete_attitude(mem, 0, par, 0, s, u, dpsi_d)
    return clamp_command(u, lower, upper, clamped)


@njit(cache=True, nogil=True, inline="always")
def _episode_end(i, start_failed, physics_code, code, k, steps, terminated, truncated):
    """The single environment's ``get_termination``: diverged at the start, MuJoCo reset itself, the
    divergence code (terminated); else the scenario's end (truncated). 1 if the episode ended."""
    term = start_failed[i] or physics_code != 0 or code != 0
    trunc = (not term) and k >= steps
    terminated[i], truncated[i] = term, trunc
    return 1 if (term or trunc) else 0


@njit(cache=True, nogil=True)  # counted: numba's carray (the MjData views) needs reference counts
def step_mujoco(lo, hi, actions, scratch, stepping, flags, mid, half, lower, upper, inner_mem, inner_par, refs, ahead, tables, table_of, rows,
                patch_at, patch_sizes, patch_offsets, patch, scale, addresses, clocks, ks, work, obs, rewards, codes, physics_codes, start_failed, terminated, truncated, mj_step_address):  # fmt: skip
    """One control step of the MuJoCo vehicles ``lo``..``hi - 1`` whose ``stepping`` is set (module
    doc); ``flags``: (normalize, level, substeps, xfrc, steps of an episode). Writes their observation,
    reward, divergence and reset codes, terminated and truncated (False, reward 0 where not
    stepping); the number of episodes that ended, or -(i + 1) if the inner loops made vehicle i's
    command NaN (its code -channel; the vehicles after it not stepped)."""
    normalize, level, substeps, xfrc, steps = flags[0] != 0, flags[1], flags[2], flags[3] != 0, flags[4]
    s, u, clamped = scratch[0:12], scratch[12:16], scratch[16:20]
    ended = 0
    for i in range(lo, hi):
        if not stepping[i]:
            rewards[i], terminated[i], truncated[i] = 0.0, False, False
            continue
        a = addresses[i]
        pose = carray(_float64_at(a[2]), 7)  # the MjData arrays of mujoco_addresses, in place
        twist = carray(_float64_at(a[3]), 6)
        ctrl = carray(_float64_at(a[5]), 4)
        force = carray(_float64_at(a[6]), 4)
        if level != 0:
            mujoco_measure_view(pose, twist, s)
        channel = vehicle_command(actions[i], normalize, mid, half, level, inner_mem[i], inner_par, s, refs[ks[i], _DPSI], lower[i], upper[i], u, clamped)
        if channel:
            codes[i] = -channel
            return -(i + 1)
        for c in range(4):
            ctrl[c] = clamped[c]
        patch_model(patch_at[i], patch_sizes, patch_offsets, patch[i])
        rows[i], physics_codes[i] = mujoco_substeps(a, tables[table_of[i]], rows[i], substeps, scale[i], xfrc, clocks[i], mj_step_address)
        ks[i] += 1
        codes[i], rewards[i] = observe_into(pose, twist, force, refs, ks[i], ahead, work[i], obs[i], s)
        ended += _episode_end(i, start_failed, physics_codes[i], codes[i], ks[i], steps, terminated, truncated)
    return ended


@njit(cache=True, nogil=True, **UNCOUNTED_OPTIONS)  # without reference counts: its views cost more than eq. (6)
def step_eq6(lo, hi, actions, scratch, stepping, flags, mid, half, lower, upper, inner_mem, inner_par, refs, ahead, tables, table_of, rows,
             x, u_held, d_held, constants, h, work6, clocks, readout, wanted, ks, work, obs, rewards, codes, start_failed, terminated, truncated):  # fmt: skip
    """:func:`step_mujoco` on the analytic plant: row i of ``x``, ``u_held``, ``d_held``,
    ``constants``, ``work6``, ``clocks``, ``readout`` are vehicle i's :class:`Eq6Plant` arrays."""
    normalize, level, substeps, steps = flags[0] != 0, flags[1], flags[2], flags[4]
    u, clamped, nowhere = scratch[12:16], scratch[16:20], scratch[20:20]
    ended = 0
    for i in range(lo, hi):
        if not stepping[i]:
            rewards[i], terminated[i], truncated[i] = 0.0, False, False
            continue
        channel = vehicle_command(actions[i], normalize, mid, half, level, inner_mem[i], inner_par, x[i], refs[ks[i], _DPSI], lower[i], upper[i], u, clamped)
        if channel:
            codes[i] = -channel
            return -(i + 1)
        for c in range(4):
            u_held[i, c] = clamped[c]
        arrays = (x[i], u_held[i], d_held[i], constants[i], h, work6[i], clocks[i], readout[i], wanted)
        rows[i] = eq6_substeps(arrays, tables[table_of[i]], rows[i], substeps, nowhere, nowhere)
        ks[i] += 1
        codes[i], rewards[i] = observe_eq6(x[i], u_held[i], refs, ks[i], ahead, work[i], obs[i])
        ended += _episode_end(i, start_failed, 0, codes[i], ks[i], steps, terminated, truncated)
    return ended


def _forward_without_actuation(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """dm_control's reset forward (``Physics.reset``, ``after_reset``): ``mj_forward`` with actuation off."""
    flags = model.opt.disableflags
    model.opt.disableflags = flags | int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    try:
        mujoco.mj_forward(model, data)
    finally:
        model.opt.disableflags = flags


class SharedModel:
    """One ``MjModel`` (a copy per thread) for every vehicle of a vector environment.

    Two vehicles of one family compile to models of one structure that differ in a few arrays: the
    body's mass and inertia and what MuJoCo derives from them (``body_mass``, ``body_inertia``,
    ``body_subtreemass``, ``body_invweight0``, ``dof_M0``, ``dof_invweight0``, ``dof_damping``,
    ``actuator_acc0`` for the paper's inertia draw). :meth:`values` keeps a vehicle's bytes of every
    array that differs from the first vehicle's model (found by comparing all of them, byte for byte);
    :func:`patch_model` writes them into the shared model before each of its physics steps, so the
    shared model *is* that vehicle's model for the step (the bitwise tests check it). A vehicle that
    differs in an array no vehicle differed in before adds that array (:meth:`differing`)."""

    def __init__(self, base: mujoco.MjModel, copies: int) -> None:
        self.models = [base] + [copy.copy(base) for _ in range(copies - 1)]
        names = []
        for name in dir(base):
            if name.startswith("_"):
                continue
            value = getattr(base, name, None)
            if isinstance(value, np.ndarray) and value.flags.c_contiguous:
                names.append(name)
        self._names = tuple(names)
        self._base = {name: getattr(base, name).tobytes() for name in names}
        self._shapes = {name: getattr(base, name).shape for name in names}
        self.fields: list[str] = []

    def differing(self, model: mujoco.MjModel) -> list[str]:
        """The arrays of ``model`` that differ from the base model's and are not patched yet."""
        new = []
        for name in self._names:
            value = getattr(model, name)
            if value.shape != self._shapes[name]:
                raise AssertionError(f"the vehicles' models differ in structure ({name}): one MjModel cannot fly them")
            if name not in self.fields and value.tobytes() != self._base[name]:
                new.append(name)
        return new

    def layout(self) -> tuple[np.ndarray, np.ndarray]:
        """(bytes, offsets) of the patched arrays in a row of :meth:`values`."""
        sizes = np.array([len(self._base[name]) for name in self.fields], dtype=np.int64)
        return sizes, np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64) if len(sizes) else np.zeros(0, dtype=np.int64)

    def values(self, model: mujoco.MjModel) -> np.ndarray:
        """The bytes of the patched arrays of ``model``, in :meth:`layout`'s order."""
        parts = [np.frombuffer(getattr(model, name).tobytes(), dtype=np.uint8) for name in self.fields]
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.uint8)

    def addresses(self, copy_index: int) -> np.ndarray:
        """Where the patched arrays sit in model copy ``copy_index``."""
        model = self.models[copy_index]
        return np.array([getattr(model, name).ctypes.data for name in self.fields], dtype=np.int64)

    def write(self, copy_index: int, values: np.ndarray) -> None:
        """:func:`patch_model` from Python (a reset's forward)."""
        model = self.models[copy_index]
        sizes, offsets = self.layout()
        for name, size, offset in zip(self.fields, sizes, offsets):
            getattr(model, name).reshape(-1).view(np.uint8)[:] = values[offset : offset + size]


class TrackVectorEnv(VectorEnv):
    """``num_envs`` vehicles of ``quadctl/Track-v0`` stepped in one compiled call (module doc)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, scenario: Any = "2", *, seed: int | None = None, randomize_vehicle: bool = True,
                 normalize_actions: bool = False, render_mode: str | None = None, threads: int = 1, **load_kwargs: Any) -> None:  # fmt: skip
        ok = isinstance(num_envs, (int, np.integer)) and not isinstance(num_envs, bool) and int(num_envs) >= 1
        require(ok, "num_envs", "an integer >= 1", num_envs)
        num_envs = int(num_envs)
        require(render_mode is None, "render_mode", "None (this environment renders through quadctl.video or quadctl view)", render_mode)
        self.threads = check_threads(threads, num_envs)
        for key in ("flat_observation", "legacy_step", "max_episode_steps"):
            if key in load_kwargs:
                raise ConfigError(f"{key} does not apply to the vector environment (its episodes end at the scenario's end or divergence)")
        spec, options = env_spec(scenario, seed, load_kwargs)
        first = load(spec, **options)  # sub-environment 0, built as the single environment builds it: every bound checked once
        task = first.task
        for stage, _, _ in first.physics.flight.prepared["environment"]:
            if getattr(stage, "in_step", False):  # the vector kernel plays the stages' tables; this one acts in every step
                raise ConfigError(f"the vector environment flies environment stages that act before the episode (wind, timed pushes); "
                                  f"{stage.describe()} reacts to the flight in every step: fly it in quadctl.env.load's environment")  # fmt: skip
        per_vehicle_tables = bool(task.stages)  # environment stages are drawn from each vehicle's seed
        self.plant = spec.plant
        self._eq6 = PLANTS[spec.plant] == "eq6"
        if not self._eq6 and MJ_STEP is None:
            raise ConfigError("the vector environment steps MuJoCo through its shared library (mj_step from numba), which was not found")
        check_num_envs(num_envs, self._vehicle_bytes(first, task, per_vehicle_tables))
        check_seed(spec.seed + num_envs - 1, "seed + num_envs - 1")
        self.num_envs = num_envs
        self.render_mode = None
        self.randomize_vehicle = bool(randomize_vehicle)
        self.normalize_actions = bool(normalize_actions)
        self.spec_flight = spec
        self.task = task
        self.level = getattr(task, "level", "wrench")
        self._nominal = first.nominal
        self._options = dict(first.options)
        self._physics_dt, self._control_dt, self._substeps = task.physics_dt, task.control_dt, task.substeps
        self._wrench = PLANTS[spec.plant]
        lower0, upper0 = first.physics.limits
        self._mid, self._half = (upper0 + lower0) / 2.0, (upper0 - lower0) / 2.0
        self._inner_par = np.ascontiguousarray(getattr(task, "_inner_par", np.zeros(1)))
        self._flags = np.array([int(self.normalize_actions), _LEVEL_CODES[self.level], self._substeps, int(self._wrench == "xfrc"), task.steps],
                               dtype=np.int64)  # fmt: skip

        n, size = num_envs, task.observation_size
        self._per_vehicle_tables, self._spec, self._load_options, self._first_table = per_vehicle_tables, spec, options, task.disturbances
        self._tables = np.ascontiguousarray(np.stack([task.disturbances] * (n if per_vehicle_tables else 1)))  # _fly_vehicle draws each
        self._table_of = np.arange(n, dtype=np.int64) if per_vehicle_tables else np.zeros(n, dtype=np.int64)
        self._rows = np.zeros(n, dtype=np.int64)
        self._ks = np.zeros(n, dtype=np.int64)
        self._work = np.tile(task._work, (n, 1))
        self._obs = np.zeros((n, size))
        self._rewards = np.zeros(n)
        self._codes = np.zeros(n, dtype=np.int64)
        self._physics_codes = np.zeros(n, dtype=np.int64)
        self._clocks = np.zeros((n, 1))
        self._inner_mem = np.zeros((n, len(INNER)))
        self._lower, self._upper = np.zeros((n, 4)), np.zeros((n, 4))
        self._start_failed = np.zeros(n, dtype=bool)
        self._start_codes = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._stepping = np.ones(n, dtype=bool)
        self._pending = False  # some sub-environment's episode ended in the last step: it resets in this one
        self._terminated, self._truncated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        self._everyone = np.ones(n, dtype=bool)
        self._everyone.flags.writeable = False
        self._action_shape = (n, 4)
        self._started = np.zeros(n, dtype=bool)
        self._running = False
        self._generators: list[np.random.Generator | None] = [None] * n
        self.vehicle_seeds = np.full(n, -1, dtype=np.int64)
        self._vehicles: list[Any] = [None] * n
        if self._eq6:
            self._x, self._u, self._d = np.zeros((n, 12)), np.zeros((n, 4)), np.zeros((n, 6))
            self._constants = np.zeros((n, first.physics._eq6.constants.shape[0]))
            self._h = np.array([float(first.physics._eq6.dt)])
            self._work6, self._readout, self._wanted = np.zeros((n, 5, 12)), np.zeros((n, READOUT_SIZE)), np.zeros(1)
            self._plants: list[Eq6Plant | None] = [None] * n
        else:
            bounds = np.linspace(0, n, self.threads + 1).round().astype(np.int64)
            self._copy_of = np.searchsorted(bounds[1:], np.arange(n), side="right")  # the thread (model copy) of each vehicle
            base = compiled_model("body", vehicle_for_flight(self._nominal, inertia_variation=self._options["inertia_variation"],
                                                             mass_variation=self._options["mass_variation"], seed=int(spec.seed)), self._physics_dt)[0]  # fmt: skip
            self._shared = SharedModel(base, self.threads)
            self._patch = np.zeros((n, 0), dtype=np.uint8)
            self._patch_at = np.zeros((n, 0), dtype=np.int64)
            self._patch_sizes, self._patch_offsets = self._shared.layout()
            self._data = [mujoco.MjData(base) for _ in range(n)]
            self._views: list[tuple[np.ndarray, ...] | None] = [None] * n
            self._addresses = np.zeros((n, len(ADDRESS_SLOTS)), dtype=np.int64)
            self._scale = np.zeros((n, 6))
        for i in range(n):
            self._fly_vehicle(i, spec.seed + i)

        if self.normalize_actions:
            self.single_action_space = spaces.Box(-1.0, 1.0, (4,), np.float64)
        else:
            self.single_action_space = spaces.Box(lower0, upper0, (4,), np.float64)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float64)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._scratch = np.zeros((self.threads, 20))  # each thread's working arrays (the kernels allocate nothing)
        self._bind_kernel()
        self._gang = None
        if self.threads > 1:
            from quadctl.executor.gang import Gang

            self._gang = Gang(self.threads)
            self._release = weakref.finalize(self, self._gang.release)  # an environment never closed ends its threads too
            bounds = np.linspace(0, n, self.threads + 1).round().astype(np.int64)
            self._slices = list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))

    def _bind_kernel(self) -> None:
        """The kernel's arrays, in place for the environment's life (bound again when the shared
        model's patch grows)."""
        t = self.task
        common = (self._stepping, self._flags, self._mid, self._half, self._lower, self._upper, self._inner_mem, self._inner_par, t.references, t.ahead,
                  self._tables, self._table_of, self._rows)  # fmt: skip
        if self._eq6:
            rest = (self._x, self._u, self._d, self._constants, self._h, self._work6, self._clocks, self._readout, self._wanted, self._ks, self._work,
                    self._obs, self._rewards, self._codes, self._start_failed, self._terminated, self._truncated)  # fmt: skip
            self._kernel = step_eq6
        else:
            rest = (self._patch_at, self._patch_sizes, self._patch_offsets, self._patch, self._scale, self._addresses, self._clocks, self._ks, self._work, self._obs, self._rewards, self._codes, self._physics_codes,
                    self._start_failed, self._terminated, self._truncated, MJ_STEP_ADDRESS)  # fmt: skip
            self._kernel = step_mujoco
        self._kernel_args = (*common, *rest)

    # --- memory, before anything is built -------------------------------------------------------
    def _vehicle_bytes(self, first: Any, task: Any, per_vehicle_tables: bool) -> int:
        """One vehicle's state: its MuJoCo data (the buffer and the arena pages a step uses; the model
        is shared, :class:`SharedModel`, its patched arrays counted whole), its disturbance table where
        stages draw it per vehicle, its rows of the kernel's arrays."""
        arrays = 8 * (3 * task.observation_size + 64 + len(INNER) + 5 * 12 + READOUT_SIZE)
        table = task.disturbances.nbytes if per_vehicle_tables else 0
        if self._eq6:
            return arrays + table
        data = first.physics.data.ptr
        model = first.physics.model.ptr
        patch = sum(getattr(model, name).nbytes for name in ("body_mass", "body_inertia", "body_subtreemass", "body_invweight0", "dof_M0",
                                                             "dof_invweight0", "dof_damping", "actuator_acc0"))  # fmt: skip
        return arrays + table + int(data.nbuffer) + 16 * 4096 + 2 * patch

    # --- vehicles -------------------------------------------------------------------------------
    def _fly_vehicle(self, i: int, seed: int) -> None:
        """Sub-environment i flies the flight of ``quadctl fly --seed seed``, as the single environment's
        ``_fly_vehicle``: its vehicle, and its environment stages' draws (their table) where it has any."""
        if seed == self.vehicle_seeds[i]:
            return
        if self._per_vehicle_tables:  # the spec's own seed's table is sub-environment 0's at construction
            seeded = self._first_table if seed == self._spec.seed else load(self._spec.replace(seed=int(seed)), **self._load_options).task.disturbances
            self._tables[i] = seeded
        o = self._options
        vehicle = vehicle_for_flight(self._nominal, inertia_variation=o["inertia_variation"], mass_variation=o["mass_variation"], seed=int(seed))
        self._vehicles[i] = vehicle
        self.vehicle_seeds[i] = seed
        if self._eq6:
            plant = Eq6Plant(vehicle, timestep=self._physics_dt)
            self._plants[i] = plant
            self._constants[i] = plant.constants
            self._lower[i], self._upper[i] = plant.params.limits.lower(), plant.params.limits.upper()
            return
        model = compiled_model("body", vehicle, self._physics_dt)[0]
        shared = self._shared
        new = shared.differing(model)
        if new:  # an array no vehicle differed in before: patched from now on, for every vehicle
            shared.fields += new
            self._patch_sizes, self._patch_offsets = shared.layout()
            self._patch = np.zeros((self.num_envs, int(self._patch_sizes.sum())), dtype=np.uint8)
            self._patch_at = np.stack([shared.addresses(int(c)) for c in self._copy_of])
            for j, other in enumerate(self._vehicles):
                if other is not None and j != i:
                    self._patch[j] = shared.values(compiled_model("body", other, self._physics_dt)[0])
            if hasattr(self, "_kernel_args"):
                self._bind_kernel()
        self._patch[i] = shared.values(model)
        data = self._data[i]
        params = params_from_model(model)
        body = model.body(VEHICLE_BODY)
        joint = int(body.jntadr[0])
        q, v = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
        pose, twist = data.qpos[q : q + 7], data.qvel[v : v + 6]
        wrench = data.xfrc_applied[int(body.id)] if self._wrench == "xfrc" else data.qfrc_applied[v : v + 6]
        copy_index = int(self._copy_of[i])
        shared_model = shared.models[copy_index]
        self._views[i] = (copy_index, data, pose, twist, data.actuator_force)
        self._addresses[i] = mujoco_addresses(shared_model, data, pose, twist, wrench)
        jxx, jyy, jzz = params.inertia
        self._scale[i] = [params.mass] * 3 + [jxx, jyy, jzz]
        self._lower[i], self._upper[i] = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]

    def _reset_vehicle(self, i: int) -> None:
        """Sub-environment i's episode begins: the single environment's ``reset`` (dm_control's reset
        forward, the start pose, the disturbance table from its first row, the first observation)."""
        task, pose = self.task, self.task.pose
        self._rows[i] = self._ks[i] = 0
        self._work[i, 0:4] = self._upper[i]
        self._work[i, 4:8] = 0.0
        self._inner_mem[i] = 0.0
        self._physics_codes[i] = 0
        self._clocks[i] = 0.0
        if self._eq6:
            plant = self._plants[i]
            plant.reset(position=pose[:3], euler=pose[3:])
            self._x[i], self._u[i], self._d[i] = plant.x, 0.0, 0.0
            code, _ = observe_eq6(self._x[i], self._u[i], task.references, 0, task.ahead, self._work[i], self._obs[i])
        else:
            copy_index, data, qpose, twist, force = self._views[i]
            self._shared.write(copy_index, self._patch[i])  # the shared model is vehicle i's for its reset
            model = self._shared.models[copy_index]
            mujoco.mj_resetData(model, data)
            _forward_without_actuation(model, data)
            qpose[0:3] = pose[:3]
            qpose[3:7] = euler_to_quat(*pose[3:])
            twist[:] = 0.0
            code, _ = observe(qpose, twist, force, task.references, 0, task.ahead, self._work[i], self._obs[i])
            _forward_without_actuation(model, data)
        self._codes[i] = 0
        self._start_codes[i] = code
        self._start_failed[i] = code != 0
        self._started[i] = True

    def _np_random_of(self, i: int) -> np.random.Generator:
        if self._generators[i] is None:  # as gymnasium.Env.np_random: seeded from the OS where never seeded
            self._generators[i], _ = seeding.np_random()
        return self._generators[i]

    def _reset_one(self, i: int, seed: int | None) -> None:
        """The single environment's ``reset(seed=seed)`` of sub-environment i."""
        if seed is not None:
            self._generators[i], _ = seeding.np_random(seed)
            self._fly_vehicle(i, seed)
        elif self.randomize_vehicle and self._started[i]:
            self._fly_vehicle(i, int(self._np_random_of(i).integers(SEED_RANGE)))
        self._reset_vehicle(i)

    # --- Gymnasium's VectorEnv -------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (list, tuple)):
            require(len(seed) == n, "seed", f"one seed (or None) per sub-environment, {n}", len(seed))
            seeds = [None if s is None else check_seed(s) for s in seed]
        else:
            base = check_seed(seed)
            check_seed(base + n - 1, "seed + num_envs - 1")
            seeds = [base + i for i in range(n)]
        if seed is not None and not isinstance(seed, (list, tuple)):
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        for i in range(n):
            self._reset_one(i, seeds[i])
        self._autoreset[:] = False
        self._stepping[:] = True
        self._pending = False
        self._running = True
        return self._obs.copy(), self._info()

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._running:
            raise ConfigError("step() needs running episodes: call reset() first")
        a = actions
        if not (type(a) is np.ndarray and a.dtype == np.float64 and a.shape == self._action_shape and a.flags.c_contiguous):
            a = np.asarray(actions)
            require(a.shape == self._action_shape, "actions", f"shape ({self.num_envs}, 4): 4 values per sub-environment", a.shape)
            require(a.dtype.kind in "fiu", "actions", "real numbers (a float or integer dtype)", a.dtype)
            a = np.ascontiguousarray(a, dtype=np.float64)
        resetting = self._autoreset
        pending = self._pending
        if pending:
            np.logical_not(resetting, out=self._stepping)
        if np.isnan(a).any():
            bad = np.isnan(a) & self._stepping[:, None]
            if bad.any():
                i, c = (int(v) for v in np.argwhere(bad)[0])
                require(False, f"actions[{i}, {c}]", f"a number (U{c + 1} of sub-environment {i} is NaN)", float(a[i, c]))
        ended = self._run(a)
        if ended < 0:  # the inner loops made a NaN command of finite actions
            i = -ended - 1
            raise ConfigError(f"actions[{i}]: the {self.level} loops made U{-self._codes[i]} NaN from {a[i].tolist()}")
        if pending:
            for i in np.flatnonzero(resetting):
                self._reset_one(int(i), None)
            self._stepping[:] = True
        terminated, truncated = self._terminated.copy(), self._truncated.copy()
        info = self._info(terminated if ended else None)
        self._pending = ended > 0
        if ended:
            np.logical_or(terminated, truncated, out=self._autoreset)
        elif pending:
            self._autoreset[:] = False
        return self._obs.copy(), self._rewards.copy(), terminated, truncated, info

    def _run(self, a: np.ndarray) -> int:
        if self._gang is None:
            return int(self._kernel(0, self.num_envs, a, self._scratch[0], *self._kernel_args))
        ended = [0] * len(self._slices)

        def part(j: int, lo: int, hi: int) -> None:
            ended[j] = int(self._kernel(lo, hi, a, self._scratch[j], *self._kernel_args))

        self._gang.run([(lambda j=j, lo=lo, hi=hi: part(j, lo, hi)) for j, (lo, hi) in enumerate(self._slices)])
        nan = [e for e in ended if e < 0]
        return nan[0] if nan else sum(ended)

    def _failure(self, i: int) -> dict | None:
        t, lim = self.task, self.task.limits
        if self._start_failed[i]:
            return failure_dict(failure_of(int(self._start_codes[i]), 0.0, 0.0, lim.max_position_error, lim.max_tilt))
        if self._physics_codes[i]:
            return failure_dict(reset_error(int(self._physics_codes[i]), float(self._clocks[i, 0] - 1.0) * self._physics_dt))
        if self._codes[i] > 0:
            return failure_dict(failure_of(int(self._codes[i]), int(self._ks[i]) * t.control_dt, float(self._clocks[i, 0]) * self._physics_dt,
                                           lim.max_position_error, lim.max_tilt))  # fmt: skip
        return None

    def _info(self, terminated: np.ndarray | None = None) -> dict[str, Any]:
        """Gymnasium's vector info: per sub-environment the time t_k, the vehicle seed and a failure."""
        info: dict[str, Any] = {"time": self._ks * self._control_dt, "_time": self._everyone, "seed": self.vehicle_seeds.copy(), "_seed": self._everyone}
        if terminated is not None and terminated.any():
            failures = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(terminated):
                failures[i] = self._failure(int(i))
            info["failure"], info["_failure"] = failures, terminated.copy()
        return info

    def close_extras(self, **kwargs: Any) -> None:
        if self._gang is not None:
            self._release.detach()
            self._gang.close()
            self._gang = None

    # --- quadctl ----------------------------------------------------------------------------------
    def control_timestep(self) -> float:
        """The control step, s (dm_control's name: what :func:`quadctl.env.policy` reads)."""
        return float(self._control_dt)

    @property
    def nominal(self) -> Any:
        """The nominal vehicle the controllers are built for (the flight's)."""
        return self._nominal

    def action_of(self, commands: Any) -> np.ndarray:
        """The actions that apply ``commands`` (N x U1..U4): themselves, or their normalised form."""
        u = np.asarray(commands, dtype=np.float64)
        return (u - self._mid) / self._half if self.normalize_actions else u.copy()

    def observation_dict(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """The named observation (views) of one sub-environment's flat observation."""
        return self.task.unflatten(observation)

    @property
    def step_indices(self) -> np.ndarray:
        """k of each sub-environment: control steps since its reset."""
        return self._ks.copy()


def make_vector(num_envs: int = 1, **kwargs: Any) -> TrackVectorEnv:
    """The vector entry point of ``quadctl/Track-v0`` (``gymnasium.make_vec``'s ``vector_entry_point``)."""
    return TrackVectorEnv(num_envs, **kwargs)


__all__ = ["TrackVectorEnv", "make_vector", "step_mujoco", "step_eq6", "vehicle_command"]
