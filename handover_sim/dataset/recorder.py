"""The dataset's per-step records: a trial recorder that keeps what the robot saw and
the ground truth, at a fixed rate (docs/dataset.md lists every column with its unit
and frame).

It consumes the trial's frames (`handover_sim.trial.frame`) like any recorder and asks
for the firm-grasp label at every step (``wants_labels``), so ``firm_now`` is the
trial's own rule over its 20 ms window of contacts, exactly as the trial judges it at
the fingers' opening. Rows are taken every ``1000 / rate_hz`` physics steps (the grid,
``on_grid``) and at every step with an event (first contact, release, fingers open),
and at the last step.
"""

from __future__ import annotations

import math

import pyarrow as pa

from handover_sim.physics import steps_per_period
from handover_sim.trial.frame import StepFrame, TrialInfo
from handover_sim.trial.outcome import CONTACT_FORCE_N
from handover_sim.trial.result import TrialResult

__all__ = ["DEFAULT_RATE_HZ", "STEP_COLUMNS", "StepRecorder"]

#: Rows per simulated second by default: the contact model's 200 Hz (the fastest rate a
#: release method samples the force at).
DEFAULT_RATE_HZ = 200.0

_XYZ = ("x", "y", "z")
_VECTORS = (  # column stem, observation / frame field
    ("f", "force_n", "n"), ("u", "desired_velocity_mps", "mps"), ("q", "position_m", "m"),
    ("v", "velocity_mps", "mps"), ("r", "reference_m", "m"), ("hand", "hand_position_m", "m"),
)
_WRENCH = ("ft_fx_n", "ft_fy_n", "ft_fz_n", "ft_tx_nm", "ft_ty_nm", "ft_tz_nm")

#: Column → Arrow type of the steps table, in order (the per-trial identity columns
#: trial_id, participant, object, method are added by the writer).
STEP_COLUMNS: dict[str, pa.DataType] = {
    "step": pa.int32(), "time_s": pa.float64(), "on_grid": pa.bool_(), "events": pa.string(),
    **{f"{stem}_{a}_{unit}": pa.float64() for stem, _, unit in _VECTORS for a in _XYZ},
    **{f"rd_{a}_m": pa.float64() for a in _XYZ},
    **{name: pa.float64() for name in _WRENCH},
    "load_n": pa.float64(), "gripper_opening_m": pa.float64(),
    "human_contact_n": pa.float64(), "palm_n": pa.float64(), "thumb_n": pa.float64(), "finger_n": pa.float64(),
    "human_touch": pa.bool_(), "firm_now": pa.bool_(), "behaviour": pa.string(), "phase": pa.string(),
    "released": pa.bool_(), "fingers_open": pa.bool_(),
}


class StepRecorder:
    """Collects one trial's rows; ``table()`` gives them as an Arrow table."""

    #: The trial updates the firm-grasp labeler every step from the first contact.
    wants_labels = True

    def __init__(self, rate_hz: float = DEFAULT_RATE_HZ) -> None:
        self.rate_hz = float(rate_hz)
        self._every = 1
        self._cols: dict[str, list] = {name: [] for name in STEP_COLUMNS}

    def start(self, info: TrialInfo, frame: StepFrame) -> None:
        every = steps_per_period(self.rate_hz, info.dt)
        if every is None:
            raise ValueError(f"rate {self.rate_hz} Hz must divide the {1.0 / info.dt:g} Hz physics rate")
        self._every = every
        self._cols = {name: [] for name in STEP_COLUMNS}
        self.step(frame)

    def wants(self, step: int) -> bool:
        return step % self._every == 0

    def step(self, frame: StepFrame) -> None:
        c, obs, robot, truth = self._cols, frame.observation, frame.robot, frame.truth
        c["step"].append(frame.step)
        c["time_s"].append(frame.time_s)
        c["on_grid"].append(frame.step % self._every == 0)
        c["events"].append(";".join(frame.events))
        for stem, name, unit in _VECTORS:
            vector = getattr(obs, name)
            for i, a in enumerate(_XYZ):
                c[f"{stem}_{a}_{unit}"].append(float(vector[i]))
        for i, a in enumerate(_XYZ):
            c[f"rd_{a}_m"].append(float(robot.target_m[i]))
        for i, name in enumerate(_WRENCH):
            c[name].append(float(robot.ft_wrench[i]))
        c["load_n"].append(float(robot.load_n))
        c["gripper_opening_m"].append(float(robot.gripper_opening_m))
        sense = truth.sense
        contact = truth.human_contact_n
        c["human_contact_n"].append(float(contact))
        for name in ("palm_n", "thumb_n", "finger_n"):
            c[name].append(math.nan if sense is None else float(getattr(sense, name)))
        c["human_touch"].append(bool(contact > CONTACT_FORCE_N))
        c["firm_now"].append(bool(truth.firm_now))
        c["behaviour"].append(truth.behaviour)
        c["phase"].append(truth.phase)
        c["released"].append(truth.release_time_s is not None)
        c["fingers_open"].append(truth.fingers_open_time_s is not None)

    def finish(self, info: TrialInfo, result: TrialResult) -> None:
        pass

    def table(self) -> pa.Table:
        return pa.table({name: pa.array(values, type=STEP_COLUMNS[name]) for name, values in self._cols.items()})

