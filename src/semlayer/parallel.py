"""The start method of the worker pools of ``bench`` and the dataset builders."""

from __future__ import annotations


def pool_context():
    """A ``multiprocessing`` context: ``fork`` where the platform has it (the workers inherit
    the loaded modules instead of importing them again), else ``spawn`` (Windows, where
    asking for ``fork`` raises ``ValueError``)."""
    import multiprocessing as mp

    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
