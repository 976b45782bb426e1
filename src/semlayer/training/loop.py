"""The training loop both trainers share: accelerate, checkpoints and exact resume.

A :class:`Task` says what is trained and how a batch becomes a loss; :func:`train` does the
rest. Randomness (batch order, noise, timesteps, dropout) depends only on ``(seed, step)``,
never on the run's history, so a resumed run takes the same steps an uninterrupted one would:
checkpoints hold the trained weights (safetensors), the optimiser and LR-schedule state and
the step counter.

Output folder::

    OUT/
      checkpoints/step-000500/    accelerate state + the task's weights + trainer_state.json
      ... the task's final weights (written by Task.save_final)
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import torch
from torch import nn

from semlayer.errors import InputError

STATE_FILE = "trainer_state.json"


@dataclass(frozen=True)
class TrainSettings:
    out: Path
    steps: int
    lr: float
    batch_size: int = 1
    save_every: int = 1000
    resume: str | None = None
    """``latest`` or a checkpoint folder."""
    seed: int = 0
    mixed_precision: str = "no"
    grad_accum: int = 1
    warmup: int = 0
    max_grad_norm: float = 1.0
    weight_decay: float = 1e-2
    log_every: int = 50
    keep_checkpoints: int | None = 3
    cpu: bool = False
    log: Callable[[str], None] | None = None


@dataclass
class TrainResult:
    step: int
    losses: list[float] = field(default_factory=list)
    """Mean loss per optimiser step of this run (resumed steps not included)."""
    checkpoints: list[Path] = field(default_factory=list)


class Task(Protocol):
    """What a trainer plugs into :func:`train`."""

    def trainable(self) -> nn.Module:
        """The module accelerate prepares (its ``requires_grad`` parameters are optimised)."""

    def setup(self, device: torch.device) -> None:
        """Move the frozen parts to ``device``."""

    def __len__(self) -> int:
        """Number of training samples."""

    def loss(self, module: nn.Module, indices: list[int], generator: torch.Generator) -> torch.Tensor:
        """The scalar loss of the samples ``indices`` (``module`` may be wrapped)."""

    def save_weights(self, module: nn.Module, folder: Path) -> None:
        """Write the trained weights (unwrapped ``module``) into ``folder`` as safetensors."""

    def load_weights(self, module: nn.Module, folder: Path) -> None:
        """Read what :meth:`save_weights` wrote into ``module``."""

    def save_final(self, module: nn.Module, out: Path) -> None:
        """Write the finished model into ``out`` in the layout its backend loads."""


def step_generator(seed: int, step: int, micro: int, rank: int) -> torch.Generator:
    """The CPU generator of one micro-batch: a function of its coordinates only."""
    mixed = (seed * 1_000_003 + step * 10_007 + micro * 101 + rank) % (2**63 - 1)
    return torch.Generator(device="cpu").manual_seed(mixed)


def checkpoint_dirs(out: Path) -> list[Path]:
    """Checkpoint folders of ``out`` that finished writing, oldest first."""
    root = out / "checkpoints"
    if not root.is_dir():
        return []
    found = [
        p for p in root.iterdir() if p.is_dir() and p.name.startswith("step-") and (p / STATE_FILE).is_file()
    ]
    return sorted(found, key=lambda p: int(p.name.split("-")[1]))


def _resume_dir(settings: TrainSettings) -> Path | None:
    if settings.resume is None:
        return None
    if settings.resume == "latest":
        found = checkpoint_dirs(settings.out)
        if not found:
            raise InputError(f"--resume latest: no checkpoint in {settings.out / 'checkpoints'}")
        return found[-1]
    path = Path(settings.resume).expanduser()
    if not (path / STATE_FILE).is_file():
        raise InputError(f"--resume {path}: not a checkpoint folder (no {STATE_FILE})")
    return path


def train(task: Task, settings: TrainSettings) -> TrainResult:
    """Run (or continue) training until ``settings.steps`` optimiser steps are done."""
    from accelerate import Accelerator

    if settings.steps < 1 or settings.batch_size < 1 or settings.grad_accum < 1 or settings.save_every < 1:
        raise InputError("--steps, --batch-size, --grad-accum and --save-every must be at least 1")
    if not settings.lr > 0:
        raise InputError("--lr must be positive")
    accelerator = Accelerator(
        mixed_precision=settings.mixed_precision,
        gradient_accumulation_steps=settings.grad_accum,
        cpu=settings.cpu,
    )

    def log(message: str) -> None:
        if settings.log is not None and accelerator.is_main_process:
            settings.log(message)

    module = task.trainable()
    params = [p for p in module.parameters() if p.requires_grad]
    if not params:
        raise ValueError("the task has no trainable parameters")
    optimizer = torch.optim.AdamW(params, lr=settings.lr, weight_decay=settings.weight_decay)
    warmup = settings.warmup
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda s: min(1.0, (s + 1) / warmup) if warmup > 0 else 1.0
    )
    module, optimizer = accelerator.prepare(module, optimizer)
    accelerator.register_for_checkpointing(schedule)

    def save_hook(models: list[nn.Module], weights: list[Any], output_dir: str) -> None:
        for model in models:
            if accelerator.is_main_process:
                task.save_weights(accelerator.unwrap_model(model), Path(output_dir))
            if weights:
                weights.pop()

    def load_hook(models: list[nn.Module], input_dir: str) -> None:
        while models:
            task.load_weights(accelerator.unwrap_model(models.pop()), Path(input_dir))

    accelerator.register_save_state_pre_hook(save_hook)
    accelerator.register_load_state_pre_hook(load_hook)
    task.setup(accelerator.device)

    start = 0
    resume_dir = _resume_dir(settings)
    if resume_dir is not None:
        accelerator.load_state(str(resume_dir))
        start = int(json.loads((resume_dir / STATE_FILE).read_text())["step"])
        log(f"resumed from {resume_dir} at step {start}")
    result = TrainResult(step=start)
    n = len(task)
    rank, world = accelerator.process_index, accelerator.num_processes
    from semlayer.training.datasets import batch_indices

    module.train()
    started = time.perf_counter()
    for step in range(start, settings.steps):
        total = 0.0
        for micro in range(settings.grad_accum):
            index = step * settings.grad_accum + micro
            indices = batch_indices(
                index, n=n, batch_size=settings.batch_size, seed=settings.seed, rank=rank, world=world
            )
            with accelerator.accumulate(module):
                loss = task.loss(module, indices, step_generator(settings.seed, step, micro, rank))
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"loss is {loss.item()} at step {step + 1}")
                accelerator.backward(loss)
                if accelerator.sync_gradients and settings.max_grad_norm > 0:
                    accelerator.clip_grad_norm_(params, settings.max_grad_norm)
                optimizer.step()
                optimizer.zero_grad(set_to_none=True)
            total += float(loss.detach())
        schedule.step()
        mean = total / settings.grad_accum
        result.losses.append(mean)
        result.step = step + 1
        if (step + 1) % settings.log_every == 0 or step + 1 == settings.steps:
            rate = (step + 1 - start) / max(time.perf_counter() - started, 1e-9)
            log(f"step {step + 1}/{settings.steps} loss {mean:.5f} ({rate:.2f} steps/s)")
        if (step + 1) % settings.save_every == 0 or step + 1 == settings.steps:
            result.checkpoints.append(_save_checkpoint(accelerator, settings, step + 1))
    accelerator.wait_for_everyone()
    if accelerator.is_main_process:
        task.save_final(accelerator.unwrap_model(module), settings.out)
    accelerator.end_training()
    return result


def _save_checkpoint(accelerator: Any, settings: TrainSettings, step: int) -> Path:
    folder = settings.out / "checkpoints" / f"step-{step:06d}"
    if folder.exists() and accelerator.is_main_process:
        shutil.rmtree(folder)
    accelerator.wait_for_everyone()
    accelerator.save_state(str(folder))
    if accelerator.is_main_process:
        # Written last: a folder without it is an unfinished checkpoint and is ignored.
        (folder / STATE_FILE).write_text(json.dumps({"step": step}) + "\n")
        keep = settings.keep_checkpoints
        if keep is not None and keep > 0:
            for old in checkpoint_dirs(settings.out)[:-keep]:
                shutil.rmtree(old, ignore_errors=True)
    accelerator.wait_for_everyone()
    return folder
