"""Scenario registry, validation and reproducible measurement noise."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.scenarios import (
    SCENARIOS,
    MeasurementNoise,
    Scenario,
    get_scenario,
    list_scenarios,
)
from odyssey_sim.errors import InputError

DEG = math.pi / 180.0


def _make(**changes: object) -> Scenario:
    base: dict[str, object] = {
        "name": "t",
        "description": "test",
        "initial_state": (0.1, 0.2, 0.03, 0.0, 0.0, 0.0),
    }
    base.update(changes)
    return Scenario(**base)  # type: ignore[arg-type]


# ---- registry ---------------------------------------------------------------------------------
def test_registry_names_exact() -> None:
    assert list_scenarios() == [
        "default",
        "assembly-90",
        "current",
        "noisy",
        "surge-only",
        "pitch-only",
        "station-keeping",
        "surface-dp",
        "surface-dp-noisy",
        "rotating-disturbance",
        "ship-dp",
        "otter-hold",
        "transit",
    ]
    assert list(SCENARIOS) == list_scenarios()
    for name, sc in SCENARIOS.items():
        assert sc.name == name
        assert get_scenario(name) is sc


def test_default_offset_numbers() -> None:
    sc = get_scenario("default")
    np.testing.assert_array_equal(sc.x0, [0.3, 0.3, 5 * DEG, 0.0, 0.0, 0.0])
    # no forced angle: each unit starts on its controller's steady phase, else 0
    assert sc.initial_assembly_angle is None
    assert sc.unit_angles({"assembly": -0.785}) == {"assembly": -0.785}
    assert sc.unit_angles() == {}
    assert get_scenario("assembly-90").unit_angles({"assembly": -0.785}) == math.pi / 2
    assert sc.current == (0.0, 0.0)
    assert sc.noise_std == (0.0,) * 6
    assert not sc.has_noise
    assert sc.duration_s == 30.0


def test_theta0_is_nose_up_positive() -> None:
    # conventions: theta > 0 is nose-up; the paper-scale offset is +5 deg.
    assert get_scenario("default").initial_state[2] == pytest.approx(math.radians(5.0), abs=0)


@pytest.mark.parametrize(
    ("name", "x0", "alpha0", "current", "noisy"),
    [
        ("assembly-90", [0.3, 0.3, 5 * DEG, 0, 0, 0], math.pi / 2, (0.0, 0.0), False),
        ("current", [0.3, 0.3, 5 * DEG, 0, 0, 0], None, (0.10, 0.0), False),
        ("noisy", [0.3, 0.3, 5 * DEG, 0, 0, 0], None, (0.0, 0.0), True),
        ("surge-only", [0.3, 0, 0, 0, 0, 0], None, (0.0, 0.0), False),
        ("pitch-only", [0, 0, 5 * DEG, 0, 0, 0], None, (0.0, 0.0), False),
    ],
)
def test_named_scenarios(
    name: str, x0: list[float], alpha0: float | None, current: tuple[float, float], noisy: bool
) -> None:
    sc = get_scenario(name)
    np.testing.assert_array_equal(sc.x0, x0)
    assert sc.initial_assembly_angle == alpha0
    assert sc.current == current
    assert sc.has_noise is noisy
    assert sc.duration_s == 30.0


def test_noisy_std_values() -> None:
    std = get_scenario("noisy").noise_std
    np.testing.assert_allclose(std, [0.005, 0.005, 0.2 * DEG, 0.005, 0.005, 0.5 * DEG], rtol=1e-15)


def test_unknown_scenario_lists_known_names() -> None:
    with pytest.raises(InputError) as info:
        get_scenario("nope")
    msg = str(info.value)
    assert "'nope'" in msg
    for name in SCENARIOS:
        assert name in msg
    assert "\n" not in msg


def test_unknown_scenario_unhashable_is_input_error() -> None:
    with pytest.raises(InputError):
        get_scenario(["default"])  # type: ignore[arg-type]


# ---- validation --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"initial_state": (0.0,) * 5}, "initial_state"),
        ({"initial_state": (0.0, 0.0, math.nan, 0.0, 0.0, 0.0)}, "initial_state"),
        ({"initial_state": (0.0, math.inf, 0.0, 0.0, 0.0, 0.0)}, "initial_state"),
        ({"initial_state": "abcdef"}, "initial_state"),
        ({"initial_state": np.zeros((2, 3))}, "initial_state"),
        ({"initial_assembly_angle": math.nan}, "initial_assembly_angle"),
        ({"initial_assembly_angle": "0"}, "initial_assembly_angle"),
        ({"initial_assembly_angle": True}, "initial_assembly_angle"),
        ({"current": (0.1,)}, "current"),
        ({"current": (0.1, math.inf)}, "current"),
        ({"noise_std": (0.0,) * 7}, "noise_std"),
        ({"noise_std": (0.0, 0.0, -1e-3, 0.0, 0.0, 0.0)}, "noise_std"),
        ({"noise_std": (0.0, 0.0, math.nan, 0.0, 0.0, 0.0)}, "noise_std"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": -1.0}, "duration_s"),
        ({"duration_s": math.inf}, "duration_s"),
        ({"name": ""}, "name"),
        ({"name": 3}, "name"),
        ({"description": None}, "description"),
    ],
)
def test_validation_names_field(changes: dict[str, object], field: str) -> None:
    with pytest.raises(InputError, match=f"'{field}'"):
        _make(**changes)


def test_replace_revalidates() -> None:
    sc = get_scenario("default")
    with pytest.raises(InputError, match="'duration_s'"):
        sc.replace(duration_s=-5.0)
    longer = sc.replace(duration_s=60.0)
    assert longer.duration_s == 60.0
    assert longer.initial_state == sc.initial_state
    assert sc.duration_s == 30.0


def test_frozen_hashable_and_normalised() -> None:
    sc = _make(initial_state=np.array([1, 2, 3, 4, 5, 6]), duration_s=10)
    assert sc.initial_state == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    assert all(type(v) is float for v in sc.initial_state)
    assert type(sc.duration_s) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration_s = 5.0  # type: ignore[misc]
    assert hash(sc) == hash(_make(initial_state=(1, 2, 3, 4, 5, 6), duration_s=10.0))
    x0 = sc.x0
    x0[0] = 99.0
    assert sc.initial_state[0] == 1.0  # x0 is a copy


def test_describe_is_json() -> None:
    d = get_scenario("noisy").describe()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["initial_state"]["theta"] == pytest.approx(5 * DEG)
    assert back["noise_std"]["thetadot"] == pytest.approx(0.5 * DEG)
    assert back["current"] == {"X": 0.0, "Z": 0.0}


# ---- measurement noise -------------------------------------------------------------------------
def test_same_seed_bitwise_identical() -> None:
    sc = get_scenario("noisy")
    a = sc.noise_generator(1234)
    b = sc.noise_generator(1234)
    sa = np.array([a.sample() for _ in range(200)])
    sb = np.array([b.sample() for _ in range(200)])
    assert sa.tobytes() == sb.tobytes()


def test_different_seed_differs() -> None:
    sc = get_scenario("noisy")
    sa = sc.noise_generator(1).sample_many(50)
    sb = sc.noise_generator(2).sample_many(50)
    assert not np.any(sa == sb)


def test_noise_is_pcg64_default_rng_scaled() -> None:
    std = np.array(get_scenario("noisy").noise_std)
    gen = MeasurementNoise(std, 7)
    expected = std * np.random.default_rng(7).standard_normal((3, 6))
    got = np.array([gen.sample() for _ in range(3)])
    assert got.tobytes() == expected.tobytes()


def test_sample_many_equals_successive_samples() -> None:
    sc = get_scenario("noisy")
    one = sc.noise_generator(5)
    many = sc.noise_generator(5).sample_many(40)
    assert np.array([one.sample() for _ in range(40)]).tobytes() == many.tobytes()
    assert sc.noise_generator(5).sample_many(0).shape == (0, 6)


def test_noise_statistics_match_std() -> None:
    std = np.array(get_scenario("noisy").noise_std)
    s = MeasurementNoise(std, 0).sample_many(20000)
    # sample std within 3 % of the nominal (the standard error of a std estimate is ~0.5 %).
    np.testing.assert_allclose(s.std(axis=0), std, rtol=0.03)
    assert np.all(np.abs(s.mean(axis=0)) < 4 * std / math.sqrt(20000))


def test_zero_std_exact_zeros() -> None:
    gen = get_scenario("default").noise_generator(3)
    assert not gen.enabled
    s = gen.sample_many(100)
    assert s.tobytes() == np.zeros((100, 6)).tobytes()  # +0.0 exactly, no -0.0


def test_zero_channel_exact_zero_and_other_channels_unchanged() -> None:
    full = np.array(get_scenario("noisy").noise_std)
    partial = full.copy()
    partial[2] = 0.0
    a = MeasurementNoise(full, 11).sample_many(100)
    b = MeasurementNoise(partial, 11).sample_many(100)
    assert b[:, 2].tobytes() == np.zeros(100).tobytes()
    mask = np.arange(6) != 2
    assert a[:, mask].tobytes() == b[:, mask].tobytes()


def test_corrupt_adds_sample_without_mutating() -> None:
    sc = get_scenario("noisy")
    x = sc.x0
    x_copy = x.copy()
    y = sc.noise_generator(9).corrupt(x)
    np.testing.assert_array_equal(x, x_copy)
    np.testing.assert_array_equal(y, x + sc.noise_generator(9).sample())
    # zero noise leaves the state bitwise unchanged
    z = get_scenario("default").noise_generator(9).corrupt(x)
    assert z.tobytes() == x.tobytes()


@pytest.mark.parametrize("seed", [-1, 1.5, "1", None, True])
def test_bad_seed(seed: object) -> None:
    with pytest.raises(InputError, match="seed"):
        MeasurementNoise((0.0,) * 6, seed)  # type: ignore[arg-type]


def test_bad_noise_std_in_generator() -> None:
    with pytest.raises(InputError, match="'noise_std'"):
        MeasurementNoise((0.0, -1.0, 0.0, 0.0, 0.0, 0.0), 0)
    with pytest.raises(InputError, match="count"):
        MeasurementNoise((0.0,) * 6, 0).sample_many(-1)
