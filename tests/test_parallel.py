"""parallel_map: same results as serial, in order; progress bar text."""

from __future__ import annotations

import io

from odyssey_sim.studies.parallel import Progress, parallel_map


def _square(x: int) -> int:
    return x * x


def test_parallel_equals_serial_in_order():
    items = list(range(7))
    assert parallel_map(_square, items, workers=2, progress=False) == [x * x for x in items]
    assert parallel_map(_square, items, workers=1, progress=False) == [x * x for x in items]


def test_progress_final_line_on_non_tty():
    stream = io.StringIO()
    bar = Progress(4, "jobs", stream)
    for _ in range(4):
        bar.advance()
    bar.close()
    text = stream.getvalue()
    assert text.count("\n") == 1
    assert "[" + "#" * 30 + "] 4/4 jobs" in text
