"""``handover-sim trial``: run one handover and print its outcome."""

from __future__ import annotations

import argparse
import json
import math

from pathlib import Path

from handover_sim.config import cli_int, cli_text
from handover_sim.errors import ConfigError
from handover_sim.objects.ycb_root import add_ycb_root_option, use_ycb_root


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "trial",
        help="run one handover and print its outcome",
        description="Run one handover: the robot holds OBJECT, participant ID reaches for it, METHOD "
                    "decides when to release. Prints the outcome, labels and times.",
    )
    parser.add_argument("--object", required=True, help="catalogue name or path to an object TOML")
    parser.add_argument("--participant", required=True, help="participant id, e.g. P01 (study) or X01 (pilot)")
    parser.add_argument("--population", default="study", type=cli_text("a population"),
                        help="study, pilot or a path to a participants file (default: study)")
    parser.add_argument("--method", required=True,
                        help="policy name (active_sensing, force_thr, weight_thr), a policy TOML path or module:Class")
    parser.add_argument("--behaviour", default=None,
                        help="use only this behaviour for the whole trial (firm_grasp, touch_from_below, "
                             "lateral_push, upward_pull = grasp then pull)")
    parser.add_argument("--seed", type=cli_int(0), default=0, help="trial seed, an integer ≥ 0 (default 0)")
    parser.add_argument("--max-duration", type=float, default=None, metavar="S",
                        help="hard cap on simulated time after the start, s (default 45)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="set",
                        help="a setting of the trial (repeatable; VALUE is TOML): robot.* (gripper_latency_s, "
                             "wrist_reach_m, workspace_half_extent_m), sensing.ft.* / sensing.observer.* / "
                             "sensing.camera.*, policy.METHOD.* (any field of METHOD's policy file), trial.* "
                             "(max_duration_s, settle_after_release_s, start_pose); e.g. "
                             "--set robot.gripper_latency_s=0.3 --set sensing.ft.bias_n=[0,0,0.5]")
    parser.add_argument("--record", default=None, metavar="PATH.rrd", help="write a rerun recording of the trial")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_ycb_root_option(parser)
    parser.set_defaults(func=_run)


