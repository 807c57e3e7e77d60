"""The robot's sensing settings (DESIGN §3), as an experiment file's `[sensing]` tables
would give them: `[sensing.ft]`, `[sensing.observer]`, `[sensing.camera]`.

Defaults are the values every published run used, so a run without a `[sensing]`
table reproduces the paper protocol's table. Units are in every field's name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Mapping

from handover_sim.config import build_config, check

__all__ = ["CameraConfig", "FTConfig", "ObserverConfig", "SensingConfig", "sensing_from_table"]

Vector3 = tuple[float, float, float]


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_fields(config: Any, *, positive: frozenset[str] = frozenset(), signed: frozenset[str] = frozenset()) -> None:
    """Every number (or 3-vector of numbers) finite; ≥ 0 unless `signed`; > 0 if `positive`."""
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            continue
        values = value if isinstance(value, tuple) else (value,)
        if isinstance(value, tuple):
            check(len(value) == 3, f.name, f"expected 3 values [x, y, z], got {list(value)!r}")
        for v in values:
            check(_finite(v), f.name, f"must be a finite number, got {value!r}")
            if f.name in positive:
                check(v > 0, f.name, f"must be > 0, got {value!r}")
            elif f.name not in signed:
                check(v >= 0, f.name, f"must be ≥ 0, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class FTConfig:
    """The wrist F/T sensor. Vectors are [x, y, z] in the sensor's own frame
    (`ft_site`: z along the flange axis, which in the side grasp points horizontally
    at the person). Noise is redrawn every reading (1 kHz)."""

    #: Force noise σ per sensor axis (N); ATI Gamma resolution 1/160 N, DESIGN start
    #: 0.05 N on x, y covers electrical noise and vibration, 0.1 N on z.
    noise_force_n: Vector3 = (0.05, 0.05, 0.1)
    #: Torque noise σ on each sensor axis (N·m); DESIGN start 0.0025 N·m.
    noise_torque_nm: float = 0.0025

    def __post_init__(self) -> None:
        _check_fields(self)

    @property
    def noisy(self) -> bool:
        return any(self.noise_force_n) or self.noise_torque_nm > 0


@dataclass(frozen=True, kw_only=True)
class ObserverConfig:
    """The momentum observer that turns the F/T reading into the interaction force f."""

    #: Observer gain K (1/s); DESIGN start 50 1/s (time constant 20 ms).
    gain_per_s: float = 50.0

    def __post_init__(self) -> None:
        _check_fields(self, positive=frozenset({"gain_per_s"}))


@dataclass(frozen=True, kw_only=True)
class CameraConfig:
    """The RGB-D estimate of the human palm (RealSense L515)."""

    #: Hand-position noise σ per axis (m); DESIGN start 1 cm.
    noise_m: float = 0.01
    #: Latency (s): a frame reaches the policy this long after capture.
    latency_s: float = 0.05
    #: Frame rate (Hz); the L515 at 30 Hz.
    rate_hz: float = 30.0

    def __post_init__(self) -> None:
        _check_fields(self, positive=frozenset({"rate_hz"}))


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
        _check_fields(self, positive=frozenset({"load_window_s"}))

    def noise_free(self) -> "SensingConfig":
        """The same sensing without F/T or camera noise (for checks)."""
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
