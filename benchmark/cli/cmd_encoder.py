"""``hfbench encoder train|eval|compare``: train the ``latent`` mode's autoencoder, or score it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hfbench.cli.arguments import positive_int
from hfbench.scenarios.common.errors import UserError


def _scenario_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise argparse.ArgumentTypeError("give at least one scenario name")
    return names


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``encoder`` with its ``train`` and ``eval`` subcommands."""
    # Defaults stay in TrainConfig (None = not given): building the parser imports no torch.
    p = sub.add_parser("encoder", help="train or evaluate the camera autoencoder")
    actions = p.add_subparsers(dest="encoder_command", required=True)

    t = actions.add_parser("train", help="collect frames, train, save weights")
    t.add_argument(
        "--scenarios",
        type=_scenario_list,
        default=(),
        help="comma-separated training scenarios (default: all but the held-out one)",
    )
    t.add_argument(
        "--holdout", help="scenario kept out of training, for the held-out PSNR (s_bends)"
    )
    t.add_argument("--frames", type=positive_int, help="training frames in all (4000)")
    t.add_argument("--epochs", type=positive_int, help="epochs (25)")
    t.add_argument(
        "--state-weight",
        type=float,
        help="weight of the auxiliary linear state loss (0.01; 0 = plain autoencoder)",
    )
    t.add_argument("--seed", type=int, help="seed of collection and training (0)")
    t.add_argument("--threads", type=positive_int, help="torch threads (1)")
    t.add_argument("--name", help="weights name in the package (default), or a .pt path")
    t.add_argument("--json", action="store_true", help="print the metadata as JSON")
    t.set_defaults(handler=main_train)

    e = actions.add_parser("eval", help="held-out PSNR and linear-probe R² of saved weights")
    e.add_argument("--name", default="plain", help="weights name or .pt path")
    e.add_argument("--frames", type=positive_int, default=300, help="frames per scenario")
    e.add_argument("--json", action="store_true", help="print the metrics as JSON")
    e.set_defaults(handler=main_eval)

    c = actions.add_parser("compare", help="held-out PSNR and probe R² of several weights")
    c.add_argument("--names", default="plain,readout", help="comma-separated weights names")
    c.add_argument("--frames", type=positive_int, default=300, help="frames per scenario")
    c.add_argument("--seed", type=int, default=1_000_003, help="seed of the fresh frames")
    c.add_argument("--json", type=Path, help="write the numbers there (JSON)")
    c.add_argument("--plot", type=Path, help="write the figure there (.png or .svg)")
    c.set_defaults(handler=main_compare)


def _print_metrics(metrics: dict[str, float]) -> None:
    for key, value in metrics.items():
        print(f"  {key:26s} {value:.4f}")


def main_train(args: argparse.Namespace) -> int:
    """Train and save; prints the metrics (or the whole metadata with ``--json``)."""
    from hfbench.encoders.autoencoder import weights_path
    from hfbench.encoders.train import TrainConfig, train
    from hfbench.records.run_files import ensure_writable

    given = {
        key: getattr(args, key)
        for key in ("holdout", "frames", "epochs", "state_weight", "seed", "threads", "name")
        if getattr(args, key) is not None
    }
    config = TrainConfig(scenarios=args.scenarios, **given)
    # Where the weights go must be writable before minutes of collection and training.
    ensure_writable(weights_path(config.name).parent)
    log = None if args.json else (lambda msg: print(msg, file=sys.stderr))
    meta = train(config, log=log)
    if args.json:
        print(json.dumps(meta, indent=1))
    else:
        print(f"wrote {meta['path']} (and .json)")
        _print_metrics(meta["metrics"])
    return 0


def main_eval(args: argparse.Namespace) -> int:
    """Evaluate saved weights on fresh frames (their metadata names the scenarios)."""
    from hfbench.encoders.autoencoder import load_encoder, read_metadata
    from hfbench.encoders.evaluate import evaluate_encoder

    meta = read_metadata(args.name)
    height, width, _ = meta["input_size"]
    encoder = load_encoder(args.name, (height, width), meta["latent_size"])
    metrics = evaluate_encoder(encoder, frames_per_scenario=args.frames)
    if args.json:
        print(json.dumps({"name": args.name, "holdout": meta.get("holdout"), **metrics}, indent=1))
    else:
        print(f"encoder {args.name!r} (held out: {meta.get('holdout') or 'none'})")
        _print_metrics(metrics)
    return 0


def main_compare(args: argparse.Namespace) -> int:
    """Evaluate several weights on the same frames; print, and write JSON and figure."""
    from hfbench.records.run_files import write_json_atomic
    from hfbench.studies.encoder_report import HELDOUT_METRICS, compare_encoders, draw_comparison

    names = [n for n in args.names.split(",") if n]
    if not names:
        raise UserError("--names is empty")
    document = compare_encoders(names, args.frames, args.seed)
    print(f"held out: {document['holdout']}")
    for name, entry in document["encoders"].items():
        values = ", ".join(f"{key} {entry['metrics'][key]:.3f}" for key, _ in HELDOUT_METRICS)
        print(f"  {name:10s} {values}")
    if args.json is not None:
        write_json_atomic(args.json, document)
    if args.plot is not None:
        draw_comparison(document, args.plot)
    return 0


def main(args: argparse.Namespace) -> int:
    """Dispatch (``args.handler`` is set by the chosen subcommand)."""
    return args.handler(args)
