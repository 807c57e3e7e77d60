"""Labelled datasets: per-step records of what the robot sees with the ground truth,
recorded with data-collection policies (`handover-sim dataset`, docs/dataset.md)."""

from handover_sim.dataset.collect import collect, dataset_plan
from handover_sim.dataset.collectors import COLLECTORS
from handover_sim.dataset.folder import DatasetFolder, fingerprint, load_steps, load_trials
from handover_sim.dataset.recorder import STEP_COLUMNS, StepRecorder

__all__ = ["COLLECTORS", "DatasetFolder", "STEP_COLUMNS", "StepRecorder", "collect", "dataset_plan", "fingerprint",
           "load_steps", "load_trials"]
