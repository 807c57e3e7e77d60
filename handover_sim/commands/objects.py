"""``handover-sim objects``: list the object catalogue, export meshes, run hold checks."""

from __future__ import annotations

import argparse
import json
import sys

from handover_sim.objects.ycb_root import add_ycb_root_option, use_ycb_root


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "objects",
        help="list the object catalogue (name, mass, size, grasp width) or check holds",
        description=(
            "List the objects of the catalogue (objects/catalog.toml, or --catalog PATH): "
            "name, weight class, mass in kg, bounding box x × y × z in mm (object frame: "
            "origin at the lowest point, z up, x the gripper's closing axis), grasp width in mm, "
            "friction µ."
        ),
    )
    parser.add_argument(
        "--catalog", metavar="PATH", default=None,
        help="object file to use instead of objects/catalog.toml (same schema, one or more objects)",
    )  # fmt: skip
    parser.add_argument(
        "--json", action="store_true",
        help="print a JSON list of objects (name, mass_kg, size_m [x, y, z], grasp_width_m, …)",
    )  # fmt: skip
    parser.add_argument(
        "--export-meshes", action="store_true",
        help="write each object's visual mesh to .cache/objects/<name>.stl and print the paths",
    )  # fmt: skip
    parser.add_argument(
        "--check", nargs="*", metavar="NAME", default=None,
        help="robot hold check of the named objects (names or paths; none = all): position "
        "error in mm and angle error in deg at rest and moving ±2 cm at v_max, load vs weight in %%; then "
        "the receiver check: the oracle release with 4 firm-grasping receivers of the population model "
        "(k of 4 took it, why the others failed); fewer than 2 of 4 fails the object",
    )  # fmt: skip
    parser.add_argument(
        "--no-receivers", action="store_true",
        help="with --check: the robot hold check only, without the receiver check",
    )  # fmt: skip
    add_ycb_root_option(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from handover_sim.objects import get_object, load_catalog

    use_ycb_root(args.ycb_root)
    catalog = load_catalog(args.catalog)
    if args.check is not None:
        names = args.check or list(catalog)
        for name in names:  # fail on a bad name (or a missing scan) before starting any simulation
            get_object(name, catalog=args.catalog)
        return _check(names, args.catalog, receivers=not args.no_receivers)
    objects = list(catalog.values())
    if args.export_meshes:
        from handover_sim.objects.geometry import export_visual_mesh

        for obj in objects:
            print(export_visual_mesh(obj))
        return 0
    if args.json:
        json.dump([_record(obj) for obj in objects], sys.stdout, indent=2)
        print()
        return 0
    print(_table(objects))
    return 0


def _record(obj) -> dict:
    return {
        "name": obj.name,
        "weight_class": obj.weight_class,
        "mass_kg": obj.mass_kg,
        "size_m": list(obj.size_m),
        "grasp_width_m": obj.grasp.width_m,
        "grasp_z_m": [obj.grasp.z_min_m, obj.grasp.z_max_m],
        "tcp_in_object_m": list(obj.grasp.tcp_in_object_m),
        "friction": obj.friction,
        "source": obj.source,
        "file": str(obj.file) if obj.file else None,
    }


def _table(objects) -> str:
    header = f"{'name':<22} {'class':<6} {'mass kg':>8}  {'size x × y × z mm':<20} {'grasp mm':>8} {'µ':>5}"
    lines = [header, "-" * len(header)]
    for obj in objects:
        size = " × ".join(f"{v * 1e3:.0f}" for v in obj.size_m)
        lines.append(
            f"{obj.name:<22} {obj.weight_class:<6} {obj.mass_kg:>8.4f}  {size:<20} "
            f"{obj.grasp.width_m * 1e3:>8.1f} {obj.friction:>5.2f}"
        )
    lines.append(f"{len(objects)} objects")
    return "\n".join(lines)


def _grasp_words(obj) -> str:
    """How people take the object: the whole hand, or a fingertip pinch on a short band."""
    from handover_sim.human.hand_model import WHOLE_HALF_HEIGHT_M, grasp_kind

    lo, hi = obj.human_grasp.z_min_m, obj.human_grasp.z_max_m
    band = f"receiver band {1000 * (hi - lo):.1f} mm"
    if grasp_kind(lo, hi) == "pinch":
        return f"taken with a fingertip pinch ({band} < {1000 * WHOLE_HALF_HEIGHT_M:g} mm, docs/human.md §1)"
    return f"taken with the whole hand ({band})"


def _check(names: list[str], catalog=None, *, receivers: bool = True) -> int:
    from handover_sim.objects import get_object
    from handover_sim.objects.hold_check import HoldCheckResult, run_hold_checks
    header = (
        f"{'name':<22} {'rest mm':>8} {'rest deg':>9} {'moving mm':>10} {'moving deg':>11} {'load/weight %':>14}"
    )
    print(header)
    print("-" * len(header))
    results = []
    for result in run_hold_checks(names, catalog=catalog):
        results.append(result)
        r = result
        print(
            f"{r.name:<22} {r.rest_position_error_mm:>8.2f} {r.rest_angle_error_deg:>9.2f} "
            f"{r.moving_position_error_mm:>10.2f} {r.moving_angle_error_deg:>11.2f} {r.load_vs_weight_pct:>14.1f}"
            f"  {'ok' if r.passed else 'FAIL'}",
            flush=True,
        )
    failed = sum(not r.passed for r in results)
    print(f"limits: {HoldCheckResult.POSITION_LIMIT_MM:g} mm, {HoldCheckResult.ANGLE_LIMIT_DEG:g}°, load within "
          f"{HoldCheckResult.LOAD_LIMIT_PCT:g} % of the weight (or 3 standard errors of the noisy load, for light "
          f"objects); each object held 5 s at rest and 5 s moving ±2 cm "
          f"vertically at v_max")
    print(f"{len(results) - failed} passed, {failed} failed")
    if not receivers:
        return 1 if failed else 0
    from handover_sim.experiment.receiver_check import RECEIVERS, ReceiverCheckResult, cached_receiver_check

    print(f"receiver check: the oracle release with {RECEIVERS} firm-grasping receivers of the population model "
          f"(refused below {ReceiverCheckResult.MIN_TAKEN} of {RECEIVERS})")
    objects = [get_object(n, catalog=catalog) for n in names]
    refused = 0
    for obj, hold in zip(objects, results):
        if not hold.passed:
            print(f"{obj.name:<22} skipped (the robot cannot hold it)")
            continue
        check = cached_receiver_check(obj, progress=True)
        verdict = "ok" if check.taken == len(check.trials) else ("WARN" if check.passed else "REFUSED")
        refused += not check.passed
        print(f"{obj.name:<22} {verdict}: {check.summary()}; {_grasp_words(obj)}", flush=True)
    print(f"{refused} refused by the receiver check")
    return 1 if failed or refused else 0
