"""parallel_map: same results as serial, in order; errors come back as the same type and
message; the progress bar (tqdm) prints one final line on a non-terminal stream."""

from __future__ import annotations

import io

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import ProgressBar, WorkerError, parallel_map


def _square(x: int) -> int:
    return x * x


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise InputError("x must be a finite number in (0, 3), got 3", "x")
    return x


def _die_on_two(x: int) -> int:
    import os

    if x == 2:
        os._exit(7)
    return x


def test_parallel_equals_serial_in_order():
    items = list(range(7))
    assert parallel_map(_square, items, workers=2, progress=False) == [x * x for x in items]
    assert parallel_map(_square, items, workers=1, progress=False) == [x * x for x in items]


def test_worker_error_comes_back_as_the_same_error():
    with pytest.raises(InputError) as info:
        parallel_map(_fail_on_three, range(6), workers=2, progress=False)
    assert str(info.value) == "x must be a finite number in (0, 3), got 3"
    assert info.value.parameter == "x"


def test_dead_worker_is_reported_not_waited_for():
    with pytest.raises(WorkerError, match="exit 7"):
        parallel_map(_die_on_two, range(5), workers=2, progress=False)


def test_progress_final_line_on_non_tty():
    stream = io.StringIO()
    assert parallel_map(_square, range(4), workers=1, label="jobs", stream=stream) == [0, 1, 4, 9]
    text = stream.getvalue()
    assert text.count("\n") == 1 and "\r" not in text
    assert text.startswith("jobs: 100%") and "4/4" in text


def test_progress_nothing_when_interrupted():
    stream = io.StringIO()
    bar = ProgressBar(4, "jobs", stream=stream)
    bar.update(1)
    bar.close(completed=False)
    assert stream.getvalue() == ""
