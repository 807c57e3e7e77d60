"""One set-up per paired cell: a trial's physical set-up simulated once and the other
methods of its cell started from a snapshot of it.

With `pairing = "common"` the methods of one participant × object meet the same seed,
so the same start pose, the same sensor noise and the same human; their set-ups (the
start pose, the grasp and 0.5 s of settling, the load window and 0.6 s more: 1.3 s of
physics, `RobotRig.grasp` and `RobotRig.hold_and_measure_load`) are one computation.
`SetupShare` holds the set-ups a worker has simulated for one cell; `Trial.setup` asks
it before simulating one (`SetupShare.restore`) and hands it a finished one
(`SetupShare.keep`). The rest of the set-up (the outcome watch's grasp, the agent's
reset, `start_handover`, `policy.reset`, the first sense) is cheap and runs in every
trial as before, on the restored state.

What a snapshot holds (`SetupSnapshot`): everything the physical set-up touches:
    the MuJoCo state        `mujoco.mj_copyData` into the trial's own MjData
    the rig                 every attribute of the rig and its components (ArmState,
                            controller, gripper, F/T sensor, observer, camera), arrays
                            copied INTO the trial's own arrays (the compiled step reads
                            them through address tables, `rig.step`: never rebound),
                            generators by their bit-generator state
    the step table          its flags and integers, never its addresses
    the trial               the three generators' states, load_n, start_tcp
A set-up is shared only between trials whose key (`setup_key`) is equal: participant,
population, object, seed, trial/robot/sensing settings, the controller config the rig
runs (methods whose `ControllerConfig` differs get their own set-up), the sampled start
pose and the model's sizes. The guard is a bit-identity test (tests/trial/
test_setup_share.py): rows with shared set-ups equal rows simulating each one.
"""

from __future__ import annotations

import copy
import enum
import math
import types
from typing import Any

import mujoco
import numpy as np

from handover_sim.rig import step as rig_step
from handover_sim.rig.step import StepTable

__all__ = ["SetupShare", "SetupSnapshot", "setup_key"]

# A trial is a `handover_sim.trial.loop.Trial` (not imported: loop imports this module).

_VALUES = (type(None), bool, int, float, complex, str, bytes, slice, range, frozenset, enum.Enum, np.generic)
#: Rig attributes a snapshot leaves alone: the compiled model and its data (copied
#: whole), and the caches keyed by an object's identity (`RobotRig.touches`).
_SKIP = frozenset({"model", "data", "_touch_key", "_touch_mask"})

_REF, _ARRAY, _RNG, _VALUE, _COPY, _OBJECT, _SEQUENCE = range(7)


def setup_key(trial: Any) -> tuple:
    """What must be equal for two trials to share a set-up (after the start pose is drawn)."""
    spec, model = trial.job.spec, trial.model
    return (spec.participant, spec.population, spec.object, spec.seed, repr(spec.settings), repr(spec.robot),
            repr(spec.sensing), repr(trial.rig.controller.config), trial.start_tcp.tobytes(),
            (model.nq, model.nv, model.nu, model.nbody, model.ngeom, model.nsensordata))


def _address_slots(table: StepTable) -> frozenset[int]:
    """The step table's slots holding addresses (the rest: flags and integers)."""
    views = table._keep[0]
    return frozenset(views) | {rig_step.A_FT_COUNT, rig_step.A_ARM_CLOCK}


def _capture(value: Any, memo: dict[int, Any]) -> tuple:
    if isinstance(value, _VALUES):  # immutable: never shared state (and small ints share ids)
        return (_VALUE, value)
    if id(value) in memo:
        return (_REF,)
    memo[id(value)] = value  # kept alive: ids stay unique while capturing
    if isinstance(value, np.ndarray):
        return (_ARRAY, value.copy(), value.flags.writeable)
    if isinstance(value, np.random.Generator):
        return (_RNG, copy.deepcopy(value.bit_generator.state))
    if isinstance(value, (list, dict, set, tuple)) or type(value).__name__ == "deque":
        if isinstance(value, tuple) and _is_struct(value):
            return (_SEQUENCE, tuple(_capture(v, memo) for v in value))
        return (_COPY, copy.deepcopy(value))
    if isinstance(value, (type, types.FunctionType, types.MethodType, types.BuiltinFunctionType)):
        return (_REF,)  # behaviour, not state (a bound method is built by the trial's own __init__)
    if callable(value) and type(value).__module__.startswith("numba"):
        return (_REF,)  # a compiled kernel (numba dispatcher) the rig calls: behaviour too
    if type(value).__module__.startswith("mujoco"):
        raise TypeError(f"a set-up snapshot cannot copy a {type(value).__qualname__} held by the rig")
    if type(value).__module__.startswith("handover_sim") and (hasattr(value, "__dict__") or _slots(value)):
        return (_OBJECT, {name: _capture(v, memo) for name, v in _attributes(value) if name not in _SKIP})
    raise TypeError(f"a set-up snapshot does not know how to copy a {type(value).__module__}."
                    f"{type(value).__qualname__}")


def _is_struct(value: tuple) -> bool:
    """A named tuple of the package (an array struct: its arrays are copied in place)."""
    return hasattr(value, "_fields") and type(value).__module__.startswith("handover_sim")


