"""``handover-sim view``: open a run's trial recordings in the rerun viewer."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from handover_sim.errors import ConfigError
from handover_sim.viz.web_viewer import DEFAULT_WEB_PORT

#: Environment variables that tell a display is available (X11, Wayland).
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "view",
        help="open recorded trials of a run folder in the rerun viewer",
        description="Open the rerun recordings (.rrd) of RUN_DIR/recordings in the rerun viewer (spawned as "
                    "its own process). Without a display (no DISPLAY or WAYLAND_DISPLAY) the files are "
                    "printed instead, to copy or open elsewhere with `rerun FILE.rrd`, or serve them to a "
                    "browser with --web (rerun's web viewer, bound to 127.0.0.1: it prints the URL to open and the "
                    "`ssh -L` line that forwards its two ports from a remote machine; runs until Ctrl-C, then "
                    "stops its server). RUN_DIR may also be one .rrd file.",
    )
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a protocol run folder (or one .rrd file)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--trial", metavar="ID", default=None,
                       help="only this trial: its id (P01/mug/force_thr) or file name (P01__mug__force_thr)")
    which.add_argument("--failed", action="store_true", help="only recorded trials whose outcome is not success")
    parser.add_argument("--list", action="store_true", help="list the recorded trials with their outcome and exit")
    parser.add_argument("--print", dest="print_only", action="store_true",
                        help="print the files instead of spawning the viewer")
    web = parser.add_argument_group("web viewer (--web)")
    web.add_argument("--web", action="store_true",
                     help="serve the selected recordings with the trial layout in rerun's web viewer and print the "
                          "URL to open in a browser (the way to look at recordings without a display); Ctrl-C stops")
    web.add_argument("--port", type=_port, default=None, metavar="N",
                     help=f"the web page's port (default {DEFAULT_WEB_PORT}; 0 = any free port); the recordings are "
                          "served on the next port, N + 1")
    web.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                     help="address to listen on (default 127.0.0.1: this machine only, reach it from elsewhere with "
                          "the printed ssh -L line); an address of this machine's network serves that network, "
                          "without any access control, and the printed URL names it")
    parser.set_defaults(func=_run)


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port wants a port number 0–65534, got {text!r}") from None
    if not 0 <= port <= 65534:
        raise argparse.ArgumentTypeError(f"--port wants a port number 0–65534 (the data port is N + 1), got {port}")
    return port


@dataclass(frozen=True)
class RecordedTrial:
    """A recording in a run folder, with its trial's outcome when the results table has it."""

    trial_id: str
    path: Path
    outcome: str | None
    reason: str


def recorded_trials(run_dir: str | Path) -> list[RecordedTrial]:
    """The recordings of a run folder in plan order, joined with its trial table."""
    from handover_sim.viz.recording import recording_filename
    from handover_sim.experiment.store import RunFolder

    folder = RunFolder(run_dir)
    directory = Path(run_dir)
    if not directory.exists():
        raise ConfigError("no such run folder", file=directory)
    if not directory.is_dir():
        raise ConfigError("is not a run folder (nor an .rrd file)", file=directory)
    files = {p.name: p for p in sorted(folder.recordings.glob("*.rrd"))} if folder.recordings.is_dir() else {}
    try:
        table = folder.load()
    except (OSError, ValueError) as err:
        raise ConfigError(f"cannot read the results table: {err}", file=folder.trials_path) from None
    found = []
    if len(table):
        for row in table.itertuples(index=False):
            path = files.pop(recording_filename(row.trial_id), None)
            if path is not None:
                found.append(RecordedTrial(row.trial_id, path, row.outcome, str(getattr(row, "reason", "") or "")))
    # Recordings without a results row (e.g. the run was interrupted while writing it).
    found += [RecordedTrial(p.stem, p, None, "") for p in files.values()]
    return found


def has_display() -> bool:
    """Whether a viewer window can open here (always assumed on macOS and Windows)."""
    if sys.platform == "darwin" or sys.platform.startswith("win"):
        return True
    return any(os.environ.get(name) for name in DISPLAY_VARIABLES)


