"""Rerun recordings of trials: the public names in one place.

The parts live in their own modules: `viz.recorder` (the `TrialRecorder`, fed with the
trial's frames, and what is recorded at which rate), `viz.diagnostics` (a policy's
diagnostics), `viz.shapes` (the scene's bodies and geoms), `viz.rrd` (chunks, atomic
files, file names), `viz.blueprint` (the viewer layout). (The recording benchmark is
`handover_sim.bench.recording`.)
"""

from __future__ import annotations

from handover_sim.viz.blueprint import blueprint
from handover_sim.viz.diagnostics import DIAGNOSTICS_RATE_HZ
from handover_sim.viz.recorder import POSE_RATE_HZ, POSITION_ENTITIES, SIGNAL_ENTITIES, SIGNAL_RATE_HZ, TrialRecorder
from handover_sim.viz.rrd import APPLICATION_ID, TIMELINE, recording_filename, recording_path

__all__ = [
    "APPLICATION_ID",
    "DIAGNOSTICS_RATE_HZ",
    "POSE_RATE_HZ",
    "POSITION_ENTITIES",
    "SIGNAL_ENTITIES",
    "SIGNAL_RATE_HZ",
    "TIMELINE",
    "TrialRecorder",
    "blueprint",
    "recording_filename",
    "recording_path",
]

