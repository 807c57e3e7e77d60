"""Robot self-checks (issue: foundation). Each check returns its figures and a pass
flag; `handover-sim robot --check` prints them and the tests assert on them.

The references are independent of the MJCF: the modified-DH table of the FR3, m·g of
the weighed subtree, the applied test force, and the paper's planning model
v̇ = D(u − v) + Λ⁻¹f integrated on its own with the active-sensing planner's step, so
the check also shows the planner predicts the simulated robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.robot.closed_loop import LoopGains, closed_loop_step
from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.model import ARM_JOINTS, GRAVITY, load_model
from handover_sim.robot.scene import add_test_payload, compile_spec, scene_spec
from handover_sim.sensing.config import SensingConfig
from handover_sim.robot.start_pose import StartPoseRange, solve_posture

#: FR3 modified-DH parameters (a, d, α) per joint, reference table; flange d = 0.107.
FR3_DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
)
FLANGE_D = 0.107
#: Flange → TCP: F/T sensor (33 mm), hand rotated −45° about z, TCP 0.1034 m out.
FT_HEIGHT = 0.033
TCP_OFFSET = 0.1034
HAND_YAW = -math.pi / 4


@dataclass
class CheckResult:
    name: str
    passed: bool
    figures: dict[str, float] = field(default_factory=dict)
    detail: str = ""

    def format(self) -> str:
        status = "PASS" if self.passed else "FAIL"
        figures = ", ".join(f"{k} = {v:.4g}" for k, v in self.figures.items())
        return f"[{status}] {self.name}: {figures}" + (f" ({self.detail})" if self.detail else "")


def _mdh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Craig's modified DH: RotX(α) · TransX(a) · RotZ(θ) · TransZ(d)."""
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -d * sa],
        [st * sa, ct * sa, ca, d * ca],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_forward_kinematics(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flange and TCP poses (4×4, base frame) from the DH table."""
    pose = np.eye(4)
    for (a, d, alpha), theta in zip(FR3_DH, q):
        pose = pose @ _mdh(a, d, alpha, theta)
    flange = pose @ _mdh(0.0, FLANGE_D, 0.0, 0.0)
    tcp = flange @ _mdh(0.0, FT_HEIGHT, 0.0, HAND_YAW) @ _mdh(0.0, TCP_OFFSET, 0.0, 0.0)
    return flange, tcp


def check_forward_kinematics(samples: int = 20, seed: int = 0) -> CheckResult:
    """MJCF `tcp`/`flange` sites vs the DH table at random configurations."""
    model = load_model(paths.robot_mjcf())
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    worst_pos = worst_rot = 0.0
    for _ in range(samples):
        q = rng.uniform(lo, hi)
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        flange, tcp = dh_forward_kinematics(q)
        for site, ref in (("flange", flange), ("tcp", tcp)):
            worst_pos = max(worst_pos, float(np.linalg.norm(data.site(site).xpos - ref[:3, 3])))
        worst_rot = max(worst_rot, float(np.abs(data.site("tcp").xmat.reshape(3, 3) - tcp[:3, :3]).max()))
    return CheckResult(
        "forward kinematics vs DH table",
        worst_pos < 5e-4 and worst_rot < 1e-6,
        {"configurations": samples, "max_position_error_mm": worst_pos * 1e3, "max_rotation_error": worst_rot},
    )


def payload_rig(
    mass_kg: float, *, sensing: SensingConfig | None = None, controller: ControllerConfig | None = None,
    seed: int = 0,
) -> RobotRig:
    """The robot at its nominal start pose holding a test box of `mass_kg`, with the
    load measured and the observer running."""
    spec = scene_spec()
    add_test_payload(spec, mass_kg=mass_kg)
    model = compile_spec(spec)
    data = mujoco.MjData(model)
    rig = RobotRig(model, data, sensing=sensing, controller=controller, rng=np.random.default_rng(seed))
    rig.set_posture(solve_posture(np.asarray(StartPoseRange().center_m)))
    rig.grasp("object", tcp_in_object_m=np.zeros(3), width_m=0.03)
    rig.hold_and_measure_load()
    return rig


def _warnings(data: mujoco.MjData) -> int:
    return int(sum(w.number for w in data.warning))


def check_load_and_drift(mass_kg: float = 0.5, hold_s: float = 5.0) -> CheckResult:
    """At rest holding a known mass the F/T sensor weighs the subtree (plate + hand +
    fingers + payload) and the gravity-compensated arm holds still."""
    rig = payload_rig(mass_kg, sensing=SensingConfig().noise_free())
    model, data = rig.model, rig.data
    expected = (rig.index.gripper_mass_kg + mass_kg) * GRAVITY
    weighed = float(np.linalg.norm(rig.ft_force_world))
    load_error = abs(rig.load_n / (mass_kg * GRAVITY) - 1.0)
    start = rig.state.position.copy()
    drift = 0.0
    for _ in range(round(hold_s / rig.dt)):
        rig.step()
        drift = max(drift, float(np.linalg.norm(rig.state.position - start)))
    ft_error = abs(weighed / expected - 1.0)
    return CheckResult(
        "F/T at rest and gravity-compensated hold",
        ft_error < 0.005 and drift < 1e-3 and _warnings(data) == 0,
        {"ft_error_pct": ft_error * 100, "load_error_pct": load_error * 100,
         "drift_mm_over_5s": drift * 1e3, "warnings": _warnings(data)},
        detail=f"payload {mass_kg} kg, subtree weight {expected:.3f} N, model nv {model.nv}",
    )


def _apply_test_force(rig: RobotRig, force: np.ndarray) -> None:
    """A test force at the payload's centre (checks only; humans act by contact)."""
    body = rig.model.body("object").id
    rig.data.xfrc_applied[body, :3] = force


def _force_trace(rig: RobotRig, seconds: float) -> np.ndarray:
    """The observer's force at every step for `seconds` (steps × 3)."""
    trace = np.empty((round(seconds / rig.dt), 3))
    for i in range(len(trace)):
        rig.step()
        trace[i] = rig.interaction_force
    return trace


def check_observer(force_n: float = 2.0) -> list[CheckResult]:
    """The observer converges to a known applied force with time constant 1/K
    (noise free) and stays within the predicted noise band with noise on."""
    results = []
    directions = {"up": (0, 0, 1), "down": (0, 0, -1), "lateral": (0, 1, 0)}
    for label, direction in directions.items():
        applied = force_n * np.asarray(direction, dtype=float)
        rig = payload_rig(0.5, sensing=SensingConfig().noise_free())
        gain = rig.sensing.observer.gain_per_s
        _apply_test_force(rig, applied)
        trace = _force_trace(rig, 0.5)
        along = trace @ applied / force_n
        final_error = float(np.linalg.norm(trace[-50:].mean(axis=0) - applied) / force_n)
        # Time to 63 % of the step: the observer's time constant 1/K, plus the
        # compliant arm's own response to the force (it starts moving, too).
        reached = int(np.argmax(along >= (1 - math.exp(-1)) * force_n))
        tau = (reached + 1) * rig.dt
        results.append(CheckResult(
            f"observer converges to {force_n:g} N {label}",
            final_error < 0.05 and abs(tau * gain - 1.0) < 0.25,
            {"final_error_pct": final_error * 100, "time_constant_ms": tau * 1e3, "expected_ms": 1e3 / gain},
        ))
    # Noise on: the F/T noise does not act on the physics (the controller does not use
    # the sensor), so the noisy run follows the noise-free one exactly and their
    # difference is the observer's output noise: the F/T noise low-passed by the
    # observer, variance σ² a/(2 − a) per axis with a = K dt.
    applied = np.array([0.0, 0.0, force_n])
    traces = []
    for sensing in (SensingConfig().noise_free(), SensingConfig()):
        rig = payload_rig(0.5, sensing=sensing, seed=1)
        _apply_test_force(rig, applied)
        traces.append(_force_trace(rig, 2.0))
    cfg = rig.sensing
    a = cfg.observer.gain_per_s * rig.dt
    sigma_site = np.array(cfg.ft.noise_force_n)
    rotation = rig.data.site_xmat[rig.index.ft_site].reshape(3, 3)
    sigma_world = np.sqrt((rotation**2) @ sigma_site**2) * math.sqrt(a / (2 - a))
    error = (traces[1] - traces[0])[200:]
    rms_ratio = np.sqrt((error**2).mean(axis=0)) / sigma_world
    peak = float((np.abs(error) / sigma_world).max())
    results.append(CheckResult(
        "observer within the noise band (noise on)",
        bool(np.all(np.abs(rms_ratio - 1.0) < 0.2)) and peak < 5.0,
        {"rms_over_predicted_sigma_max": float(rms_ratio.max()), "rms_over_predicted_sigma_min": float(rms_ratio.min()),
         "peak_over_sigma": peak, "predicted_sigma_z_n": float(sigma_world[2])},
    ))
    return results


def integrate_planning_model(
    config: ControllerConfig, *, q0: np.ndarray, v0: np.ndarray, r0: np.ndarray, target: np.ndarray,
    force_n: np.ndarray, mass: np.ndarray, steps: int, dt: float,
) -> np.ndarray:
    """Paper eqs. (reference-dynamics), (velocity-dynamics), (robot-dynamics) with a
    known constant force, integrated on their own with the planner's discrete step
    (`closed_loop_step`); returns the velocity trace (steps × 3)."""
    gains = LoopGains.from_controller(config, dt_s=dt)
    inv_mass = np.linalg.inv(mass)
    r, q, v = r0.copy(), q0.copy(), v0.copy()
    trace = np.empty((steps, 3))
    for i in range(steps):
        r, q, v, _ = closed_loop_step(r, q, v, target, lambda u: force_n, inv_mass, gains)
        trace[i] = v
    return trace


def check_planning_model(horizon_s: float = 0.25, controller: ControllerConfig | None = None) -> list[CheckResult]:
    """Closed loop vs the paper's planning model for a 2 cm step in r_d, without and
    with a constant external force on the held object, for `controller` (default: the
    start values of docs/robot.md §2)."""
    controller = controller or ControllerConfig()
    gains = f"k {controller.position_gain_per_s:g}, D {controller.velocity_damping_per_s:g}"
    results = []
    for label, force in (("no force", np.zeros(3)), ("2 N down", np.array([0.0, 0.0, -2.0])),
                         ("2 N lateral", np.array([0.0, 2.0, 0.0]))):
        for step_label, step in (("up", np.array([0, 0, 0.02])), ("down", np.array([0, 0, -0.02]))):
            rig = payload_rig(0.5, sensing=SensingConfig().noise_free(), controller=controller)
            config = rig.controller.config
            rig.begin_step()
            state = rig.state
            q0, v0 = state.position.copy(), state.velocity.copy()
            r0 = rig.controller.reference.copy()
            mass = state.lambda_t.copy()
            target = r0 + step
            # Step the reference and switch the force on at the same instant.
            rig.controller.set_target(target)
            _apply_test_force(rig, force)
            rig.end_step()
            steps = round(horizon_s / rig.dt)
            sim = np.empty((steps, 3))
            sim[0] = rig.state.velocity
            for i in range(1, steps):
                rig.step()
                sim[i] = rig.state.velocity
            model = integrate_planning_model(
                config, q0=q0, v0=v0, r0=r0, target=target, force_n=force, mass=mass,
                steps=steps, dt=rig.dt,
            )
            rms = float(np.sqrt(((sim - model) ** 2).sum(axis=1).mean()))
            scale = float(np.sqrt((model**2).sum(axis=1).mean()))
            results.append(CheckResult(
                f"closed loop vs planning model ({gains}), step {step_label}, {label}",
                rms / scale < 0.10,
                {"rms_error_pct": 100 * rms / scale, "peak_speed_mps": float(np.abs(sim[:, 2]).max())},
            ))
    return results


def scene_files() -> list[Path]:
    """Every standalone MuJoCo scene in assets/."""
    return sorted(p for p in paths.ASSETS.glob("*.xml"))


def check_scenes(seconds: float = 1.0) -> list[CheckResult]:
    """Every MJCF in assets/ compiles and steps `seconds` with no MuJoCo warning."""
    results = []
    for path in scene_files():
        model = load_model(path)
        data = mujoco.MjData(model)
        if model.nkey:
            mujoco.mj_resetDataKeyframe(model, data, 0)
        for _ in range(round(seconds / model.opt.timestep)):
            mujoco.mj_step(model, data)
        finite = bool(np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all())
        results.append(CheckResult(
            f"scene {path.name} compiles and steps {seconds:g} s",
            finite and _warnings(data) == 0,
            {"warnings": _warnings(data), "nbody": model.nbody},
        ))
    return results


def run_all() -> list[CheckResult]:
    results = [check_forward_kinematics(), check_load_and_drift()]
    results += check_observer()
    results += check_planning_model()
    results += check_planning_model(controller=pilot_tuned())
    results += check_scenes()
    return results


__all__ = ["ARM_JOINTS", "CheckResult", "check_forward_kinematics", "check_load_and_drift",
           "check_observer", "check_planning_model", "check_scenes", "dh_forward_kinematics",
           "integrate_planning_model", "payload_rig", "run_all"]
