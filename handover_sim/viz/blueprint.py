"""The viewer layout for trial recordings (supplied by ``handover-sim view``)."""

from __future__ import annotations

from typing import Any

__all__ = ["blueprint"]


def blueprint() -> Any:
    """The viewer layout for trial recordings: scene and events, the time series, the text.

    Kept out of the `.rrd` files (a rerun blueprint is logged through an SDK stream, whose
    threads live until the process ends); `handover-sim view` hands it to the viewer.
    """
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(name="scene", origin="/world"),
                         rrb.TextLogView(name="events", origin="/events"), row_shares=[3, 1]),
            rrb.Vertical(
                rrb.TimeSeriesView(name="F/T and observer force (N, N·m)", origin="/forces"),
                rrb.TimeSeriesView(name="contact-model weights, c-interval (N·s/m)", origin="/model"),
                rrb.TimeSeriesView(name="firmness margins (N)", origin="/firmness/margin_n"),
                rrb.TimeSeriesView(name="u (m/s)", origin="/command/u"),
                rrb.TimeSeriesView(name="policy diagnostics / ground truth", contents=["/policy/**", "/truth/**"]),
            ),
            rrb.Vertical(rrb.TextDocumentView(name="outcome", origin="/trial/outcome"),
                         rrb.TextDocumentView(name="spec", origin="/trial/spec")),
            column_shares=[3, 3, 1],
        ),
        collapse_panels=False,
    )
