"""A robot stand-in for the human tests: a stiff slide-joint "gripper" holding an object.

STAND-IN: this replaces the FR3 + F/T + Franka Hand until the trial runner exists. The
gripper base moves only along world z (position actuator, kp 2e4 N/m) and holds the
object by a weld at its robot grasp pose (released by deactivating the weld). The
interaction force is
measured directly as the sum of the hand's contact forces on the object (what the
robot's momentum observer estimates). When the robot exists, the force-signature tests
measure through the robot's observer instead and this module goes away.

Layout as in the robot scene: the object is held upright at the handover point with its
closing axis (object x) along world y, the robot on the −x side, the human on the +x side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from handover_sim.human.agent import HumanAgent, ObjectFacts
from handover_sim.human.behaviours import BehaviourLibrary, Range
from handover_sim.human.hand import HandParams, HumanHand, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.human.population import ParticipantProfile

HANDOVER_M = np.array([0.55, 0.0, 1.0])


def object_yaw(approach: str) -> float:
    """Rotation about z (rad) that puts the robot's approach side of the object on the
    world −x side (the robot's), keeping the closing axis (object x) along world y.
    A top approach (+z) keeps the "−y" placement."""
    return {"-y": -math.pi / 2, "+y": math.pi / 2, "-x": 0.0, "+x": math.pi}.get(approach, -math.pi / 2)


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def yaw_xmat(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
# Stand-in gains: base 2e4 N/m on 1 kg, critically damped (kv = 2√(2e4 · 1) ≈ 283).
BASE_KP, BASE_KV = 2.0e4, 283.0


def catalogue():
    """The object catalogue if the objects package is usable, else None."""
    try:
        from handover_sim.objects import get_object, load_catalog  # noqa: F401

        return load_catalog()
    except Exception:  # the objects package is being built in parallel
        return None


@dataclass(frozen=True)
class BoxObject:
    """Fallback object when the catalogue is not available: a box."""

    name: str
    mass_kg: float
    size_m: tuple[float, float, float]
    friction: float = 0.4


FALLBACK = {
    "light": BoxObject("light_box", 0.05, (0.03, 0.04, 0.15)),
    "medium": BoxObject("medium_box", 0.3, (0.05, 0.06, 0.16)),
    "heavy": BoxObject("heavy_box", 1.1, (0.06, 0.09, 0.24)),
}


def box_facts(box: BoxObject) -> ObjectFacts:
    return ObjectFacts(
        name=box.name,
        mass_kg=box.mass_kg,
        friction=box.friction,
        region_centre_m=(0.0, 0.0, 0.275 * box.size_m[2]),
        region_half_m=(0.5 * box.size_m[0], 0.5 * box.size_m[1], 0.275 * box.size_m[2]),
        human_z_m=(0.0, 0.55 * box.size_m[2]),
    )


def fixed_profile(profile: ParticipantProfile, **arm) -> ParticipantProfile:
    """``profile`` with every range collapsed to its midpoint (a deterministic person)."""
    def mid(params):
        return replace(params, **{k: Range(lo=(v.lo + v.hi) / 2, hi=(v.lo + v.hi) / 2) for k, v in vars(params).items()})

    out = replace(
        profile,
        **{name: mid(getattr(profile, name)) for name in
           ("reach", "firm_grasp", "touch_from_below", "lateral_push", "upward_pull", "hold", "give_up")},
    )
    if arm:
        out = replace(out, arm=replace(out.arm, **arm))
    return out


class StandIn:
    """Hand + object + stand-in gripper, stepped at 1 kHz with the agent in the loop."""

    def __init__(
        self,
        obj,
        profile: ParticipantProfile,
        library: BehaviourLibrary,
        *,
        seed: int = 0,
        behaviour: str | None = None,
    ) -> None:
        spec = mujoco.MjSpec()
        spec.modelname = "standin"
        spec.option.timestep = 0.001
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.05])
        spec.worldbody.add_light(name="top", pos=[0.5, 0, 3], dir=[0, 0, -1])
        if isinstance(obj, BoxObject):
            facts = box_facts(obj)
            band = (0.7 * obj.size_m[2], 0.9 * obj.size_m[2])
            tcp = np.array([0.0, 0.0, 0.8 * obj.size_m[2]])
            width = obj.size_m[0]
        else:
            facts = ObjectFacts.from_spec(obj)
            band = (obj.grasp.z_min_m, obj.grasp.z_max_m)
            tcp = np.asarray(obj.grasp.tcp_in_object_m, float)
            width = obj.grasp.width_m
        self.facts = facts
        yaw = object_yaw("-y" if isinstance(obj, BoxObject) else obj.grasp.approach)
        self.object_xmat = yaw_xmat(yaw)
        origin = HANDOVER_M - self.object_xmat @ tcp
        if isinstance(obj, BoxObject):
            body = spec.worldbody.add_body(name="object", pos=list(origin), quat=list(yaw_quat(yaw)))
            body.add_freejoint(name="object_freejoint")
            body.add_geom(
                name="object_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in obj.size_m],
                pos=[0, 0, obj.size_m[2] / 2], mass=obj.mass_kg, friction=[obj.friction, 0.004, 0.0001],
                priority=1, condim=4,
            )
        else:
            from handover_sim.objects import add_object_body

            add_object_body(spec.worldbody, obj, pos=tuple(origin), quat=yaw_quat(yaw))
        self._add_gripper(spec, band, width)
        self.params = HandParams.from_profile(profile, HANDOVER_M)
        add_human_hand(spec, self.params)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.hand = HumanHand(self.model, self.data)
        self.obj_id = self.model.body("object").id
        self.obj_geoms = self.hand.object_geoms(self.obj_id)
        self.agent = HumanAgent(profile, library, facts, np.random.default_rng(seed), behaviour=behaviour)
        self.hand.reset()
        self.close_gripper()
        self.data.ctrl[self._base] = 0.0
        mujoco.mj_forward(self.model, self.data)
        # Let the stand-in's grip settle before the human starts.
        for _ in range(200):
            mujoco.mj_step(self.model, self.data)
        self.agent.reset(
            t_s=self.data.time, hand_pos_m=self.hand.grasp_position(),
            object_pos_m=self.data.xpos[self.obj_id].copy(), object_xmat=self.object_xmat,
        )
        self.drop: DropDetector | None = None
        self.labeler = FirmGraspLabeler(self.model, self.obj_id, self.hand)
        self.human_on = True

    def _add_gripper(self, spec: mujoco.MjSpec, band, width: float) -> None:
        """Base on a z slide at the TCP, welded to the object (a perfect grasp: thin
        walls and shafts cannot slip out, so every object is held until release)."""
        base = spec.worldbody.add_body(name="standin", pos=list(HANDOVER_M), gravcomp=1)
        base.add_joint(name="standin_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
        # The gripper body sits behind the object (−x), out of the human's way.
        base.add_geom(name="standin_body", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.05, 0.02],
                      pos=[-0.08, 0, 0], mass=1.0, contype=0, conaffinity=0)
        act = spec.add_actuator(name="standin_z", target="standin_z", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=BASE_KP, kv=BASE_KV)
        weld = spec.add_equality(name="standin_grasp", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                                 name1="standin", name2="object")
        # relpose left zero → MuJoCo takes the relative pose at qpos0; torquescale 1.
        weld.data = [0.0] * 10 + [1.0, 0.0]
        # Weld time constant 4 ms (≥ 2 × the 1 ms step): stiff against human forces.
        weld.solref = [0.004, 1.0]

    @property
    def _base(self) -> int:
        return self.model.actuator("standin_z").id

    def close_gripper(self) -> None:
        self.data.eq_active[self.model.equality("standin_grasp").id] = 1

    def release(self) -> None:
        """Let go of the object (the robot's release) and start the drop detector."""
        self.data.eq_active[self.model.equality("standin_grasp").id] = 0
        self.drop = DropDetector(self.model, self.obj_id, self.hand)
        self.drop.start(self.data, self.data.time)

    def set_probe(self, dz_m: float) -> None:
        self.data.ctrl[self._base] = dz_m

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            if self.human_on:
                sense = self.hand.sense(self.obj_id, self.data.time, object_geoms=self.obj_geoms)
                self.hand.apply(self.agent.step(self.data.time, sense))
            mujoco.mj_step(self.model, self.data)
            self.labeler.update(self.data)
            if self.drop is not None:
                self.drop.update(self.data, self.data.time)

    def run_until(self, phases: tuple[str, ...], timeout_s: float = 20.0) -> bool:
        t_end = self.data.time + timeout_s
        while self.data.time < t_end:
            if self.agent.phase_name in phases:
                return True
            self.step()
        return False

    def human_force(self) -> np.ndarray:
        """Sum of the hand's contact forces on the object (world, N)."""
        return sum((c.force_n for c in self.hand.contacts(self.obj_geoms)), np.zeros(3))

    def mean_force(self, seconds: float) -> np.ndarray:
        n = max(1, int(round(seconds / self.model.opt.timestep)))
        acc = np.zeros(3)
        for _ in range(n):
            self.step()
            acc += self.human_force()
        return acc / n

    def probe(self, dz_m: float, *, ramp_s: float = 0.2, hold_s: float = 0.3, window_s: float = 0.1) -> np.ndarray:
        """Move the gripper to ``dz_m`` (ramp, hold) and return the mean human force."""
        z0 = float(self.data.ctrl[self._base])
        n = int(round(ramp_s / self.model.opt.timestep))
        for i in range(n):
            self.set_probe(z0 + (dz_m - z0) * (i + 1) / n)
            self.step()
        self.step(int(round((hold_s - window_s) / self.model.opt.timestep)))
        return self.mean_force(window_s)

    def firm(self):
        """The firm-grasp label over the last 20 ms."""
        return self.labeler.label()

    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel)))

    def warnings(self) -> int:
        return int(sum(w.number for w in self.data.warning))
