"""``handover-sim train``: fit a learned release method on a dataset (README, "Learned
release baselines")."""

from __future__ import annotations

import argparse

from handover_sim.config import cli_int, cli_text


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="fit learned_passive or learned_active's classifier on a dataset folder",
        description="Fit METHOD's release classifier on the trials of its collection policy in DATA (hold for "
                    "learned_passive, probe for learned_active): window, features and regularisation by "
                    "cross-validation grouped by participant, the release threshold by the replayed success of "
                    "the held-out predictions; with --closed-loop, the threshold and a minimum contact age are "
                    "then chosen by the success of the fitted model as the method's policy in that experiment's "
                    "trials (training draws: experiments/train_select.toml). Writes a JSON model file "
                    "(numpy-only inference) with the data's sha256 fingerprint and the seed. Needs scikit-learn "
                    "(pip install -e '.[train]'). A dataset or closed-loop experiment holding the study draw is "
                    "refused.",
    )
    parser.add_argument("method", choices=("learned_passive", "learned_active"), help="the learned method")
    parser.add_argument("--data", required=True, type=cli_text("a dataset folder"), help="dataset folder")
    parser.add_argument("--out", required=True, type=cli_text("a model file"),
                        help="model file to write (JSON), e.g. policies/learned_passive_model.json")
    parser.add_argument("--seed", type=cli_int(0), default=0, help="training seed (fold order; default 0)")
    parser.add_argument("--closed-loop", metavar="EXPERIMENT", type=cli_text("an experiment file"), default=None,
                        help="choose the threshold and minimum contact age by closed-loop success in this "
                             "experiment's trials (training draws only), e.g. experiments/train_select.toml")
    parser.add_argument("--workers", type=cli_int(1), default=1, help="processes for the closed-loop trials")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from handover_sim.errors import ConfigError
    from handover_sim.training.fit import C_VALUES, WINDOWS_S, train
    from handover_sim.policy.learned.features import FEATURE_SETS

    try:
        import sklearn  # noqa: F401
    except ImportError:
        raise ConfigError("needs scikit-learn: pip install -e '.[train]'", field="train") from None
    import time

    from handover_sim.training.fit import CLOSED_LOOP_AGE_FRACTIONS, CLOSED_LOOP_OFFSETS

    start_wall = time.perf_counter()
    bar = tqdm(total=len(WINDOWS_S) * len(FEATURE_SETS) * len(C_VALUES), unit="model", desc=args.method)
    trials_bar = None

    def trial_progress():
        nonlocal trials_bar
        if trials_bar is None:
            bar.close()
            trials_bar = tqdm(unit="trial", desc=f"{args.method} closed loop",
                              total=None)
        trials_bar.update()

    try:
        content = train(args.method, args.data, args.out, seed=args.seed, progress=bar.update,
                        closed_loop=args.closed_loop, workers=args.workers, trial_progress=trial_progress)
    finally:
        bar.close()
        if trials_bar is not None:
            trials_bar.close()
    model, info = content["model"], content["training"]
    best = min(info["candidates"], key=lambda c: c["log_loss"])
    print(f"{args.method}: {info['trials']} trials, {info['examples']} decision steps ({info['firm_examples']} firm) "
          f"from {', '.join(info['populations'])}; chosen window {model['window_s']} s, features "
          f"{model['feature_set']}, C {best['C']} (held-out log-loss {best['log_loss']}, AUC {best['roc_auc']}); "
          f"threshold {model['threshold']}; data sha256 {info['data_fingerprint'][:16]}…; written to {args.out}")
    loop = info.get("closed_loop")
    if loop:
        print(f"closed loop on {loop['population']} ({loop['experiment']}, master seed {loop['master_seed']}): "
              f"{len(loop['grid'])} points × {loop['trials_per_point']} trials = {loop['trials']} trials, "
              f"{time.perf_counter() - start_wall:.0f} s wall ({args.workers} workers) for the whole command")
        for point in loop["grid"]:
            mark = " ← chosen" if (point["threshold"], point["min_contact_age_s"]) == \
                (model["threshold"], model["min_contact_age_s"]) else ""
            print(f"  threshold {point['threshold']:.3f}, min contact age {point['min_contact_age_s']:.2f} s: "
                  f"{point['successes']}/{point['trials']} success, {point['premature_release']} premature, "
                  f"{point['no_release']} no release{mark}")
        print(f"  (replay's threshold {info['replay_threshold']}; grid offsets {CLOSED_LOOP_OFFSETS}, "
              f"ages {CLOSED_LOOP_AGE_FRACTIONS} of the window)")
    return 0
