"""``semlayer train segmentation|completion|refiner``: train the learned backends.

``refiner`` trains the small network of the ``refined`` completion backend on CPU (torch
only); the other two are the diffusion models of ``semlayer[diffusion]``.

Defaults are the paper's settings (segmentation 40,000 steps at lr 1e-4, 512 px; completion
50,000 steps at lr 1e-5, 256 px). Multi-GPU: run it under ``accelerate launch -m
semlayer.training.cli segmentation ...``. ``--tiny`` trains a tiny random model (smoke runs).
Arguments are parsed before torch is imported, so ``--help`` works without the extra.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from semlayer import argtypes
from semlayer.errors import InputError
from semlayer.io.atomic import make_folder

TASKS = {
    "segmentation": {"steps": 40_000, "lr": 1e-4, "resolution": 512, "batch_size": 1},
    "completion": {"steps": 50_000, "lr": 1e-5, "resolution": 256, "batch_size": 8},
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="semlayer train", description="Train the generative backends (semlayer[diffusion])."
    )
    sub = parser.add_subparsers(dest="task", metavar="TASK", required=True)
    for name, d in TASKS.items():
        p = sub.add_parser(name, help=f"train the {name} model")
        p.add_argument("--data", required=True, help="data set folder (index.jsonl + images)")
        p.add_argument("--out", required=True, help="output folder: final weights and checkpoints/")
        p.add_argument(
            "--steps", type=int, default=d["steps"], help=f"optimiser steps in all (default {d['steps']})"
        )
        p.add_argument("--lr", type=float, default=d["lr"], help=f"learning rate (default {d['lr']:g})")
        p.add_argument(
            "--batch-size",
            type=int,
            default=d["batch_size"],
            help=f"per-GPU batch (default {d['batch_size']})",
        )
        p.add_argument(
            "--resolution", type=int, default=d["resolution"], help=f"image side (default {d['resolution']})"
        )
        p.add_argument(
            "--resume", metavar="latest|DIR", help="continue from the latest checkpoint in --out, or from DIR"
        )
        p.add_argument("--base", help="base model folder or hub id")
        p.add_argument("--tiny", action="store_true", help="a tiny random base model (smoke runs, CPU)")
        p.add_argument("--save-every", type=int, default=1000, help="checkpoint every N steps (default 1000)")
        p.add_argument(
            "--keep-checkpoints", type=int, default=3, help="keep the newest N checkpoints (0 keeps all)"
        )
        p.add_argument("--seed", type=int, default=0)
        p.add_argument(
            "--mixed-precision",
            choices=("auto", "no", "fp16", "bf16"),
            default="auto",
            help="auto: bf16 on GPUs that have it, else no",
        )
        p.add_argument("--grad-accum", type=int, default=1, help="gradient accumulation steps")
        p.add_argument("--warmup", type=int, default=0, help="linear learning-rate warm-up steps")
        p.add_argument("--max-grad-norm", type=float, default=1.0)
        p.add_argument("--gradient-checkpointing", action="store_true", help="trade compute for memory")
        p.add_argument("--log-every", type=int, default=50)
        p.add_argument("--cpu", action="store_true", help="train on the CPU even when a GPU is present")
        p.add_argument(
            "--local-files-only", action="store_true", help="read hub ids from the local cache only"
        )
        if name == "segmentation":
            p.add_argument(
                "--rank", type=int, default=128, help="LoRA rank of the condition branch (default 128)"
            )
            p.add_argument(
                "--guidance",
                type=float,
                default=3.5,
                help="guidance-embedding value during training (guidance-distilled bases)",
            )
            p.add_argument(
                "--caption-dropout", type=float, default=0.1, help="share of empty prompts (for CFG)"
            )
        else:
            p.add_argument(
                "--condition-dropout",
                type=float,
                default=0.05,
                help="share of samples with zeroed conditions (for CFG)",
            )
    p = sub.add_parser("refiner", help="train the learned refiner of the refined completion backend (torch only)")
    p.add_argument("--cases", nargs="+", required=True, help="case folders of the training split (semlayer data cases)")
    p.add_argument("--input", default="svg,png", help="which inputs give examples: svg, png or svg,png (default)")
    p.add_argument("--validation", help="case folder whose loss is printed after each epoch (the tuning split)")
    p.add_argument("--out", required=True, help="weights file to write (.npz)")
    p.add_argument("--epochs", type=int, default=14)
    p.add_argument("--lr", type=float, default=2e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=argtypes.jobs, default=2, help="processes that build the examples (0: one per core)")
    return parser


def _train_refiner(args) -> int:
    import tempfile

    from semlayer.backends.diffusion._deps import require_extra
    from semlayer.data.cases import case_folders
    from semlayer.training.refine import build_examples, train

    require_extra("semlayer train refiner", modules=("torch",))
    kinds = [k for k in args.input.split(",") if k]
    if not kinds or any(k not in ("svg", "png") for k in kinds):
        raise InputError(f"--input {args.input}: use svg, png or svg,png")
    for folder in [*args.cases, *([args.validation] if args.validation else [])]:
        if not Path(folder).is_dir():
            raise InputError(f"{folder}: no such folder")

    def log(message: str) -> None:
        print(f"semlayer train refiner: {message}", file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for i, folder in enumerate(args.cases):
            for kind in kinds:
                path = Path(tmp) / f"train-{i}-{kind}.npz"
                n = build_examples(case_folders(folder), kind, path, jobs=args.jobs or os.cpu_count() or 1)
                log(f"{n} examples from {folder} ({kind})")
                files.append(path)
        validation = None
        if args.validation:
            validation = Path(tmp) / "validation.npz"
            build_examples(case_folders(args.validation), kinds[0], validation, jobs=args.jobs or os.cpu_count() or 1)
        out = Path(args.out)
        make_folder(out.parent)
        train(files, out, validation=validation, epochs=args.epochs, lr=args.lr, seed=args.seed, log=log)
    log(f"weights in {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:  # argparse: 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    if args.task == "refiner":
        return _train_refiner(args)
    from semlayer.backends.diffusion._deps import REQUIRED, require_extra

    require_extra(f"semlayer train {args.task}", modules=REQUIRED + ("accelerate",))
    import torch

    from semlayer.training.loop import TrainSettings, train

    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data}: no such folder")
    if args.resolution < 16 or args.resolution % 16:
        raise InputError("--resolution must be a multiple of 16")
    cuda = torch.cuda.is_available() and not args.cpu
    precision = args.mixed_precision
    if precision == "auto":
        precision = "bf16" if cuda and torch.cuda.is_bf16_supported() else "no"
    frozen_dtype = {"bf16": torch.bfloat16, "fp16": torch.float16}.get(precision, torch.float32)
    out = Path(args.out)
    make_folder(out)

    def log(message: str) -> None:
        print(f"semlayer train {args.task}: {message}", file=sys.stderr, flush=True)

    if args.task == "segmentation":
        from semlayer.training.segmentation import SegmentationOptions, SegmentationTask

        task = SegmentationTask(
            SegmentationOptions(
                data=Path(args.data),
                base=args.base,
                tiny=args.tiny,
                resolution=args.resolution,
                rank=args.rank,
                guidance=args.guidance,
                caption_dropout=args.caption_dropout,
                gradient_checkpointing=args.gradient_checkpointing,
                dtype=frozen_dtype,
                local_files_only=args.local_files_only,
            )
        )
    else:
        from semlayer.training.completion import CompletionOptions, CompletionTask

        task = CompletionTask(
            CompletionOptions(
                data=Path(args.data),
                base=args.base,
                tiny=args.tiny,
                resolution=args.resolution,
                condition_dropout=args.condition_dropout,
                gradient_checkpointing=args.gradient_checkpointing,
                dtype=frozen_dtype,
                local_files_only=args.local_files_only,
            )
        )
    result = train(
        task,
        TrainSettings(
            out=out,
            steps=args.steps,
            lr=args.lr,
            batch_size=args.batch_size,
            save_every=args.save_every,
            resume=args.resume,
            seed=args.seed,
            mixed_precision=precision,
            grad_accum=args.grad_accum,
            warmup=args.warmup,
            max_grad_norm=args.max_grad_norm,
            log_every=args.log_every,
            keep_checkpoints=args.keep_checkpoints or None,
            cpu=args.cpu or not cuda,
            log=log,
        ),
    )
    log(f"done at step {result.step}; weights in {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
