"""The robot's sensing settings (docs/robot.md §4), as an experiment file's `[sensing]` tables
would give them: `[sensing.ft]`, `[sensing.observer]`, `[sensing.camera]`.

Defaults are the values every published run used, so a run without a `[sensing]`
table reproduces the paper protocol's table. Units are in every field's name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, ClassVar, Mapping

from handover_sim.config import build_config, check

__all__ = ["CameraConfig", "FTConfig", "ObserverConfig", "SensingConfig", "sensing_from_table"]

Vector3 = tuple[float, float, float]


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_fields(config: Any, ranges: Mapping[str, tuple[float, float, str]]) -> None:
    """Every number (or 3-vector of numbers) finite and within its plausible range
    `ranges[name]` = (low, high, unit), each vector component alike."""
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            continue
        if isinstance(f.default, tuple) and isinstance(value, (list, tuple)):
            value = tuple(value)  # a 3-vector given as a list (or an array's tolist)
            object.__setattr__(config, f.name, value)
        values = value if isinstance(value, tuple) else (value,)
        if isinstance(value, tuple):
            check(len(value) == 3, f.name, f"expected 3 values [x, y, z], got {list(value)!r}")
        low, high, unit = ranges[f.name]
        for v in values:
            check(_finite(v), f.name, f"must be a finite number, got {value!r}")
            check(low <= v <= high, f.name, f"must be in [{low:g}, {high:g}] {unit}"
                  + (" on each axis" if isinstance(value, tuple) else "") + f", got {value!r}")


@dataclass(frozen=True, kw_only=True)
class FTConfig:
    """The wrist F/T sensor. Vectors are [x, y, z] in the sensor's own frame
    (`ft_site`: z along the flange axis, which in the side grasp is horizontal, world
    x at the start pose). Noise is redrawn every reading (1 kHz)."""

    #: Force noise σ per sensor axis (N); ATI Gamma resolution 1/160 N, start value
    #: 0.05 N on x, y covers electrical noise and vibration, 0.1 N on z.
    noise_force_n: Vector3 = (0.05, 0.05, 0.1)
    #: Torque noise σ on each sensor axis (N·m); start value 0.0025 N·m.
    noise_torque_nm: float = 0.0025
    #: Constant force offset per sensor axis (N). Default none: the paper's sensor is
    #: taken as calibrated.
    bias_n: Vector3 = (0.0, 0.0, 0.0)
    #: Force drift per sensor axis (N/s): the offset grows as drift·t, t from the
    #: trial's start (t = 0: the grasp has settled and L is measured, so L does not
    #: see it; a sensor used without a trial drifts from its first reading). Default none.
    drift_n_per_s: Vector3 = (0.0, 0.0, 0.0)
    #: Dropouts (lost packets) start as a Poisson process at this rate (1/s); during
    #: one the reading freezes at its last value. 0: none (default).
    dropout_rate_hz: float = 0.0
    #: How long one dropout lasts (s); needed (> 0) when `dropout_rate_hz` > 0.
    dropout_s: float = 0.0
    #: The reading arrives this late (s), rounded to whole physics steps. Default 0:
    #: the paper's 1 kHz sensor read at the control rate.
    latency_s: float = 0.0
    #: Each force axis clips at ± this (N); 0: no saturation (default; an ATI Gamma's
    #: range, 32–130 N, is far above a handover's forces).
    saturation_n: float = 0.0

    #: Plausible ranges (low, high, unit): an ATI Gamma reads ±32–130 N with 1/160 N
    #: resolution; a 1 kHz sensor's packets arrive within milliseconds.
    RANGES: ClassVar[dict[str, tuple[float, float, str]]] = {
        "noise_force_n": (0.0, 5.0, "N"), "noise_torque_nm": (0.0, 0.5, "N·m"), "bias_n": (-50.0, 50.0, "N"),
        "drift_n_per_s": (-5.0, 5.0, "N/s"), "dropout_rate_hz": (0.0, 100.0, "1/s"), "dropout_s": (0.0, 10.0, "s"),
        "latency_s": (0.0, 1.0, "s"), "saturation_n": (0.0, 2000.0, "N")}
    #: The smallest saturation (N) other than 0 (off): the sensor carries the hand.
    MIN_SATURATION_N: ClassVar[float] = 5.0

    def __post_init__(self) -> None:
        _check_fields(self, self.RANGES)
        check(self.saturation_n == 0 or self.saturation_n >= self.MIN_SATURATION_N, "saturation_n",
              f"must be 0 (no saturation) or in [{self.MIN_SATURATION_N:g}, 2000] N (the sensor carries the hand; "
              f"an ATI Gamma saturates at 32–130 N), got {self.saturation_n!r}")
        check(self.dropout_rate_hz == 0 or self.dropout_s > 0, "dropout_s",
              f"must be > 0 s when dropout_rate_hz > 0 (got dropout_s = {self.dropout_s!r}, "
              f"dropout_rate_hz = {self.dropout_rate_hz!r})")


@dataclass(frozen=True, kw_only=True)
class ObserverConfig:
    """The momentum observer that turns the F/T reading into the interaction force f."""

    #: Observer gain K (1/s); start value 50 1/s (time constant 20 ms).
    gain_per_s: float = 50.0

    RANGES: ClassVar[dict[str, tuple[float, float, str]]] = {"gain_per_s": (1.0, 1000.0, "1/s")}

    def __post_init__(self) -> None:
        _check_fields(self, self.RANGES)


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """The RGB-D estimate of the human palm (RealSense L515)."""

    #: Hand-position noise σ per axis (m); start value 1 cm.
    noise_m: float = 0.01
    #: Latency (s): a frame reaches the policy this long after capture.
    latency_s: float = 0.05
    #: Frame rate (Hz); the L515 at 30 Hz.
    rate_hz: float = 30.0
    #: Each frame is lost with this probability (the estimate keeps the last frame
    #: that arrived); 0: none (default), 1: only the view before the trial.
    dropout_prob: float = 0.0

    RANGES: ClassVar[dict[str, tuple[float, float, str]]] = {
        "noise_m": (0.0, 0.5, "m"), "latency_s": (0.0, 2.0, "s"), "rate_hz": (0.5, 1000.0, "Hz"),
        "dropout_prob": (0.0, 1.0, "(a probability)")}

    def __post_init__(self) -> None:
        _check_fields(self, self.RANGES)


@dataclass(frozen=True, kw_only=True)
class SensingConfig:
    """Noise, faults, rates and gains of the robot's sensing (`[sensing]`)."""

    ft: FTConfig = field(default_factory=FTConfig)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    #: How long the robot holds still to measure the load L at the trial start (s);
    #: 200 samples at 1 kHz bring the mean's noise to 0.1 N / √200 ≈ 7 mN.
    load_window_s: float = 0.2

    def __post_init__(self) -> None:
        for name, cls in (("ft", FTConfig), ("observer", ObserverConfig), ("camera", CameraConfig)):
            check(isinstance(getattr(self, name), cls), name, f"expected a {cls.__name__}, got {getattr(self, name)!r}")
        _check_fields(self, {"load_window_s": (0.001, 5.0, "s")})

    def noise_free(self) -> "SensingConfig":
        """The same sensing without F/T or camera noise (for checks); faults (bias,
        drift, dropouts, latency, saturation) stay as set."""
        return replace(
            self,
            ft=replace(self.ft, noise_force_n=(0.0, 0.0, 0.0), noise_torque_nm=0.0),
            camera=replace(self.camera, noise_m=0.0),
        )


def sensing_from_table(table: Mapping[str, Any], *, file: str | Path | None = None,
                       entry: str | None = None) -> SensingConfig:
    """`SensingConfig` from an experiment file's `[sensing]` table (with its `ft`,
    `observer`, `camera` sub-tables); errors name the file and the dotted field, e.g.
    ``sensing.ft.noise_force_n``."""
    return build_config(SensingConfig, table, file=file, entry=entry, prefix="sensing")