def _slots(value: Any) -> list[str]:
    return [s for cls in type(value).__mro__ for s in getattr(cls, "__slots__", ()) if s not in ("__dict__",
                                                                                                 "__weakref__")]


def _attributes(value: Any) -> list[tuple[str, Any]]:
    out = list(vars(value).items()) if hasattr(value, "__dict__") else []
    out += [(s, getattr(value, s)) for s in _slots(value) if hasattr(value, s)]
    return out


def _restore(owner: Any, name: str | int | None, current: Any, node: tuple, done: set[int]) -> None:
    """Put `node` (a captured value) where `current` is (attribute `name` of `owner`)."""
    kind = node[0]
    if kind == _REF:
        return
    if kind == _ARRAY:
        array, writeable = node[1], node[2]
        if (isinstance(current, np.ndarray) and current.flags.writeable and current.shape == array.shape
                and current.dtype == array.dtype):
            if id(current) not in done:
                np.copyto(current, array)
                done.add(id(current))
            return
        fresh = array.copy()
        fresh.flags.writeable = writeable
        _set(owner, name, fresh)
    elif kind == _RNG:
        current.bit_generator.state = copy.deepcopy(node[1])
    elif kind == _VALUE:
        value = node[1]
        same = current is value or (type(current) is type(value) and (
            current == value if not isinstance(value, float) else
            (current == value or (math.isnan(current) and math.isnan(value)))))
        if not same:
            _set(owner, name, value)
    elif kind == _COPY:
        if not _equal(current, node[1]):
            _set(owner, name, copy.deepcopy(node[1]))
    elif kind == _SEQUENCE:
        for i, (item, sub) in enumerate(zip(current, node[1])):
            _restore(current, i, item, sub, done)
    elif kind == _OBJECT:
        if id(current) in done:
            return
        done.add(id(current))
        for attribute, sub in node[1].items():
            _restore(current, attribute, getattr(current, attribute), sub, done)


def _equal(a: Any, b: Any) -> bool:
    """Equal containers (of values); False where equality is not a plain bool (arrays)."""
    try:
        return type(a) is type(b) and bool(a == b)
    except (TypeError, ValueError):
        return False


def _set(owner: Any, name: str | int | None, value: Any) -> None:
    if isinstance(name, int):  # an item of an array struct: its arrays are only copied into
        raise TypeError(f"a set-up snapshot would rebind item {name} of {type(owner).__qualname__}")
    setattr(owner, name, value)  # a frozen struct raises here: by design


class SetupSnapshot:
    """A trial's state right after its physical set-up (see the module docstring)."""

    def __init__(self, trial: Any) -> None:
        self.key = setup_key(trial)
        self.data = mujoco.MjData(trial.model)
        mujoco.mj_copyData(self.data, trial.model, trial.data)
        self.rngs = tuple(copy.deepcopy(g.bit_generator.state)
                          for g in (trial.rng_robot, trial.rng_sensing, trial.rng_human))
        self.load_n = trial.load_n
        self.start_tcp = trial.start_tcp.copy()
        rig = trial.rig
        table = rig._step
        addresses = _address_slots(table)
        self.table = {slot: int(v) for slot, v in enumerate(table.table) if slot not in addresses}
        memo: dict[int, Any] = {id(table): table, id(table.table): table.table}
        self.step_arrays = (table.peaks.copy(), table.limits.copy())
        memo.update({id(table.peaks): table.peaks, id(table.limits): table.limits})
        self.rig = _capture(rig, memo)

    def restore(self, trial: Any) -> None:
        """Into `trial` (a freshly built trial of the same key, its start pose drawn)."""
        mujoco.mj_copyData(trial.data, trial.model, self.data)
        for generator, state in zip((trial.rng_robot, trial.rng_sensing, trial.rng_human), self.rngs):
            generator.bit_generator.state = copy.deepcopy(state)
        trial.load_n = self.load_n
        trial.start_tcp = self.start_tcp.copy()
        rig = trial.rig
        table = rig._step
        for slot, value in self.table.items():
            table.table[slot] = value
        np.copyto(table.peaks, self.step_arrays[0])
        np.copyto(table.limits, self.step_arrays[1])
        done = {id(table), id(table.table), id(table.peaks), id(table.limits)}
        _restore(None, None, rig, self.rig, done)


class SetupShare:
    """The set-ups simulated for one paired cell in one worker, by `setup_key`; counts
    the set-ups simulated and restored (`handover-sim bench setup`, the tests)."""

    def __init__(self) -> None:
        self._snapshots: dict[tuple, SetupSnapshot] = {}
        self.simulated = 0
        self.restored = 0

    def restore(self, trial: Any) -> bool:
        """Put a kept set-up of `trial`'s key into it; False: none kept (simulate it)."""
        snapshot = self._snapshots.get(setup_key(trial))
        if snapshot is None:
            return False
        snapshot.restore(trial)
        self.restored += 1
        return True

    def keep(self, trial: Any) -> None:
        """`trial` has just simulated its set-up: keep a snapshot for its cell's others."""
        self.simulated += 1
        self._snapshots[setup_key(trial)] = SetupSnapshot(trial)
