"""The pools: every trial once, a dead worker's trial run again (locally and on Dask), an
interrupt keeping what finished. The trials here are stand-ins (forked local workers run
this module's functions; Dask's are sent them by reference); tests/cli/test_cli_simulate.py
runs real ones."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from rotcal.shutdown import handling_signals
from rotcal.simulate import pool, trials
from rotcal.simulate.trials import Job, TrialResult

JOB = Job("p", "p.mprog", {"p.mprog": ""}, "", "s.toml", (), 1, {})


def _trial(seed: int) -> TrialResult:
    """Seed 3's first run kills its worker (a marker file says it happened)."""
    marker = Path(os.environ["ROTCAL_TEST_MARKER"])
    if seed == 3 and not marker.exists():
        marker.write_text("died", "utf-8")
        os._exit(1)
    return TrialResult(seed, True, 0, values={"v": float(seed)}, wall_s=os.getpid())


@pytest.fixture
def stand_in(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    marker = tmp_path / "died"
    monkeypatch.setenv("ROTCAL_TEST_MARKER", str(marker))
    monkeypatch.setattr(trials, "run_trial", _trial)
    monkeypatch.setattr(trials, "prepare", lambda job: None)
    return marker


def test_a_dead_worker_s_trial_runs_again(stand_in: Path) -> None:
    got: list[TrialResult] = []
    pool.run_local(JOB, range(1, 7), 2, got.append)
    assert stand_in.exists()  # a worker did die
    assert sorted(r.seed for r in got) == [1, 2, 3, 4, 5, 6]  # each once


def test_an_interrupt_keeps_the_finished_trials(stand_in: Path) -> None:
    stand_in.write_text("no deaths here", "utf-8")
    got: list[TrialResult] = []

    def interrupt_after_two(result: TrialResult) -> None:
        got.append(result)
        if len(got) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pool.run_local(JOB, range(1, 41), 2, interrupt_after_two)
    seeds = [r.seed for r in got]
    assert len(seeds) == len(set(seeds)) and 2 <= len(seeds) < 40  # pending ones not run


def _signals_trial(seed: int) -> TrialResult:
    """Reports how the worker takes SIGTERM and SIGINT."""
    return TrialResult(seed, True, 0, values={
        "term_ends_it": float(signal.getsignal(signal.SIGTERM) == signal.SIG_DFL),
        "int_ignored": float(signal.getsignal(signal.SIGINT) == signal.SIG_IGN)})


def test_a_signal_never_ends_a_worker_s_trial_as_failed(monkeypatch: pytest.MonkeyPatch) -> None:
    """The workers fork from the command, whose handlers would turn a signal into an
    aborted run (a failed trial stored): a worker ignores SIGINT and dies of SIGTERM."""
    monkeypatch.setattr(trials, "run_trial", _signals_trial)
    monkeypatch.setattr(trials, "prepare", lambda job: None)
    got: list[TrialResult] = []
    with handling_signals():
        pool.run_local(JOB, [1], 1, got.append)
    assert got[0].values == {"term_ends_it": 1.0, "int_ignored": 1.0}


def _raising_trial(seed: int) -> TrialResult:
    if seed == 2:
        raise ValueError("a bug outside the run")
    return TrialResult(seed, True, 0)


def test_a_trial_that_raises_is_a_failed_trial(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(trials, "run_trial", _raising_trial)
    monkeypatch.setattr(trials, "prepare", lambda job: None)
    got: list[TrialResult] = []
    pool.run_local(JOB, [1, 2, 3], 2, got.append)
    by_seed = {r.seed: r for r in got}
    assert sorted(by_seed) == [1, 2, 3] and by_seed[1].ok and by_seed[3].ok
    assert not by_seed[2].ok and by_seed[2].exit_code == 70
    assert by_seed[2].error == "internal error in the trial (ValueError: a bug outside the run)"
