"""Release policies: the paper's ActiveSensing and the ForceThr / WeightThr baselines."""

from handover_sim.policy.active_sensing.policy import ActiveSensing, ActiveSensingConfig
from handover_sim.policy.interface import Policy, RateClock
from handover_sim.policy.baselines.force_thr import ForceThr, ForceThrConfig
from handover_sim.policy.loading import load_policy, load_policy_config
from handover_sim.policy.registry import get, names, register
from handover_sim.policy.baselines.weight_thr import WeightThr, WeightThrConfig

__all__ = [
    "ActiveSensing",
    "ActiveSensingConfig",
    "ForceThr",
    "ForceThrConfig",
    "Policy",
    "RateClock",
    "WeightThr",
    "WeightThrConfig",
    "get",
    "load_policy",
    "load_policy_config",
    "names",
    "register",
]
