"""A trial job: everything one trial needs, resolved once at planning and picklable.

Planning (`handover_sim.experiment.plan`) reads the object catalogue, the participants
file, the behaviour library and the policy files once per distinct name and puts the
resulting frozen content into each job. A worker builds `Trial(job)` from the job alone
and reads no content file (only the robot's and the hand's MJCF, package assets). A
cluster executor ships exactly these jobs; the policy class travels as an importable
reference (pickle stores classes by module and qualified name).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Mapping

from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.human.behaviours import BehaviourLibrary
from handover_sim.human.population import ParticipantProfile
from handover_sim.objects.catalog import ObjectSpec
from handover_sim.policy.guard import make_guarded
from handover_sim.policy.interface import Policy
from handover_sim.robot.settings import RobotSettings
from handover_sim.sensing.config import SensingConfig

__all__ = ["TrialJob"]


@dataclass(frozen=True, kw_only=True, eq=False)
class TrialJob:
    """One trial to run: its identity (`spec`, the results row's first columns, with
    the trial, robot and sensing settings and the policy overrides) and the resolved
    content it runs with (the policy config has the overrides merged)."""

    spec: TrialSpec
    object: ObjectSpec
    participant: ParticipantProfile
    behaviours: BehaviourLibrary
    #: The policy class (importable: module + qualified name) and its frozen config.
    policy_class: type[Policy]
    policy_config: Any

    def __post_init__(self) -> None:
        cls = self.policy_class
        if not (isinstance(cls, type) and issubclass(cls, Policy)):
            raise TypeError(f"policy_class must be a Policy subclass, got {cls!r}")
        if not isinstance(self.policy_config, cls.config_class):
            raise TypeError(f"{cls.__name__} needs a {cls.config_class.__name__}, "
                            f"got {type(self.policy_config).__name__}")
        # A job must cross process boundaries: the class has to be found again by name.
        found: Any = importlib.import_module(cls.__module__)
        for part in cls.__qualname__.split("."):
            found = getattr(found, part, None)
        if found is not cls:
            raise TypeError(f"policy class {cls.__qualname__} is not importable as "
                            f"{cls.__module__}:{cls.__qualname__} (define it at module level)")

    @property
    def trial_id(self) -> str:
        return self.spec.trial_id

    @property
    def seed(self) -> int:
        return self.spec.seed

    @property
    def settings(self) -> TrialSettings:
        return self.spec.settings

    @property
    def robot(self) -> RobotSettings:
        """Gripper latency, wrist reach and operational box the rig runs with."""
        return self.spec.robot

    @property
    def sensing(self) -> SensingConfig:
        """F/T, observer and camera settings (noise and faults)."""
        return self.spec.sensing

    @property
    def policy_overrides(self) -> Mapping[str, Any]:
        """The `[policy.<method>]` overrides already merged into `policy_config`."""
        return self.spec.policy

    @property
    def behaviour(self) -> str | None:
        """The behaviour forced for the whole trial, or None for the profile's mix."""
        return self.spec.behaviour

    def make_policy(self) -> Policy:
        """A fresh policy instance for this trial (a user's class behind the checks of
        `handover_sim.policy.guard`)."""
        return make_guarded(self.policy_class, self.policy_config)
