"""Figures drawn in worker processes are the figures drawn here, byte for byte; a failure is raised as it would be
without workers, and no worker is left behind."""
from __future__ import annotations

import multiprocessing

import pytest

from cdpm_plan.report import figures, render
from helpers.report_synthetic import make_plan


class Boom(Exception):
    pass


def _fails(plan):
    raise Boom("drawing failed")


@pytest.fixture(scope="module")
def small_plan():
    return make_plan("cogiro_sim.yaml", "paper_sim.yaml", rate_hz=5.0)


def _tasks(plan):
    return [("top_view", figures.top_view, (plan,)), ("pose_velocity", figures.pose_velocity, (plan,)),
            ("cable_sag", figures.cable_sag, (plan, 3))]


@pytest.mark.skipif(render.default_processes(3) < 2, reason="needs fork and two CPUs")
def test_workers_draw_the_same_bytes_in_the_same_order(small_plan):
    serial = render.render_all(_tasks(small_plan), processes=1)
    parallel = render.render_all(_tasks(small_plan), processes=2)
    assert [len(p) > 1000 and p[:8] == b"\x89PNG\r\n\x1a\n" for p in parallel] == [True] * 3
    assert parallel == serial
    assert not multiprocessing.active_children()


def test_a_failing_figure_raises_its_own_error(small_plan):
    tasks = _tasks(small_plan)[:1] + [("bad", _fails, (small_plan,))]
    for n in (1, 2):
        with pytest.raises(Boom, match="drawing failed"):
            render.render_all(tasks, processes=n)
    assert not multiprocessing.active_children()


def test_default_processes_are_bounded():
    assert render.default_processes(0) == 1
    assert 1 <= render.default_processes(100) <= render.MAX_PROCESSES
    assert render.default_processes(1) == 1
    assert render.render_all([], processes=None) == []
