"""What the ``odyssey-sim`` commands share: argument types, limits, preflight checks.

Everything here is light (no MuJoCo, Rerun, matplotlib or python-control import), so that
``odyssey-sim CMD --help`` stays fast and works without a usable OpenGL or matplotlib backend.
Controller names come from the registry (:func:`controller_names`) and every controller
option's bounds from its config's ``option()`` metadata (the config checks them,
:class:`odyssey_sim.interfaces.ControllerConfig`): neither is mirrored here. The default
physics step and the runner's step limit are written here as constants (their owners import
MuJoCo); ``tests/test_cli_help.py`` pins them to the simulator and the runner.

The ``MAX_*`` constants bound every size of a run or study a user can ask for, and are checked
before any work starts, with a message that names the flag and the limit: an absurd request is
refused in milliseconds instead of running for hours or eating the memory.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

from odyssey_sim import validation
from odyssey_sim.errors import InputError

#: ``odyssey_sim.plant.simulator.DEFAULT_TIMESTEP`` (s; pinned by a test).
DEFAULT_TIMESTEP = 0.002

#: Most physics steps of one run (``odyssey_sim.closed_loop.runner.MAX_STEPS``: the runner's
#: own limit, 4000 s at 2 ms; the CLI refuses earlier, naming the flags).
MAX_STEPS = 2_000_000
#: Most logged rows of one run (~37 floats a row: 2e6 rows ~ 0.6 GB).
MAX_LOG_ROWS = 2_000_000
#: Most physics steps of a whole study (sweep, robustness): ~1e9 steps is ~1 h on 2 cores.
MAX_STUDY_STEPS = 1_000_000_000
#: Longest physics step (s).
MAX_TIMESTEP_S = 1.0
#: Most Monte Carlo samples.
MAX_SAMPLES = 10_000
#: Most worker processes.
MAX_WORKERS = 256
#: Largest seed: inside numpy's 32-bit range, and round so the message shows it exactly.
MAX_SEED = 2**32 - 1  # numpy.random.default_rng takes any such seed


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows ``(default: X)`` after every option that has a default (not for flags that are
    off by default, nor when the help already states it)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        off = action.default is None or action.default is False  # (0 == False: not `in`)
        if off or action.default == argparse.SUPPRESS or "(default" in text:
            return text
        return super()._get_help_string(action) or text


class CLIParser(argparse.ArgumentParser):
    """argparse with the project's error contract: one line on stderr, exit status 2.

    argparse's own messages are ``argument --x: <reason>``; our argument types already word
    the reason with the flag (``--x must be ...``), so the prefix is dropped then. Every
    default is shown in the help (:class:`HelpFormatter`).
    """

    def __init__(self, *args, **kwargs) -> None:  # type: ignore[no-untyped-def]
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        head, sep, rest = message.partition(": ")
        if sep and head.startswith("argument ") and rest.startswith("-"):
            message = rest
        self.exit(2, f"odyssey-sim: error: {message}\n")


def number(
    flag: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> Callable[[str], float]:
    """argparse ``type``: a finite float in the interval, worded by
    :mod:`odyssey_sim.validation`."""

    def parse(text: str) -> float:
        try:
            value: object = float(text)
        except ValueError:
            value = text
        try:
            return validation.real_number(
                value, flag, low=low, high=high, low_open=low_open, high_open=high_open
            )
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = "number"
    return parse


def integer(flag: str, *, low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """argparse ``type``: an integer in ``[low, high]`` (one wording with :func:`number`)."""

    def parse(text: str) -> int:
        try:
            value: object = int(text)
        except ValueError:
            value = text
        try:
            return validation.integer(value, flag, low=low, high=high)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = "integer"
    return parse


def path_text(flag: str) -> Callable[[str], str]:
    """argparse ``type``: a non-empty path (an empty one would silently mean the default or
    the current folder)."""

    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{flag} must name a file or folder, got {text!r}")
        return text

    parse.__name__ = "path"
    return parse


def add_workers(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` (1 = serial in this process)."""
    parser.add_argument(
        "--workers",
        type=integer("--workers", low=1, high=MAX_WORKERS),
        help="worker processes; 1 runs serially (default: all cores)",
    )


def add_seed(parser: argparse.ArgumentParser, help_text: str) -> None:
    parser.add_argument(
        "--seed", type=integer("--seed", low=0, high=MAX_SEED), default=0, help=help_text
    )


def scenario_names() -> tuple[str, ...]:
    """Registered scenario names (the scenarios module is light: NumPy only)."""
    from odyssey_sim.closed_loop.scenarios import list_scenarios

    return tuple(list_scenarios())


def check_scenario(name: str, flag: str = "--scenario") -> None:
    """A registered scenario name, else InputError naming ``flag`` and the choices."""
    validation.choice(name, flag, scenario_names())


def scenario_or_vehicle_default(scenario: str | None, vehicle: Any) -> str:
    """``scenario`` checked, or when ``None`` the vehicle's own default scenario (a surface
    vessel's is ``surface-dp``): every command that runs a vehicle picks the same one."""
    if scenario is None:
        from odyssey_sim.vehicles.catalog import get_vehicle

        scenario = get_vehicle(vehicle).default_scenario
    check_scenario(scenario)
    return scenario


def controller_names() -> tuple[str, ...]:
    """The registered controller names (:data:`odyssey_sim.registry.CONTROLLERS`, light to
    import: it imports no controller)."""
    from odyssey_sim.registry import list_controllers

    return tuple(list_controllers())


def check_controller(name: str, flag: str = "--controller") -> None:
    """A registered controller name or a ``package.module:Class`` (checked by the registry when
    built), else InputError naming ``flag`` and the choices."""
    if ":" not in name:
        validation.choice(name, flag, controller_names())


def run_steps(duration: float, timestep: float, *, flags: str = "--duration") -> int:
    """Physics steps of one ``duration`` run at ``timestep``; InputError beyond
    :data:`MAX_STEPS`."""
    steps = duration / timestep
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise InputError(
            f"{flags} {duration:g} s at a {timestep:g} s physics step is {steps:.3g} steps; "
            f"the limit is {MAX_STEPS:.0e} steps per run",
            flags,
        )
    return max(1, int(round(steps)))


def study_steps(runs: int, steps_per_run: int, what: str) -> None:
    """InputError when a study's total physics steps exceed :data:`MAX_STUDY_STEPS`."""
    total = runs * steps_per_run
    if total > MAX_STUDY_STEPS:
        raise InputError(
            f"{what}: {runs} runs x {steps_per_run} steps = {total:.3g} physics steps; the "
            f"limit is {MAX_STUDY_STEPS:.0e} per command"
        )


def reword(exc: InputError, flags: dict[str, str]) -> InputError:
    """``exc`` worded with the CLI flag the user typed instead of the Python name.

    ``flags`` maps Python names (``n``, ``sweep_amplitude``) to flags (``--n``,
    ``--sweep-amplitude``). Uses the error's ``parameter`` when it has one, else a message that
    starts with one of the names (older code raises without ``parameter``).
    """
    if exc.parameter in flags:
        return exc.for_flag(flags[exc.parameter])
    text = str(exc)
    for name in sorted(flags, key=len, reverse=True):
        if text.startswith(name) and text[len(name) :].startswith((" must", " (", " is ")):
            return InputError(flags[name] + text[len(name) :], flags[name])
    return exc
