"""The trials on a Dask distributed cluster: imported only with `--scheduler`.

The job reaches each worker once, in a worker plugin (`JobPlugin.setup` readies the worker
as the local pool's initializer does, and again on any worker that joins later); each task
is then `trials.run_trial(seed)`. The scheduler reruns the task of a worker that dies on
another worker; a trial that kills worker after worker (Dask's `KilledWorker`) is stored
as failed, with that said.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from distributed import Client, KilledWorker, WorkerPlugin, as_completed

from rotcal.simulate import trials
from rotcal.simulate.trials import Job, TrialResult


class JobPlugin(WorkerPlugin):
    """Carries the job to each worker once, and readies the worker with it."""

    def __init__(self, job: Job) -> None:
        self.job = job

    def setup(self, worker: Any) -> None:
        trials.prepare(self.job)


def run(job: Job, seeds: Sequence[int], address: str,
        on_result: Callable[[TrialResult], None], digest: str) -> None:
    with Client(address) as client:  # type: ignore[no-untyped-call]
        client.register_plugin(JobPlugin(job), name=f"rotcal-simulate-{digest}")
        futures = [client.submit(trials.run_trial, seed, key=f"rotcal-trial-{digest}-{seed}",
                                 pure=False) for seed in seeds]
        by_key = dict(zip((f.key for f in futures), seeds, strict=True))
        try:
            for future in as_completed(futures):  # type: ignore[no-untyped-call]
                on_result(_result(future, by_key[future.key]))
        except BaseException:
            client.cancel([f for f in futures if not f.done()])
            raise


def _result(future: Any, seed: int) -> TrialResult:
    try:
        result: TrialResult = future.result()
    except KilledWorker as exc:
        return TrialResult(seed, False, 70, f"the trial's worker died each time it ran ({exc})")
    return result
