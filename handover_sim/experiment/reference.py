"""Reference results: trial tables recorded in the locked environment, and the check that
a run (or a fresh install) reproduces them cell for cell.

MuJoCo's results move between minor versions (contact-solver details shift event times
by milliseconds, and a trial on a knife edge changes outcome), so a table is only
reproducible in one environment. ``requirements/lock.txt`` pins that environment; the
tables in ``experiments/reference/<experiment>.csv`` were produced in it, with
``experiments/reference/environment.toml`` saying how (versions, CPU, BLAS kernel).

- `lock_differences` lists the installed packages that differ from the lock;
- `compare_to_reference` compares a trial table with a recorded reference over
  `REFERENCE_COLUMNS` (outcomes and the key numbers; timing, versions, settings and
  fingerprints excluded);
- `record_reference` writes a reference (after a deliberate lock refresh).
"""

from __future__ import annotations

import platform
import re
import tomllib
from importlib import metadata
from pathlib import Path

import pandas as pd

from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.experiment.compare import Comparison, compare_tables, only_methods
from handover_sim.experiment.toml_text import dumps

__all__ = ["REFERENCE_COLUMNS", "compare_to_reference", "environment", "load_reference", "lock_differences",
           "lock_file", "record_reference", "reference_differences", "reference_file"]

#: What a reference keeps of a trial row: its identity, outcome and labels, event
#: times and forces (floats written exactly, `repr` round trip).
REFERENCE_COLUMNS = (
    "trial_id", "participant", "object", "method", "seed", "outcome", "reason", "released", "firm", "dropped",
    "intervention", "first_contact_time_s", "release_time_s", "gripper_open_time_s", "handover_time_s",
    "end_time_s", "load_n", "peak_force_n", "peak_force_up_n", "peak_force_down_n", "peak_lateral_force_n",
    "squeeze_at_release_n", "capacity_at_release_n", "behaviours", "behaviour_events", "weight_class",
)

#: Where references live (content, beside the experiments they come from).
REFERENCE_DIR = paths.EXPERIMENTS / "reference"

#: Packages whose versions `environment` records (the ones results depend on).
RESULT_PACKAGES = ("mujoco", "numpy", "numba", "llvmlite", "scipy", "cvxpy", "clarabel", "trimesh", "dm-control")


def lock_file() -> Path:
    return paths.ROOT / "requirements" / "lock.txt"


def reference_file(name: str) -> Path:
    """The reference table of experiment ``name`` (or ``name`` itself if it is a .csv path)."""
    if name.endswith(".csv"):
        return Path(name)
    return REFERENCE_DIR / f"{name}.csv"


def _locked_versions(lock: Path) -> dict[str, str]:
    """name → version of the lock's entries that apply to this interpreter."""
    from packaging.markers import Marker
    from packaging.utils import canonicalize_name

    versions: dict[str, str] = {}
    for line in lock.read_text().splitlines():
        match = re.match(r"^([A-Za-z0-9_.\-]+)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$", line)
        if not match:
            continue
        name, version, marker = match.groups()
        if marker and not Marker(marker).evaluate():
            continue
        versions[canonicalize_name(name)] = version
    return versions


def lock_differences(lock: Path | None = None) -> list[str]:
    """The locked packages installed at another version (or missing), as
    ``"name: installed X, lock Y"``; empty when the environment is the locked one. A
    missing lock file (an installed, not checked-out, package) is one difference."""
    lock = lock_file() if lock is None else lock
    if not lock.is_file():
        return [f"no lock file at {lock}"]
    from packaging.utils import canonicalize_name

    installed = {canonicalize_name(d.metadata["Name"]): d.version for d in metadata.distributions()}
    return [f"{name}: installed {installed.get(name, 'not installed')}, lock {version}"
            for name, version in sorted(_locked_versions(lock).items()) if installed.get(name) != version]


