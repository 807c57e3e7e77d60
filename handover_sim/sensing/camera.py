"""The camera's estimate of the human hand position."""

from __future__ import annotations

from collections import deque

import numpy as np

from handover_sim.sensing.config import CameraConfig

__all__ = ["HandCamera"]


class HandCamera:
    """RGB-D estimate p of the human palm: true position + Gaussian noise, captured at
    `rate_hz` and delivered `latency_s` later; a frame is lost with `dropout_prob`
    (the estimate keeps the last frame that arrived).

    Noise is drawn for every frame, lost or not, and losses come from a child of the
    camera's generator, so a dropout setting does not shift the noise of the frames
    that arrive."""

    def __init__(self, config: CameraConfig, rng: np.random.Generator) -> None:
        self.period = 1.0 / config.rate_hz
        self.latency = config.latency_s
        self.noise = config.noise_m
        self.rng = rng
        self.dropout_prob = config.dropout_prob
        self._dropout_rng = rng.spawn(1)[0] if self.dropout_prob > 0 else None
        #: Frames lost so far.
        self.lost_frames = 0
        self._pending: deque[tuple[float, np.ndarray]] = deque()
        self._next_capture = 0.0
        #: The time of the next capture or delivery: `update` changes nothing (and
        #: returns ``estimate``) while ``time_s + 1e-9`` is below it.
        self.next_event_s = 0.0
        self.estimate: np.ndarray | None = None

    def reset(self, time_s: float, true_position: np.ndarray) -> None:
        """Start with one delivered frame (the view before the trial starts)."""
        self._pending.clear()
        self._next_capture = self.next_event_s = time_s + self.period
        self.estimate = self._measure(true_position)

    def _measure(self, true_position: np.ndarray) -> np.ndarray:
        """One frame: a new array, read-only (observations share it until the next frame)."""
        noise = self.rng.normal(0.0, self.noise, 3) if self.noise > 0 else np.zeros(3)
        frame = np.asarray(true_position, dtype=float) + noise
        frame.flags.writeable = False
        return frame

    def update(self, time_s: float, true_position: np.ndarray) -> np.ndarray:
        """Capture when a frame is due, deliver frames whose latency has passed."""
        if time_s + 1e-9 >= self._next_capture:
            frame = self._measure(true_position)
            if self._dropout_rng is not None and self._dropout_rng.random() < self.dropout_prob:
                self.lost_frames += 1
            else:
                self._pending.append((self._next_capture + self.latency, frame))
            self._next_capture += self.period
        pending = self._pending
        while pending and pending[0][0] <= time_s + 1e-9:
            self.estimate = pending.popleft()[1]
        self.next_event_s = min(self._next_capture, pending[0][0]) if pending else self._next_capture
        return self.estimate