def _select(trials: list[RecordedTrial], args: argparse.Namespace, run_dir: Path) -> list[RecordedTrial]:
    if args.trial is not None:
        wanted = args.trial.removesuffix(".rrd")
        chosen = [t for t in trials if wanted in (t.trial_id, t.path.stem)]
        if not chosen:
            ids = ", ".join(t.trial_id for t in trials[:20])
            if len(trials) > 20:
                ids += f", … ({len(trials)} in all; see --list)"
            raise ConfigError(f"no recording of trial '{args.trial}' in {run_dir}; recorded: {ids}", field="--trial")
        return chosen
    if args.failed:
        chosen = [t for t in trials if t.outcome != "success"]
        if not chosen:
            raise ConfigError(f"no failed trial is recorded in {run_dir} (recorded: {len(trials)}, all successes)",
                              field="--failed")
        return chosen
    return trials


def blueprint_file() -> Path:
    """The viewer layout for trial recordings as a `.rbl` file (generated, under the cache)."""
    from handover_sim import paths
    from handover_sim.viz.recording import APPLICATION_ID, blueprint

    path = paths.CACHE / "rerun" / f"{APPLICATION_ID}.rbl"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    blueprint().save(APPLICATION_ID, tmp)
    os.replace(tmp, path)
    return path


def _print_list(trials: list[RecordedTrial]) -> None:
    width = max(len(t.trial_id) for t in trials)
    print(f"{'trial':<{width}}  {'outcome':<17}  {'MB':>5}  file  (reason)")
    for t in trials:
        size_mb = t.path.stat().st_size / 1e6
        reason = f"  ({t.reason})" if t.reason else ""
        print(f"{t.trial_id:<{width}}  {t.outcome or '?':<17}  {size_mb:5.1f}  {t.path.name}{reason}")


def _run(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    if run_dir.is_file() and run_dir.suffix == ".rrd":
        trials = [RecordedTrial(run_dir.stem, run_dir, None, "")]
    else:
        trials = recorded_trials(run_dir)
    if not trials:
        if not run_dir.is_dir():
            why = "no such folder"
        elif not (run_dir / "recordings").is_dir() and not any(run_dir.glob("trials*")):
            why = "not a run folder: it holds no trials and no recordings/"
        else:
            why = ("the run used --record none, or no trial failed with --record failed; record every trial "
                   "with --record all")
        print(f"handover-sim view: no recordings in {run_dir / 'recordings'} ({why})", file=sys.stderr)
        return 1
    if args.list:
        _print_list(trials)
        return 0
    chosen = _select(trials, args, run_dir)
    files = [str(t.path) for t in chosen]
    layout = str(blueprint_file())
    if args.web:
        return serve_web([layout, *files], port=args.port, bind=args.bind)
    if args.port is not None or args.bind != "127.0.0.1":
        raise ConfigError("--port and --bind are options of --web", field="--port" if args.port is not None else "--bind")
    if args.print_only or not has_display():
        if not args.print_only:
            print("no display (DISPLAY / WAYLAND_DISPLAY unset): look at them in a browser with "
                  f"`handover-sim view {args.run_dir} --web` (add --failed or --trial ID as here), or open these "
                  f"where a display is available with `rerun {layout} FILE.rrd …` (the .rbl is the viewer layout):",
                  file=sys.stderr)
        print("\n".join(files))
        return 0
    # The viewer binary ships in the rerun-sdk wheel; run it detached so this command returns.
    subprocess.Popen([sys.executable, "-m", "rerun_cli", layout, *files], start_new_session=True,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    print(f"opened the rerun viewer on {len(files)} recording{'s' if len(files) != 1 else ''}")
    return 0


def serve_web(files: list[str], *, port: int | None, bind: str) -> int:
    """Serve `files` (layout first) in rerun's web viewer until Ctrl-C or SIGTERM; then stop it."""
    import signal

    from handover_sim.viz.web_viewer import WebViewer

    viewer = WebViewer(files, web_port=DEFAULT_WEB_PORT if port is None else port, bind=bind)

    def terminate(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        viewer.start()
        count = len(files) - 1
        print(f"serving {count} recording{'s' if count != 1 else ''} in rerun's web viewer; open\n\n    {viewer.url}\n\n"
              f"in a browser on this machine. From another machine, forward both ports first:\n\n"
              f"    {viewer.ssh_line()}\n\nthen open the same URL there. Ctrl-C stops the server.", flush=True)
        code = viewer.wait()
        print(f"handover-sim view: the web viewer exited by itself (code {code}): {viewer.output().strip()[-800:]}",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("stopping the web viewer", file=sys.stderr)
        return 0
    finally:
        viewer.stop()
        signal.signal(signal.SIGTERM, previous)
