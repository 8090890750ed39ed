"""Where the blocks run: in this process, on a local Dask cluster (processes, every core) or on an existing Dask
distributed cluster (``scheduler`` address). Results come back in block order whatever the scheduler, with a
bounded number of blocks in flight, so memory stays bounded and the outputs are identical."""
from __future__ import annotations

import contextlib
import os
import signal
import threading
from typing import Any, Callable, Iterator, Sequence

from ..errors import InputError

IN_FLIGHT_PER_WORKER = 3     # blocks submitted ahead per worker thread


def local_workers() -> int:
    """Worker processes of the default local cluster: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                       # not on Linux
        return max(1, os.cpu_count() or 1)


def run_blocks(fn: Callable[..., Any], tasks: Sequence[tuple], scheduler: str | None = None,
               workers: int | None = None) -> Iterator[tuple[int, Any]]:
    """Yield (i, fn(*tasks[i])) in order of i. scheduler: a Dask scheduler address (tcp://host:port); else a local
    cluster of `workers` processes (default: every core), or this process alone when workers == 1."""
    if scheduler is None and (workers or local_workers()) == 1:
        for i, task in enumerate(tasks):
            yield i, fn(*task)
        return
    yield from _run_dask(fn, tasks, scheduler, workers)


def _connect(scheduler: str | None, workers: int | None):
    import logging

    from distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="5s"), None
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler} ({err})", key="scheduler") from None
    cluster = None
    try:
        with _workers_ignore_terminal_signals():
            cluster = LocalCluster(n_workers=workers or local_workers(), threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                   silence_logs=logging.CRITICAL)    # a failed task comes back as its exception
        return Client(cluster), cluster
    except BaseException:                      # Ctrl-C while the cluster starts: stop what has started
        if cluster is not None:
            cluster.close()
        raise


_GROUP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def _workers_ignore_terminal_signals() -> Iterator[None]:
    """SIGINT and SIGHUP ignored while the local cluster starts its processes (workers, multiprocessing's resource
    tracker), which inherit that (an ignored signal stays ignored across exec; Python and asyncio then install
    no handler). A terminal's Ctrl-C or hang-up goes to the whole process group: each worker would stop with its
    own traceback, the resource tracker would die and be relaunched with warnings; this process stops them
    instead (``cluster.close()`` when it is interrupted, SIGTERM to each worker). The price: a Ctrl-C in the
    second or two while the cluster starts is ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in _GROUP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def _run_dask(fn, tasks, scheduler, workers) -> Iterator[tuple[int, Any]]:
    from distributed import as_completed

    client, cluster = _connect(scheduler, workers)
    try:
        n_threads = max(1, sum(client.nthreads().values()))
        window = IN_FLIGHT_PER_WORKER * n_threads
        # the first argument (the robot) is the same for every block: send it once
        shared = client.scatter(tasks[0][0], broadcast=True) if tasks else None
        pending: dict[int, Any] = {}
        ready: dict[int, Any] = {}
        futures = as_completed()
        key_of = {}
        nxt_submit, nxt_yield = 0, 0
        while nxt_yield < len(tasks):
            while nxt_submit < len(tasks) and len(pending) + len(ready) < window:
                fut = client.submit(fn, shared, *tasks[nxt_submit][1:], pure=False)
                key_of[fut.key] = nxt_submit
                pending[nxt_submit] = fut
                futures.add(fut)
                nxt_submit += 1
            if nxt_yield not in ready:
                fut = next(futures)
                i = key_of.pop(fut.key)
                ready[i] = fut.result()
                del pending[i]
                continue
            yield nxt_yield, ready.pop(nxt_yield)
            nxt_yield += 1
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
