"""``emfall train``: train the MLP drop detectors on a dataset, write a safetensors file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from emfall.cli._common import add_config_argument, progress

EXAMPLE = """examples:
  emfall train --dataset data/emfall-home-sim --out model.safetensors
  emfall train --dataset data/emfall-home-sim --out m.safetensors --config my.toml

The file holds two models: "points" (the six point-cloud features) and "track" (centre
height only, for TI's on-chip tracks). Use it with [inference.mlp] model_path = "m.safetensors".
The same dataset, config and seed give a byte-identical file.
"""


def register(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "train",
        help="train the MLP drop detector on a dataset",
        description=(
            "Run perception over every sequence of an EM-Fall-Home-sim directory, extract the "
            "six features per track and frame, and train the drop detectors (weighted BCE, "
            "Adam, [inference.mlp]); per scenario type 5 + 5 sequences are held out and "
            "scored with the full online detector."
        ),
        epilog=EXAMPLE,
    )
    p.add_argument("--dataset", type=Path, required=True, help="dataset directory")
    p.add_argument("--out", type=Path, required=True, help="output .safetensors file")
    p.add_argument(
        "--tracks",
        choices=("pipeline", "oracle"),
        default="pipeline",
        help="tracks from the real perception (default) or from the simulator's truth",
    )
    p.add_argument(
        "--thin",
        default="",
        metavar="LEVEL",
        help=(
            "also train on every training sequence thinned to a sparse cloud first "
            "(emfall.eval.sparse level, e.g. 1-5: 1-5 points a frame, extra empty frames; "
            "seeded per sequence); validation stays as simulated"
        ),
    )
    add_config_argument(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    import json

    from emfall.cli._common import load_cli_config
    from emfall.config import config_to_dict
    from emfall.eval.data import load_dataset, load_sequence_tracks
    from emfall.eval.protocol import detect_sequence, holdout, metrics
    from emfall.eval.training import train_models, training_rows
    from emfall.inference.detector import FallDetector
    from emfall.inference.mlp import save_models

    config = load_cli_config(args.config)
    ds = load_dataset(args.dataset)
    datas = load_sequence_tracks(
        args.dataset,
        config,
        tracks=args.tracks,
        progress=lambda it, n: progress(it, total=n, label="perception"),
    )
    inf = config.inference
    train, val = holdout(datas, inf.mlp.seed)
    if args.thin:
        from emfall.errors import ConfigError
        from emfall.eval.sparse import SPARSE_LEVELS

        if args.thin not in SPARSE_LEVELS:
            raise ConfigError(
                f"argument --thin must be one of {', '.join(SPARSE_LEVELS)}; got {args.thin!r}"
            )
        keep = {d.info.seq_id for d in train}
        thinned = load_sequence_tracks(
            args.dataset,
            config,
            tracks=args.tracks,
            progress=lambda it, n: progress(it, total=n, label=f"perception, thinned {args.thin}"),
            thin=SPARSE_LEVELS[args.thin],
        )
        train = [*train, *(d for d in thinned if d.info.seq_id in keep)]
    rows = training_rows(train, inf, "points")
    print(
        f"{len(train)} training and {len(val)} validation sequences; "
        f"{rows.X.shape[0]} rows, {int(rows.y.sum())} drop-phase positives "
        f"(x{inf.mlp.augment_copies + 1} with the augmented copies; "
        f"input normalisation {inf.mlp.normalise!r})"
    )
    models = train_models(
        train,
        inf,
        val=val,
        progress=lambda it, n: progress(it, total=n, label="epochs"),
    )
    for name, model in models.items():
        w_pos, w_neg = model.class_weights_
        print(f"model {name!r}: columns {list(model.columns)}, w+ {w_pos:.3f}, w- {w_neg:.3f}")
        for rec in model.history_:
            val_txt = f", validation {rec['val_loss']:.4f}" if "val_loss" in rec else ""
            print(f"  epoch {int(rec['epoch']):2d}: train loss {rec['train_loss']:.4f}{val_txt}")
    meta = {
        "command": _command(args.out),
        "dataset": str(ds.manifest.get("name", "")),
        "dataset_generator": ds.manifest.get("generator", {}),
        "tracks": args.tracks,
        "thin": args.thin,
        "seed": inf.mlp.seed,
        "inference_config": config_to_dict(inf),
        "train_sequences": [d.info.seq_id for d in train],
    }
    if val:
        detector = FallDetector(inf, models)
        outcomes = [detect_sequence(d, detector) for d in val]
        scores = metrics(outcomes)
        meta["validation"] = scores
        print(
            "validation (sequences): "
            + ", ".join(f"{k} {100 * v:.1f}%" for k, v in scores.items() if v == v)
        )
    save_models(args.out, models, json.loads(json.dumps(meta, default=str)))
    print(f"wrote {args.out}")
    return 0


def _command(out: Path) -> str:
    """The command line as typed, with the output path cut to its file name (so training
    twice into different folders still gives byte-identical files)."""
    argv = [out.name if a == str(out) else a for a in sys.argv[1:]]
    return " ".join(["emfall", *argv])
