"""User policy classes that misbehave, as `--method tests.policy.misbehaving:Name`
(a heavy object, load L > 1 N, triggers the ones that fail on some trials only)."""

import os
import sys
import time

import numpy as np

from handover_sim.policy.baselines.force_thr import ForceThr
from handover_sim.sensing.observation import Action

HEAVY_N = 1.0


class ExitsOnHeavy(ForceThr):
    def reset(self, load_n, obs):
        if load_n > HEAVY_N:
            sys.exit(3)
        super().reset(load_n, obs)


class HardExitsOnHeavy(ForceThr):
    def reset(self, load_n, obs):
        if load_n > HEAVY_N:
            os._exit(3)
        super().reset(load_n, obs)


class RaisesInInit(ForceThr):
    def __init__(self, config=None):
        raise ValueError("no robot today")


class RaisesInReset(ForceThr):
    def reset(self, load_n, obs):
        raise ValueError("cannot reset")


class RaisesInStep(ForceThr):
    def step(self, obs):
        if obs.time_s > 0.05:
            raise ZeroDivisionError("mid-trial")
        return super().step(obs)


class ReturnsNone(ForceThr):
    def step(self, obs):
        return None


class ReturnsTuple(ForceThr):
    def step(self, obs):
        return (obs.position_m, False)


class ReturnsTwoVector(ForceThr):
    def step(self, obs):
        return Action(np.zeros(2), False)


class ReleaseNo(ForceThr):
    def step(self, obs):
        return Action(obs.position_m, "no")


class RatesString(ForceThr):
    def rates_hz(self):
        return "fast"


class Sleeps(ForceThr):
    def step(self, obs):
        time.sleep(1.0)
        return super().step(obs)