def _clean(value):
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse a population or recording path that cannot work, before anything runs."""
    from handover_sim.human.profile import POPULATIONS

    if args.population not in POPULATIONS and not Path(args.population).is_file():
        what = "is a folder" if Path(args.population).is_dir() else "is neither a population nor a file"
        raise ConfigError(f"{args.population!r} {what}; give {', '.join(POPULATIONS)} or a participants TOML file",
                          field="--population")
    if args.record is not None:
        target = Path(args.record)
        if not args.record.strip() or target.is_dir():
            raise ConfigError(f"{args.record!r} is a folder; give a file path such as trial.rrd", field="--record")
        if not target.parent.is_dir():
            raise ConfigError(f"the folder {str(target.parent)!r} does not exist", field="--record")


#: The tables a `--set` key of `handover-sim trial` may name.
TRIAL_SET_TABLES = ("robot", "sensing", "policy", "trial")


def trial_settings(items: list[str], method: str, max_duration_s: float | None):
    """`--set` keys → (TrialSettings, RobotSettings, SensingConfig, policy overrides);
    an error names the ``--set KEY`` it came from."""
    from handover_sim.config import build_config
    from handover_sim.experiment.overrides import apply_overrides, parse_set
    from handover_sim.experiment.protocol import at_override
    from handover_sim.trial.spec import TrialSettings
    from handover_sim.policy.loading import load_policy_config
    from handover_sim.robot.settings import RobotSettings
    from handover_sim.sensing.config import sensing_from_table

    overrides = parse_set(items)
    for key in overrides:
        head = key.split(".")[0]
        if head not in TRIAL_SET_TABLES or "." not in key:
            raise ConfigError(f"unknown setting; a trial takes {', '.join(t + '.*' for t in TRIAL_SET_TABLES)}",
                              field=f"--set {key}")
        if head == "policy" and key.split(".")[1] != method:
            raise ConfigError(f"sets method {key.split('.')[1]!r}, but this trial runs --method {method!r}",
                              field=f"--set {key}")
    table = apply_overrides({}, overrides)
    if max_duration_s is not None:
        table.setdefault("trial", {})["max_duration_s"] = max_duration_s
    try:
        if not isinstance(table.get("trial", {}), dict) or "workspace_half_extent_m" in table.get("trial", {}):
            raise ConfigError("has moved: the operational box is a robot setting (robot.workspace_half_extent_m)",
                              field="trial.workspace_half_extent_m")
        trial = build_config(TrialSettings, table.get("trial", {}), prefix="trial")
        robot = build_config(RobotSettings, table.get("robot", {}), prefix="robot")
        sensing = sensing_from_table(table.get("sensing", {}))
        policy = table.get("policy", {}).get(method, {})
        if policy:
            load_policy_config(method, policy, override_prefix=f"policy.{method}")
    except ConfigError as err:
        if err.field == "trial.max_duration_s" and "trial.max_duration_s" not in overrides:
            raise ConfigError(err.message, field="--max-duration") from None
        raise at_override(err, overrides) from None
    return trial, robot, sensing, policy


def _run(args: argparse.Namespace) -> int:
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.objects.hold_check import require_hold
    from handover_sim.trial.spec import TrialSpec
    from handover_sim.trial.fingerprint import settings_of
    from handover_sim.human.behaviours import OVERRIDES
    from handover_sim.objects import get_object
    from handover_sim.policy.loading import load_policy
    from handover_sim.trial.run import run_trial
    from handover_sim.viz.recorder import TrialRecorder

    if args.behaviour is not None and args.behaviour not in OVERRIDES:
        raise ConfigError(f"unknown behaviour '{args.behaviour}'; allowed: {', '.join(OVERRIDES)}",
                          field="--behaviour")
    use_ycb_root(args.ycb_root)
    _check_paths(args)
    obj = get_object(args.object)
    require_hold(obj)  # a user's object file: the robot must hold it (cached by content)
    settings, robot, sensing, policy = trial_settings(args.set, args.method, args.max_duration)
    try:
        load_policy(args.method, policy or None, override_prefix=f"policy.{args.method}")  # builds it once
    except ConfigError as err:
        raise (ConfigError(err.message, file=err.file, field="--method") if err.field is None else err) from None
    spec = TrialSpec(trial_id=f"{args.participant}/{obj.name}/{args.method}", experiment="cli",
                     participant=args.participant, population=args.population, object=args.object,
                     method=args.method, session_order=0, plan_index=0, seed=args.seed,
                     behaviour=args.behaviour, settings=settings, robot=robot, sensing=sensing, policy=policy)
    # The same one-trial job a protocol's plan makes: content resolved here, not in the trial.
    job = resolve_job(spec)
    recorder = TrialRecorder.to_file(args.record) if args.record else None
    result = run_trial(job, recorder=recorder)
    if args.json:
        out = {
            "trial_id": spec.trial_id, "outcome": result.outcome, "reason": result.reason,
            "firm": result.firm, "dropped": result.dropped, "released": result.released,
            "first_contact_time_s": _clean(result.first_contact_time_s),
            "release_time_s": _clean(result.release_time_s),
            "gripper_open_time_s": _clean(result.gripper_open_time_s),
            "handover_time_s": _clean(result.handover_time_s),
            "end_time_s": _clean(result.end_time_s),
            "behaviours": result.behaviours, "load_n": _clean(result.load_n),
            "peak_force_n": result.peak_force_n, "peak_lateral_force_n": result.peak_lateral_force_n,
            "seed": args.seed,
            "start_tcp_m": [_clean(v) for v in result.start_tcp_m],
            "settings": settings_of(job),
        }
        print(json.dumps(out))
    else:
        times = (f"first contact {result.first_contact_time_s:.2f} s, release {result.release_time_s:.2f} s, "
                 f"handover {result.handover_time_s:.2f} s")
        print(f"{spec.trial_id} (seed {args.seed}): {result.outcome}"
              + (f" — {result.reason}" if result.reason else ""))
        print(f"  firm at release: {result.firm}, dropped: {result.dropped}; {times}")
        changed = settings_of(job)
        if changed:
            print(f"  settings: {json.dumps(changed, sort_keys=True)}")
        print(f"  behaviours: {' > '.join(result.behaviours)}; load L = {result.load_n:.3f} N; "
              f"peak |f| {result.peak_force_n:.2f} N; simulated {result.sim_time_s:.1f} s in {result.wall_time_s:.1f} s")
    if recorder is not None and not args.json:
        print(f"  recording: {recorder.written}")
    return 1 if result.outcome == "sim_error" else 0
