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
                    "the held-out predictions; write a JSON model file (numpy-only inference) with the data's "
                    "sha256 fingerprint and the seed. Needs scikit-learn (pip install -e '.[train]'). A dataset "
                    "holding the study draw is refused.",
    )
    parser.add_argument("method", choices=("learned_passive", "learned_active"), help="the learned method")
    parser.add_argument("--data", required=True, type=cli_text("a dataset folder"), help="dataset folder")
    parser.add_argument("--out", required=True, type=cli_text("a model file"),
                        help="model file to write (JSON), e.g. policies/learned_passive_model.json")
    parser.add_argument("--seed", type=cli_int(0), default=0, help="training seed (fold order; default 0)")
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
    with tqdm(total=len(WINDOWS_S) * len(FEATURE_SETS) * len(C_VALUES), unit="model", desc=args.method) as bar:
        content = train(args.method, args.data, args.out, seed=args.seed, progress=bar.update)
    model, info = content["model"], content["training"]
    best = min(info["candidates"], key=lambda c: c["log_loss"])
    print(f"{args.method}: {info['trials']} trials, {info['examples']} decision steps ({info['firm_examples']} firm) "
          f"from {', '.join(info['populations'])}; chosen window {model['window_s']} s, features "
          f"{model['feature_set']}, C {best['C']} (held-out log-loss {best['log_loss']}, AUC {best['roc_auc']}); "
          f"threshold {model['threshold']}; data sha256 {info['data_fingerprint'][:16]}…; written to {args.out}")
    return 0
