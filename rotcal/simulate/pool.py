"""Where the trials run: a pool of local worker processes, or a Dask distributed cluster.

Either way the job (program text, scene, configuration) goes to each worker once, when
the worker is readied (`trials.prepare`: the local pool's initializer, a Dask worker
plugin), and each trial is then one task carrying its seed alone. Results are handed to
`on_result` as they finish, in whatever order. A trial on a worker that dies is run again:
the local pool is rebuilt and given the trials it had not finished; Dask's scheduler moves
a dead worker's task to another worker itself.
"""

from __future__ import annotations

import hashlib
import json
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from itertools import islice

from rotcal.simulate import trials
from rotcal.simulate.trials import Job, TrialResult

OnResult = Callable[[TrialResult], None]
MAX_BROKEN_POOLS = 3  # pools lost without a trial finished, before the run gives up


class PoolError(Exception):
    """The trials could not be run; the message says why."""


def _ready_local_worker(job: Job) -> None:
    """A local worker: readied once. It is forked with the command's signal handlers, under
    which a signal would end its run as an aborted trial, stored as failed. Instead,
    Ctrl-C and the hang-up of a closed terminal, which reach the whole process group, are
    the parent's to handle (it stops handing out trials and keeps the finished ones) and
    are ignored here; SIGTERM ends the worker, and its trial runs again on resuming."""
    for name, handler in (("SIGINT", signal.SIG_IGN), ("SIGHUP", signal.SIG_IGN),
                          ("SIGTERM", signal.SIG_DFL)):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), handler)
    trials.prepare(job)


def run_local(job: Job, seeds: Sequence[int], workers: int, on_result: OnResult) -> None:
    """Every seed's trial on `workers` local processes."""
    remaining = set(seeds)
    broken = 0
    while remaining:
        finished_before = len(remaining)
        try:
            _one_pool(job, sorted(remaining), workers, on_result, remaining)
        except BrokenProcessPool:
            broken = broken + 1 if len(remaining) == finished_before else 1
            if broken >= MAX_BROKEN_POOLS:
                raise PoolError(f"worker processes died {broken} times in a row without a "
                                f"trial finished; {len(remaining)} trials not run") from None


def _one_pool(job: Job, seeds: list[int], workers: int, on_result: OnResult,
              remaining: set[int]) -> None:
    """The trials on one pool, `workers` of them under way at a time (no more, so that an
    interrupt waits for those only, and none is handed out twice)."""
    pool = ProcessPoolExecutor(workers, initializer=_ready_local_worker, initargs=(job,))
    queue = iter(seeds)
    open_: dict[Future[TrialResult], int] = {}  # handed out, its result not yet taken
    try:
        _hand_out(pool, queue, open_, workers)
        while open_:
            finished, _ = wait(open_, return_when=FIRST_COMPLETED)
            for future in finished:
                _take(future, open_, remaining, on_result)
            _hand_out(pool, queue, open_, workers)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        _keep_running(open_, remaining, on_result)
        raise
    finally:
        pool.shutdown(wait=True)


def _hand_out(pool: ProcessPoolExecutor, queue: Iterator[int],
              open_: dict[Future[TrialResult], int], workers: int) -> None:
    for seed in islice(queue, max(0, workers - len(open_))):
        open_[pool.submit(trials.run_trial, seed)] = seed


def _take(future: Future[TrialResult], open_: dict[Future[TrialResult], int],
          remaining: set[int], on_result: OnResult) -> None:
    """A finished trial's result to `on_result`. A trial that raised outside its run (a
    run's own errors are in its result) is a failed trial naming the exception; a lost
    worker raises BrokenProcessPool here, and its trial stays to run again."""
    seed = open_[future]
    try:
        result = future.result()
    except BrokenProcessPool:
        raise
    except Exception as exc:
        result = TrialResult(seed, False, 70, f"internal error in the trial "
                                              f"({type(exc).__name__}: {exc})")
    del open_[future]
    remaining.discard(seed)
    on_result(result)


def _keep_running(open_: dict[Future[TrialResult], int], remaining: set[int],
                  on_result: OnResult) -> None:
    """On an interrupt, or a worker lost: the trials finished, or under way on a live
    worker, are waited for and kept; those lost with the worker are left to rerun."""
    for future in list(open_):
        if future.cancelled():
            continue
        try:
            future.result()
        except BaseException:  # lost with its worker: it runs on resuming
            continue
        _take(future, open_, remaining, on_result)


def job_digest(job: Job) -> str:
    return hashlib.sha256(json.dumps(job.identity(), sort_keys=True).encode()).hexdigest()[:16]


def run_dask(job: Job, seeds: Sequence[int], address: str, on_result: OnResult) -> None:
    """Every seed's trial as a task on the Dask cluster whose scheduler is at `address`."""
    from rotcal.simulate import dask_cluster  # Dask only when asked for

    dask_cluster.run(job, seeds, address, on_result, job_digest(job))
