"""The one input-check module: wording, ranges, and errors that survive a process boundary."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.validation import finite_matrix, integer, real_number


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: real_number(math.nan, "x", low=0.0, low_open=True),
            "x must be a finite number in (0, inf), got nan",
        ),
        (
            lambda: real_number(5.0, "x", low=0.0, high=1.0),
            "x must be a finite number in [0, 1], got 5.0",
        ),
        (lambda: real_number("1", "x"), "x must be a finite number in (-inf, inf), got '1'"),
        (
            lambda: integer(-1, "seed", low=0, high=2**32 - 1),
            "seed must be an integer in [0, 4294967295], got -1",
        ),
        (lambda: integer(2.0, "n", low=1), "n must be an integer in [1, inf), got 2.0"),
        (
            lambda: finite_matrix([[1.0, math.inf]], "A"),
            "A must be a finite real matrix, got NaN or inf entries",
        ),
    ],
)
def test_one_wording(call, message):
    with pytest.raises(InputError) as info:
        call()
    assert str(info.value) == message
    assert str(info.value).startswith(info.value.parameter)


def test_integral_float_only_when_allowed():
    assert integer(4.0, "n", low=1, allow_integral_float=True) == 4
    with pytest.raises(InputError):
        integer(4.5, "n", low=1, allow_integral_float=True)
    assert real_number(np.float32(0.5), "x") == 0.5


def test_error_keeps_its_parameter_across_pickling():
    """Worker processes send errors back pickled; the CLI re-words them by ``parameter``."""
    err = pickle.loads(pickle.dumps(InputError("n must be an integer", "n")))
    assert err.parameter == "n" and str(err.for_flag("--n")) == "--n must be an integer"
