"""Where a campaign's runs execute: this process, local worker processes, or Dask.

Every executor calls the same ``run`` on plain-data tasks and hands each finished record to
``commit`` in this process, as it arrives; results never depend on the executor.
"""

from __future__ import annotations

import hashlib
import json
import logging
import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from typing import Any

from ..errors import UserError
from .records import RunRecord

#: How many times a broken process pool (a worker killed) is rebuilt before giving up.
POOL_RESTARTS = 2

Commit = Callable[[RunRecord], None]
RunFunction = Callable[[Any], RunRecord]


def run_serial(tasks: Sequence[Any], run: RunFunction, commit: Commit) -> None:
    """Run the tasks one after the other in this process."""
    for task in tasks:
        commit(run(task))


def run_pool(tasks: Sequence[Any], run: RunFunction, workers: int, commit: Commit) -> None:
    """Local processes (spawn start method); a pool broken by a killed worker is rebuilt."""
    remaining = {(t.algorithm, t.seed): t for t in tasks}
    context = multiprocessing.get_context("spawn")
    for attempt in range(POOL_RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=min(workers, len(remaining)), mp_context=context)
        try:
            pending: set[Future] = {pool.submit(run, t) for t in remaining.values()}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    record = fut.result()
                    remaining.pop((record.algorithm, record.seed), None)
                    commit(record)
            return
        except BrokenProcessPool:
            if attempt == POOL_RESTARTS:
                raise UserError(f"worker processes died {POOL_RESTARTS + 1} times; the"
                                f" finished runs are stored, run the same command again to"
                                f" resume") from None
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


def run_dask(tasks: Sequence[Any], run: RunFunction, address: str, workers: int,
             commit: Commit) -> None:
    """Runs as Dask tasks: on the scheduler at address, or an embedded quiet LocalCluster."""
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
            futures = [client.submit(run, t, key=f"uavplan-run-{t.algorithm}-{t.seed}-"
                                     f"{task_digest(t)}", pure=False) for t in tasks]
            for fut in as_completed(futures):
                commit(fut.result())
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def task_digest(task: Any) -> str:
    """Short hash of a (dataclass) task, so that Dask keys of different campaigns never collide."""
    return hashlib.sha256(json.dumps(asdict(task), sort_keys=True).encode()).hexdigest()[:12]
