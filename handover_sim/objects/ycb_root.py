"""Where the user's YCB object set is: ``--ycb-root DIR`` or ``$HANDOVER_SIM_YCB_ROOT``.

Kept apart from ``ycb.py`` (scans, trimesh, scipy) so that the commands can offer the
option without loading the mesh libraries. ``use_ycb_root`` exports the option into the
environment, so worker processes of a protocol see the same root.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from handover_sim.errors import ConfigError

#: Environment variable naming the YCB root (``--ycb-root`` sets it for worker processes).
YCB_ROOT_ENV = "HANDOVER_SIM_YCB_ROOT"


def add_ycb_root_option(parser: argparse.ArgumentParser) -> None:
    """The ``--ycb-root DIR`` option of the trial, protocol and objects commands."""
    parser.add_argument(
        "--ycb-root", metavar="DIR", default=None,
        help="folder holding the YCB object set (<id>_<name>/google_16k/textured.obj or "
             "<id>_<name>/poisson/textured.obj): catalogue objects with source YCB use the real scans, keeping "
             f"the catalogue's mass, grasp band and receiver's region (default: ${YCB_ROOT_ENV}; unset: the "
             "catalogue's own shapes). Nothing is downloaded.",
    )  # fmt: skip


def use_ycb_root(value: str | None) -> Path | None:
    """Apply ``--ycb-root``: checked, then exported in ``YCB_ROOT_ENV`` so that this
    process and its worker processes use it. Returns the root in force (None: no scans)."""
    if value is not None:
        root = Path(value).expanduser().resolve()
        if not root.is_dir():
            raise ConfigError("no such folder", file=root, field="--ycb-root")
        os.environ[YCB_ROOT_ENV] = str(root)
    return current_root()


def current_root() -> Path | None:
    """The YCB root from ``YCB_ROOT_ENV``, or None when it is unset or empty."""
    value = os.environ.get(YCB_ROOT_ENV, "")
    if not value:
        return None
    root = Path(value).expanduser().resolve()
    if not root.is_dir():
        raise ConfigError(f"no such folder (set by ${YCB_ROOT_ENV})", file=root, field=YCB_ROOT_ENV)
    return root
