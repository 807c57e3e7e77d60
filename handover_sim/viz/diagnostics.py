"""A policy's diagnostics in a recording.

Any policy: every field of its `PolicyDiagnostics` dataclass that holds a number (bool,
int, float) or a 1-D numeric array is recorded at `DIAGNOSTICS_RATE_HZ` under
``/policy/<field>``, or ``/policy/<plot>`` for fields sharing a plot (field metadata
`handover_sim.policy.interface.series`); a field whose shape changes is recorded as NaN.
So a new policy records its state without knowing the recorder.

Known extras for ActiveSensing (`ActiveSensingDiagnostics`): the contact model's weight
means with their c-confidence intervals (``/model/w_up``, ``/model/w_down``) at the same
rate, and every firmness check, with each target's margin and feasibility
(``/firmness/*``), at the step it ran.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import TYPE_CHECKING, Any

import numpy as np

from handover_sim.policy.active_sensing.firmness import FirmnessResult, chi2_quantile
from handover_sim.policy.active_sensing.policy import ActiveSensingDiagnostics
from handover_sim.policy.interface import PolicyDiagnostics

if TYPE_CHECKING:
    from handover_sim.viz.rrd import Chunks

__all__ = ["DIAGNOSTICS_RATE_HZ", "DiagnosticsTrack", "Rows", "margins_text"]

#: Policy diagnostics: generic fields, the contact-model band (its 200 Hz update rate) (Hz).
DIAGNOSTICS_RATE_HZ = 200.0


class Rows:
    """Rows of a fixed width, preallocated, doubled if a trial outlives the estimate."""

    __slots__ = ("data", "n")

    def __init__(self, rows: int, shape: tuple[int, ...]) -> None:
        self.data = np.empty((max(rows, 1), *shape))
        self.n = 0

    def next_row(self) -> np.ndarray:
        if self.n == len(self.data):
            self.data = np.concatenate([self.data, np.empty_like(self.data)])
        row = self.data[self.n]
        self.n += 1
        return row

    @property
    def rows(self) -> np.ndarray:
        return self.data[: self.n]


def _numeric_size(value: Any) -> int | None:
    """Columns a value takes (1 for a number, n for a 1-D numeric array), None if not recordable."""
    if isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        return 1
    if isinstance(value, np.ndarray) and value.ndim == 1 and value.dtype.kind in "biuf":
        return int(value.size)
    return None


class DiagnosticsTrack:
    """Collects a policy's diagnostics over a trial (see the module docstring)."""

    def __init__(self, rows: int) -> None:
        self._rows_hint = rows
        #: (field, plot, first column, width) of the generic columns, fixed at the first sample.
        self._layout: list[tuple[str, str, int, int]] | None = None
        self._t = Rows(rows, (1,))
        self._values: Rows | None = None
        self._band = Rows(rows, (6,))  # t, m_up, m_down, S00, S11, confidence
        self._firmness: list[tuple[float, FirmnessResult]] = []
        self._last_firmness: FirmnessResult | None = None

    @property
    def last_firmness(self) -> FirmnessResult | None:
        return self._last_firmness

    def _make_layout(self, diag: PolicyDiagnostics) -> None:
        layout, column = [], 0
        for f in fields(diag):
            if not f.metadata.get("record", True):
                continue
            width = _numeric_size(getattr(diag, f.name))
            if width:
                layout.append((f.name, f.metadata.get("plot") or f.name, column, width))
                column += width
        self._layout = layout
        self._values = Rows(self._rows_hint, (column,))

    def sample(self, t: float, diag: PolicyDiagnostics, *, series: bool) -> None:
        """A step's diagnostics; ``series``: also a sample of the time series (the rate's step)."""
        active = isinstance(diag, ActiveSensingDiagnostics)
        if active and diag.firmness is not None and diag.firmness is not self._last_firmness:
            self._last_firmness = diag.firmness
            self._firmness.append((t, diag.firmness))
        if not series:
            return
        if self._layout is None:
            self._make_layout(diag)
        self._t.next_row()[0] = t
        row = self._values.next_row()
        for name, _, column, width in self._layout:
            value = getattr(diag, name)
            if _numeric_size(value) == width:
                row[column:column + width] = value
            else:
                row[column:column + width] = math.nan
        if active:
            mean, cov = diag.model_mean, diag.model_cov
            self._band.next_row()[:] = (t, mean[0], mean[1], cov[0, 0], cov[1, 1], diag.confidence)

    # ------------------------------------------------------------------ writing
    def write(self, out: "Chunks") -> None:
        import rerun as rr

        if self._layout and self._t.n:
            index = out.time(self._t.rows[:, 0])
            values = self._values.rows
            plots: dict[str, list[tuple[str, int, int]]] = {}
            for name, plot, column, width in self._layout:
                plots.setdefault(plot, []).append((name, column, width))
            for plot, members in plots.items():
                names = [_series_name(name, i, width, len(members)) for name, _, width in members for i in range(width)]
                columns = np.concatenate([np.arange(c, c + w) for _, c, w in members])
                out.static(f"/policy/{plot}", rr.SeriesLines(names=names))
                out.columns(f"/policy/{plot}", index, rr.Scalars.columns(scalars=values[:, columns]))
        if self._band.n:
            d = self._band.rows
            index = out.time(d[:, 0])
            confidence = float(d[-1, 5])
            chi2 = chi2_quantile(confidence) if 0 < confidence < 1 else math.nan
            pct = f"{100 * confidence:g} %" if math.isfinite(confidence) else "c"
            for path, mean, var in (("/model/w_up", d[:, 1], d[:, 3]), ("/model/w_down", d[:, 2], d[:, 4])):
                half = np.sqrt(chi2 * np.maximum(var, 0.0))
                out.static(path, rr.SeriesLines(names=[f"lower ({pct})", "mean", f"upper ({pct})"],
                                                widths=[1.0, 2.0, 1.0]))
                out.columns(path, index, rr.Scalars.columns(scalars=np.column_stack([mean - half, mean, mean + half])))
        if self._firmness:
            index = out.time(np.array([t for t, _ in self._firmness]))
            results = [f for _, f in self._firmness]
            names = _target_names(results[0])
            margins = np.array([[t.margin_n for t in f.targets] for f in results])
            feasible = np.array([[float(t.feasible) for t in f.targets] for f in results])
            out.static("/firmness/margin_n", rr.SeriesLines(names=names))
            out.columns("/firmness/margin_n", index, rr.Scalars.columns(scalars=margins))
            out.static("/firmness/feasible", rr.SeriesPoints(names=names, marker_sizes=3.0))
            out.columns("/firmness/feasible", index, rr.Scalars.columns(scalars=feasible))
            out.columns("/firmness/firm", index, rr.Scalars.columns(scalars=np.array([float(f.firm) for f in results])))


def _series_name(name: str, i: int, width: int, members: int) -> str:
    if width == 1:
        return name if members > 1 else name.removesuffix("_n").removesuffix("_m")
    if width == 3:
        return f"{name} {'xyz'[i]}" if members > 1 else "xyz"[i]
    return f"{name}[{i}]"


def _target_names(firmness: FirmnessResult) -> list[str]:
    """Series names of the firmness targets, in the check's order {share of L, +f, −f}."""
    return [f"{'load share ' if i == 0 else ''}{t.target_n:+.2f} N" for i, t in enumerate(firmness.targets)]


def margins_text(firmness: FirmnessResult) -> str:
    return ", ".join(f"{t.target_n:+.2f} N: {t.margin_n:+.3f}" for t in firmness.targets)
