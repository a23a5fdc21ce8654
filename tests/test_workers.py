""":class:`dynid._util.workers.Workers`: calls shared out between this process and spawned workers.

The calls are builtins (``pow``, ``int``), so that the results are known exactly and the workers
need not import anything.
"""

from __future__ import annotations

import multiprocessing

import pytest

from dynid._util.workers import Workers


@pytest.mark.parametrize("jobs", [1, 3])
def test_results_and_reports_keep_the_order_of_the_calls(jobs):
    calls = [(k, 3) for k in range(12)]
    reported, before = [], []
    with Workers(jobs) as workers:
        out = workers.map(
            pow,
            calls,
            order=list(range(11, -1, -1)),
            before=lambda: before.append(len(reported)),
            on_result=lambda i, value: reported.append((i, value)),
        )
    assert out == [k**3 for k in range(12)]
    assert reported == list(enumerate(out))
    assert before == [0]  # once, before any result was reported
    assert multiprocessing.active_children() == []


def test_the_pool_serves_several_maps():
    with Workers(2) as workers:
        assert workers.map(pow, [(2, k) for k in range(5)]) == [1, 2, 4, 8, 16]
        assert workers.map(divmod, [(7, 2), (9, 4)]) == [(3, 1), (2, 1)]


def test_an_error_in_a_call_propagates_and_no_worker_survives():
    with pytest.raises(ValueError, match="invalid literal"), Workers(3) as workers:
        workers.map(int, [("1",), ("x",), ("3",)] * 4)
    assert multiprocessing.active_children() == []


def test_bad_arguments():
    with pytest.raises(ValueError, match="jobs"):
        Workers(0)
    with pytest.raises(ValueError, match="order"), Workers(2) as workers:
        workers.map(pow, [(1, 1), (2, 2)], order=[0, 0])
