"""Where a campaign's runs execute: this process, local worker processes, or Dask.

Every executor calls the same ``run`` on plain-data tasks and hands each finished record to
``commit`` in this process, as it arrives; results never depend on the executor. The task
iterator may yield None while tasks are running: nothing more can start until one is committed
(the fleet's flights wait for the earlier flights they may meet).
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from typing import Any

from ..errors import UserError
from .records import RunRecord

#: How many times a broken process pool (a worker killed) is rebuilt before giving up.
POOL_RESTARTS = 2
#: Tasks handed to the executor per worker at a time.
IN_FLIGHT = 2
#: How often (seconds) a pool worker checks that its parent is alive.
PARENT_POLL_S = 0.5

Commit = Callable[[RunRecord], None]
RunFunction = Callable[[Any], RunRecord]


def run_serial(tasks: Iterable[Any], run: RunFunction, commit: Commit) -> None:
    """Run the tasks one after the other in this process."""
    for task in tasks:
        commit(run(task))


def watch_parent(parent: int) -> None:
    """Pool initializer: a daemon thread ends this worker within PARENT_POLL_S seconds of its
    parent's death (the worker is then re-parented), so a `compare` killed with SIGKILL leaves
    no orphan computing runs nobody will store."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="uavplan-parent-watch", daemon=True).start()


def run_pool(tasks: Iterable[Any], run: RunFunction, workers: int, commit: Commit,
             start_method: str = "spawn") -> None:
    """Local processes (spawn start method by default: fresh interpreters), fed from the task
    iterator a few at a time (at most IN_FLIGHT per worker), so memory does not grow with the
    number of runs; a pool broken by a killed worker is rebuilt and the runs it held are run
    again."""
    todo = iter(tasks)
    retry: list[Any] = []
    context = multiprocessing.get_context(start_method)
    for attempt in range(POOL_RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                   initializer=watch_parent, initargs=(os.getpid(),))
        inflight: dict[Future, Any] = {}
        try:
            _feed(pool, inflight, retry, todo, run, IN_FLIGHT * workers)
            while inflight:
                finished, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for fut in finished:
                    record = fut.result()
                    del inflight[fut]
                    commit(record)
                _feed(pool, inflight, retry, todo, run, IN_FLIGHT * workers)
            return
        except BrokenProcessPool:
            retry.extend(inflight.values())  # a run stored twice is ignored by the store
            if attempt == POOL_RESTARTS:
                raise UserError(f"worker processes died {POOL_RESTARTS + 1} times; the"
                                f" finished runs are stored, run the same command again to"
                                f" resume") from None
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


def _feed(pool: ProcessPoolExecutor, inflight: dict[Future, Any], retry: list[Any],
          todo: Iterator[Any], run: RunFunction, limit: int) -> None:
    """Submit tasks (those to run again first) until limit are in flight or none are left."""
    while len(inflight) < limit:
        task = retry.pop() if retry else next(todo, None)
        if task is None:
            return
        inflight[pool.submit(run, task)] = task


def campaign_run_name(task: Any) -> str:
    """A campaign run's name in Dask keys: its algorithm and seed."""
    return f"run-{task.algorithm}-{task.seed}"


def run_dask(tasks: Iterable[Any], run: RunFunction, address: str, workers: int,
             commit: Commit, name: Callable[[Any], str] = campaign_run_name) -> None:
    """Runs as Dask tasks: on the scheduler at address, or an embedded quiet LocalCluster;
    submitted a few at a time (IN_FLIGHT per worker) from the task iterator; ``name(task)``
    begins each task's Dask key."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise UserError(f"--dask needs dask.distributed (pip install 'uavplan[dask]'): {exc}"
                        ) from None
    cluster = None
    try:
        if address:
            try:
                client = Client(address, timeout="15s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise UserError(f"--dask: cannot connect to the scheduler at {address}: {exc}"
                                ) from None
        else:
            cluster = LocalCluster(n_workers=workers if workers > 1 else 2, threads_per_worker=1,
                                   processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
        try:
            todo = iter(tasks)

            window = IN_FLIGHT * max(workers, 2)
            running = as_completed()

            def refill() -> None:
                while running.count() < window:
                    task = next(todo, None)
                    if task is None:
                        return
                    running.add(client.submit(run, task, pure=False,
                                              key=f"uavplan-{name(task)}-{task_digest(task)}"))

            refill()
            for fut in running:
                commit(fut.result())
                refill()
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def task_digest(task: Any) -> str:
    """Short hash of a (dataclass) task, so that Dask keys of different campaigns never collide."""
    return hashlib.sha256(json.dumps(asdict(task), sort_keys=True).encode()).hexdigest()[:12]
