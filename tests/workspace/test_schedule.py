"""Where the workspace's blocks run by default: this process for small grids, the local cluster when the rest of
the grid's estimated CPU time repays the cluster's start (schedule.run_blocks, with an injected CPU clock)."""
from __future__ import annotations

import operator

import pytest

from cdpm_plan.workspace import schedule


class FakeCpu:
    """A CPU clock that advances `per_block_s` each time a block runs (read twice per block)."""

    def __init__(self, per_block_s: float) -> None:
        self.t, self.per_block_s, self.reads = 0.0, per_block_s, 0

    def __call__(self) -> float:
        self.reads += 1
        if self.reads % 2 == 0:
            self.t += self.per_block_s
        return self.t


@pytest.fixture
def dask_calls(monkeypatch):
    """Record _run_dask's calls and run its blocks in this process, in order."""
    calls = []

    def fake(fn, tasks, scheduler, workers, start=0):
        calls.append((scheduler, workers, start))
        for i in range(start, len(tasks)):
            yield i, fn(*tasks[i])

    monkeypatch.setattr(schedule, "_run_dask", fake)
    monkeypatch.setattr(schedule, "local_workers", lambda: 2)
    return calls


TASKS = [(3, i) for i in range(40)]
WANT = [(i, 3 * i) for i in range(40)]


def test_a_small_grid_stays_in_this_process(dask_calls):
    per_block = 0.9 * schedule.CLUSTER_MIN_CPU_S / (len(TASKS) - schedule.PROBE_BLOCKS)
    got = list(schedule.run_blocks(operator.mul, TASKS, cpu_clock=FakeCpu(per_block)))
    assert got == WANT
    assert dask_calls == []


def test_a_large_grid_goes_to_the_local_cluster_after_the_probe_blocks(dask_calls):
    per_block = 1.1 * schedule.CLUSTER_MIN_CPU_S / (len(TASKS) - schedule.PROBE_BLOCKS)
    got = list(schedule.run_blocks(operator.mul, TASKS, cpu_clock=FakeCpu(per_block)))
    assert got == WANT
    assert dask_calls == [(None, None, schedule.PROBE_BLOCKS)]


def test_explicit_choices_are_kept(dask_calls):
    huge = FakeCpu(1e6)
    assert list(schedule.run_blocks(operator.mul, TASKS, workers=1, cpu_clock=huge)) == WANT
    assert dask_calls == []
    assert list(schedule.run_blocks(operator.mul, TASKS, workers=2, cpu_clock=FakeCpu(0.0))) == WANT
    assert list(schedule.run_blocks(operator.mul, TASKS, scheduler="tcp://127.0.0.1:1", cpu_clock=FakeCpu(0.0))) \
        == WANT
    assert dask_calls == [(None, 2, 0), ("tcp://127.0.0.1:1", None, 0)]


def test_one_core_never_starts_a_cluster(dask_calls, monkeypatch):
    monkeypatch.setattr(schedule, "local_workers", lambda: 1)
    assert list(schedule.run_blocks(operator.mul, TASKS, cpu_clock=FakeCpu(1e6))) == WANT
    assert dask_calls == []


def test_grids_of_at_most_the_probe_blocks(dask_calls):
    for n in range(schedule.PROBE_BLOCKS + 2):
        assert list(schedule.run_blocks(operator.mul, TASKS[:n], cpu_clock=FakeCpu(1e6))) == WANT[:n]
    assert dask_calls == [(None, None, schedule.PROBE_BLOCKS)]    # only n = PROBE_BLOCKS + 1 has blocks left


@pytest.mark.slow
def test_the_real_local_cluster_takes_over_at_the_right_block(monkeypatch):
    """The cluster path from block PROBE_BLOCKS on, with real Dask worker processes on 127.0.0.1."""
    monkeypatch.setattr(schedule, "local_workers", lambda: 2)
    tasks = [(7, i) for i in range(9)]
    got = list(schedule.run_blocks(operator.mul, tasks, cpu_clock=FakeCpu(1e6)))
    assert got == [(i, 7 * i) for i in range(9)]
