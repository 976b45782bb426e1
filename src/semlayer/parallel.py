"""The worker pools of ``batch``, ``bench`` and the dataset builders: their start method,
and a pool that survives a worker's death."""

from __future__ import annotations


def pool_context():
    """A ``multiprocessing`` context: ``fork`` where the platform has it (the workers inherit
    the loaded modules instead of importing them again), else ``spawn`` (Windows, where
    asking for ``fork`` raises ``ValueError``)."""
    import multiprocessing as mp

    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def run_isolated(fn, items: list, jobs: int, *, died, report=None, initializer=None, initargs=()) -> list:
    """``fn(item)`` for every item in a pool of ``jobs`` processes: the results in the order
    of ``items``, each passed to ``report`` as it comes.

    A worker that dies (a segmentation fault in a native library, the kernel's out-of-memory
    killer) breaks the whole pool: every unfinished item fails with ``BrokenProcessPool``
    (``multiprocessing.Pool`` would wait for the lost one for ever). The pool hands items
    out in order, so the item that killed it is among the first ``jobs + 1`` unfinished ones
    (those running, and the one queued). Each of those is run again alone, in a process of
    its own; for the one that dies again ``died(item)`` stands in as its result (or raises).
    The rest go to a fresh pool. ``initializer(*initargs)`` runs first in every worker."""
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    context = pool_context()
    results: list = [None] * len(items)
    done = [False] * len(items)
    todo = list(range(len(items)))
    while todo:
        broken: list[int] = []
        with ProcessPoolExecutor(min(jobs, len(todo)), mp_context=context, initializer=initializer, initargs=initargs) as pool:
            futures = [(i, pool.submit(fn, items[i])) for i in todo]
            try:
                for i, future in futures:
                    try:
                        results[i] = future.result()
                    except BrokenProcessPool:
                        broken.append(i)
                        continue
                    done[i] = True
                    if report is not None:
                        report(results[i])
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
        suspects, todo = broken[: jobs + 1], broken[jobs + 1 :]
        for i in suspects:
            with ProcessPoolExecutor(1, mp_context=context, initializer=initializer, initargs=initargs) as alone:
                try:
                    results[i] = alone.submit(fn, items[i]).result()
                except BrokenProcessPool:
                    results[i] = died(items[i])
            done[i] = True
            if report is not None:
                report(results[i])
    assert all(done)
    return results