def environment() -> dict[str, str]:
    """What results may depend on, as text: Python, result packages, CPU, BLAS kernel,
    numba's compile target."""
    info = {"python": platform.python_version(), "machine": platform.machine()}
    for name in RESULT_PACKAGES:
        try:
            info[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            info[name] = "not installed"
    try:
        import numpy  # noqa: F401  (both BLAS libraries loaded, so the list does not depend on
        import scipy.linalg  # noqa: F401  what the caller happened to import before)
        from threadpoolctl import threadpool_info

        # numpy's and scipy's own OpenBLAS builds (each wheel ships one), by library.
        blas = sorted(f"{'numpy' if 'numpy' in i.get('filepath', '') else 'scipy'}: {i.get('internal_api')} "
                      f"{i.get('version')} {i.get('architecture')}"
                      for i in threadpool_info() if i.get("user_api") == "blas")
        info["blas"] = "; ".join(blas) or "unknown"
    except ImportError:
        info["blas"] = "unknown (threadpoolctl not installed)"
    try:
        import llvmlite.binding as llvm

        info["numba_target_cpu"] = llvm.get_host_cpu_name()
    except ImportError:
        pass
    return info


#: Items of the recorded environment that are shown but do not decide whether a reference
#: must hold: numba's target CPU (the smoke table is identical compiled for znver5,
#: znver4 and generic x86-64, checked on this project's machine type).
INFORMATIONAL = frozenset({"numba_target_cpu"})


def reference_differences(name: str) -> list[str]:
    """Why this environment cannot be expected to reproduce reference ``name`` cell for
    cell: packages that differ from the lock, and every recorded item of the reference's
    environment (Python, result packages, the BLAS kernel, numba's target CPU) that
    differs here. Empty: the reference must hold exactly.

    The BLAS kernel matters: the same commit and lock give different event times under
    the Haswell and the SkylakeX kernels (README, "What moves the table"), so a reference
    holds only on the kernel it was made with; the package asks for one kernel on every
    x86-64 machine with AVX2 (`handover_sim.blas`). numba's target CPU is recorded but not
    compared (`INFORMATIONAL`): znver5, znver4 and generic give the same tables."""
    differences = lock_differences()
    env_path = REFERENCE_DIR / "environment.toml"
    recorded = tomllib.loads(env_path.read_text()).get(name, {}) if env_path.is_file() else {}
    if not recorded:
        return differences + [f"no recorded environment for reference {name!r} in {env_path}"]
    here = environment()
    return differences + [f"{key}: here {here.get(key, 'unknown')}, reference {value}"
                          for key, value in recorded.items() if key not in INFORMATIONAL and here.get(key) != value]


def load_reference(name: str) -> pd.DataFrame:
    path = reference_file(name)
    if not path.is_file():
        known = sorted(p.stem for p in REFERENCE_DIR.glob("*.csv"))
        raise ConfigError(f"no reference table {path} (recorded references: {', '.join(known) or 'none'})")
    # pandas parses floats exactly (the repr round trip; a 1-ulp change is caught, test).
    table = pd.read_csv(path, keep_default_na=False, na_values=[""], dtype={"reason": str, "behaviours": str})
    table["reason"] = table["reason"].fillna("")
    return table


def _reference_view(table: pd.DataFrame) -> pd.DataFrame:
    """The reference columns of a trial table, typed as a CSV round trip gives them."""
    missing = [c for c in REFERENCE_COLUMNS if c not in table]
    if missing:
        raise ConfigError(f"the trial table has no column(s) {', '.join(missing)}")
    view = table.loc[:, list(REFERENCE_COLUMNS)].sort_values("trial_id").reset_index(drop=True)
    # Optional booleans (None before a release) as the CSV reads them back: NaN / bool.
    for column in ("firm", "dropped"):
        view[column] = view[column].map(lambda v: float("nan") if v is None else bool(v)).astype(object)
    return view


def compare_to_reference(table: pd.DataFrame, name: str, *, methods: list[str] | None = None) -> Comparison:
    """``table`` against the recorded reference ``name``, over `REFERENCE_COLUMNS`
    (with ``methods``, only those methods' trials of both)."""
    reference, table = only_methods([load_reference(name), table], methods)
    reference = reference.reset_index(drop=True)
    view = _reference_view(table)
    for column in ("firm", "dropped"):
        reference[column] = reference[column].map(
            lambda v: float("nan") if pd.isna(v) else str(v).lower() == "true").astype(object)
    return compare_tables(reference, view)


def record_reference(table: pd.DataFrame, name: str) -> Path:
    """Write ``table``'s reference columns as ``experiments/reference/<name>.csv`` and
    this environment into ``environment.toml`` (section ``name``)."""
    REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
    path = reference_file(name)
    _reference_view(table).to_csv(path, index=False)
    env_path = REFERENCE_DIR / "environment.toml"
    recorded = tomllib.loads(env_path.read_text()) if env_path.is_file() else {}
    recorded[name] = environment()
    header = "# The environment each reference table was recorded in (`handover-sim reference record`).\n"
    env_path.write_text(header + dumps(dict(sorted(recorded.items()))))
    return path
