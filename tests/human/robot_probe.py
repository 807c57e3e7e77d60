"""The real robot in the loop of the human tests, with a scripted robot instead of a policy.

``ProbeTrial`` builds a `handover_sim.trial.loop.Trial` (FR3 + F/T + Franka Hand holding a
catalogue object, the human hand of a given participant profile) and steps it like the
trial loop does, but the robot's reference is set by the test (hold still, or probe
±1 cm vertically) and the gripper opens when the test says so. Forces are read through
the robot's momentum observer (`observation.force_n`: the human's force on the held
object, world frame, f_z > 0 pushes up), as a policy sees them.

The participant is written to a participants file in ``directory`` and the trial reads it
by path (``population = PATH``), exactly as a user's own file would be read.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import numpy as np

from handover_sim.human.population import profiles_to_toml
from handover_sim.human.profile import ParticipantProfile
from handover_sim.human.range import Range
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.trial.loop import Trial

#: Light, medium, heavy catalogue objects (the paper names the toothbrush and the bleach).
WEIGHTS = {"light": "toothbrush", "medium": "potted_meat_can", "heavy": "bleach_cleanser"}
#: The phase in which each behaviour's signature is measured.
STEADY = {
    "firm_grasp": ("hold.still",),
    "touch_from_below": ("touch_from_below.press",),
    "lateral_push": ("lateral_push.press",),
    "upward_pull": ("upward_pull.pull",),
}


def fixed_profile(profile: ParticipantProfile, **arm) -> ParticipantProfile:
    """``profile`` with every range collapsed to its midpoint (a deterministic person)."""
    def mid(params):
        return replace(params, **{k: Range(lo=(v.lo + v.hi) / 2, hi=(v.lo + v.hi) / 2) for k, v in vars(params).items()})

    out = profile.with_params(**{name: mid(params) for name, params in profile.params.items()})
    if arm:
        out = replace(out, arm=replace(out.arm, **arm))
    return out


def write_participant(directory: Path, profile: ParticipantProfile) -> Path:
    """A participants file holding ``profile`` (read back through the normal loader)."""
    text = profiles_to_toml({profile.id: profile}, header="Test participant (tests/human).")
    path = Path(directory) / f"participant_{profile.id}_{hashlib.sha1(text.encode()).hexdigest()[:10]}.toml"
    if not path.exists():
        path.write_text(text)
    return path


class ProbeTrial:
    """One object × participant × behaviour with the real robot under a scripted reference."""

    def __init__(self, obj: str, profile: ParticipantProfile, directory: Path, *, behaviour: str | None,
                 seed: int = 0) -> None:
        spec = TrialSpec(
            trial_id=f"{profile.id}/{obj}/probe", experiment="tests", participant=profile.id,
            population=str(write_participant(directory, profile)), object=obj, method="force_thr",
            session_order=0, plan_index=0, seed=seed, behaviour=behaviour,
            settings=TrialSettings(max_duration_s=60.0),
        )
        self.trial = trial = Trial(resolve_job(spec))
        trial.setup()
        self.rig, self.agent, self.data = trial.rig, trial.agent, trial.data
        self.load_n = trial.load_n
        #: The robot's reference (world, m); the robot holds its start pose by default.
        self.reference = trial.rig.state.position.copy()
        #: Height the probes are measured from (the robot's reference at the start, m).
        self.start_z = float(self.reference[2])
        self.released = False
        self.sense = trial.hand.sense(trial.object_id, 0.0, object_geoms=trial.object_geoms)
        self.force = np.zeros(3)
        self.hand_on_robot_s = 0.0

    @property
    def t(self) -> float:
        return self.trial.time_s

    def step(self, n: int = 1) -> None:
        """``n`` physics steps in the trial loop's order, the robot tracking ``reference``."""
        tr, rig, hand = self.trial, self.rig, self.trial.hand
        for _ in range(n):
            tr.time_s += rig.dt
            t = tr.time_s
            rig.begin_step()
            step = round(t / rig.dt)
            if (step - 1) % self.agent.constants.update_period_steps == 0:  # the human's rate, as in the trial loop
                hand.apply(self.agent.step(t, self.sense))
            obs = tr.observation = rig.observation(t, rig.camera.update(t, hand.palm_position()))
            self.force = obs.force_n
            if not self.released:
                rig.controller.set_target(self.reference)
            rig.end_step()
            self.sense = tr.sense = hand.sense(tr.object_id, t, object_geoms=tr.object_geoms)
            if self.sense.touching_other:
                self.hand_on_robot_s += rig.dt
            if self.released:
                tr.drop.update(self.data, t)
            elif self.sense.palm_n + self.sense.thumb_n + self.sense.finger_n > 0.1:
                tr.labeler.update(self.data)

    def run_until(self, phases: tuple[str, ...], timeout_s: float = 20.0) -> bool:
        end = self.t + timeout_s
        while self.t < end:
            if self.agent.phase_name in phases:
                return True
            self.step()
        return False

    def mean_force(self, seconds: float) -> np.ndarray:
        n = max(1, int(round(seconds / self.rig.dt)))
        total = np.zeros(3)
        for _ in range(n):
            self.step()
            total += self.force
        return total / n

    def probe(self, dz_m: float, *, ramp_s: float = 0.2, hold_s: float = 0.3, window_s: float = 0.1) -> np.ndarray:
        """Move the robot's reference to ``dz_m`` from its start height (ramp, hold) and
        return the mean observer force over the last ``window_s``."""
        z0, z1 = float(self.reference[2]), float(self.start_z + dz_m)
        n = int(round(ramp_s / self.rig.dt))
        for i in range(n):
            self.reference[2] = z0 + (z1 - z0) * (i + 1) / n
            self.step()
        self.step(int(round((hold_s - window_s) / self.rig.dt)))
        return self.mean_force(window_s)

    def release(self) -> tuple[bool, object]:
        """Open the gripper now (without the command latency, so the fingers move at
        once); returns the firm-grasp label at this instant."""
        firm, details = self.trial.labeler.label()
        self.rig.gripper.open(self.data, immediately=True)
        self.released = True
        self.trial.drop.start(self.data, self.t)
        return firm, details

    def warnings(self) -> list[str]:
        import mujoco

        return [mujoco.mjtWarning(i).name for i, w in enumerate(self.data.warning) if w.number]

    def finite(self) -> bool:
        return bool(np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all())

    def applied_forces_zero(self) -> bool:
        return not self.data.xfrc_applied.any() and not self.data.qfrc_applied.any()
