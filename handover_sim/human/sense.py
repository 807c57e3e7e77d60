"""What the human feels and what it commands: the agent's input (``HumanSense``, built by
`handover_sim.human.hand.HumanHand.sense`) and output (``HandCommand``, written by
`HumanHand.apply`). Both are also importable from `handover_sim.human.hand`.

Frames: world axes throughout (see `handover_sim.human.hand_model`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HandCommand", "HumanSense"]


@dataclass(frozen=True, kw_only=True)
class HumanSense:
    """What the human feels at one instant (the agent's only input)."""

    t_s: float
    #: Grasp centre (world, m) and hand rotation matrix (world ← hand).
    grasp_pos_m: np.ndarray
    hand_xmat: np.ndarray
    #: Summed normal force of the object on each part (N).
    palm_n: float
    thumb_n: float
    #: Index + middle (``finger_n``), and each finger pad alone (N).
    finger_n: float
    index_n: float
    middle_n: float
    #: Total contact force of the object on the hand (world, N); −z component = felt load.
    force_on_hand_n: np.ndarray
    #: The object pose (world): only meaningful to the agent while it touches the object.
    object_pos_m: np.ndarray
    object_xmat: np.ndarray
    #: True when any hand geom touches something other than the object (robot, floor).
    touching_other: bool
    #: Pad joint positions, thumb/index/middle (0 open … 0.085 m closed at the centre).
    pad_closure_m: np.ndarray


@dataclass(frozen=True, kw_only=True)
class HandCommand:
    """What the agent sets each step: the impedance target and the pad forces."""

    #: Grasp centre target (world, m).
    target_pos_m: np.ndarray
    #: Wrist target angles yaw, pitch, roll (rad).
    target_rpy_rad: np.ndarray
    #: Closing forces of thumb, index, middle pads (N; negative opens).
    pad_force_n: np.ndarray
    #: Multiplier of the arm's translational damping (co-contraction while holding).
    damping_scale: float = 1.0
