"""Every controller's options: one frozen dataclass per controller, the one place an option
is written.

The registry (:mod:`odyssey_sim.registry`), the command line's flags with their defaults and
help, ``describe()``, the recordings' properties and the Monte Carlo redesign on a perturbed
plant (``dataclasses.replace(config, vehicle=...)``) all derive from these fields. The module
is light (no python-control, no MuJoCo), so ``odyssey-sim --help`` can list every option
without importing the controllers themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from odyssey_sim.interfaces import DEFAULT_CONTROL_RATE_HZ, ControllerConfig, option
from odyssey_sim.linear.allocation import SOLVERS, TRUST_REGION_RAD
from odyssey_sim.linear.weights import DEFAULT_Q, DEFAULT_R

#: Longest cycle time Δt (s) a design accepts (its discretization overflows far beyond).
MAX_CYCLE_S = 100.0
#: Largest eq. 8 weight a, b (1/N^2): beyond it the Riccati equation loses precision.
MAX_WEIGHT = 1e6
#: Fastest control rate (Hz) a continuous-time controller may ask for.
MAX_CONTROL_RATE_HZ = 1e5
#: Bounds of a control rate (Hz): ``(0, MAX_CONTROL_RATE_HZ]``.
_RATE = {"low": 0.0, "low_open": True, "high": MAX_CONTROL_RATE_HZ}
#: Bounds of a magnitude that must be positive (a force limit, a width): ``(0, inf)``.
_POSITIVE = {"low": 0.0, "low_open": True}

# ---- direct-lqr, nonlinear-thruster ------------------------------------------------------------
SIGNUM_SHAPES = ("clip", "tanh")

# ---- split-zoh ---------------------------------------------------------------------------------
#: Fig. 4 state weight: Q_X = Q_Z = 1e4, Q_theta = 1e5, velocities 1e-4.
FIG4_Q: tuple[float, ...] = (1e4, 1e4, 1e5, 1e-4, 1e-4, 1e-4)
DESIGNS = ("exact", "quarter")
#: Most sub-intervals per cycle: a 1 s cycle at the 2 ms physics step holds 500 steps.
MAX_SUBINTERVALS = 1000
PHASES = ("centered", "start")
PENALTY_FORMS = ("literal", "printed")

# ---- dp-allocation -----------------------------------------------------------------------------
ALLOCATIONS = ("qp", "pinv")
#: Default control rate (Hz): DP practice runs allocation at 1-10 Hz full scale; 50 Hz keeps the
#: sampling far faster than either loop on these small vehicles.
DEFAULT_DP_RATE_HZ = 50.0


@dataclass(frozen=True)
class SplitZOHConfig(ControllerConfig):
    """Options of :class:`SplitZOH` (defaults: the paper's Fig. 4)."""

    # ---- vehicle-derived defaults (None = derived from the vehicle by the design) ----
    cycle: float | None = option(
        None,
        "cycle time Δt (s): one assembly turn (default 1.0 s, longer where a unit's rate "
        "limit cannot spin that fast)",
        low=0.0,
        low_open=True,
        high=MAX_CYCLE_S,
    )
    n: int = option(4, "sub-intervals (thrust levels) per cycle", low=1, high=MAX_SUBINTERVALS)
    Q: tuple[float, ...] | None = option(
        None, "state weight diagonal (default Fig. 4, Bryson off the vertical plane)", cli=False
    )
    a: float | None = option(
        None,
        "thrust-level weight a (1/N^2; default 1e-4, 1/F^2 off the vertical plane)",
        low=0.0,
        low_open=True,
        high=MAX_WEIGHT,
    )
    b: float | None = option(
        None,
        "thrust-change weight b (1/N^2; default 1e-2, = a off the vertical plane)",
        low=0.0,
        high=MAX_WEIGHT,
    )
    dofs: str | None = option(
        None,
        "held DOFs, comma-separated from X,Y,Z,phi,theta,psi, or 'all' (default the vehicle's)",
    )
    # ---- end of the vehicle-derived defaults ----
    design: str = option("exact", "design model", choices=DESIGNS)
    phase: str = option("centered", "azimuth phase at the sample instants", choices=PHASES)
    sweep_amplitude: float | None = option(
        None,
        "sweep ᾱ cos(2πt/Δt) of amplitude ᾱ (rad) instead of spinning",
        low=0.0,
        low_open=True,
        high=math.pi,
    )
    penalty_form: str = option("literal", "eq. 8 matrices", choices=PENALTY_FORMS)
    force_limit: float | None = option(
        None, "clip of each level (N; default: each unit's total)", **_POSITIVE
    )
    lag_compensation: bool = option(
        False, "lock the spin omega*tau behind the design azimuth (not in the paper)"
    )
    lag_in_design: bool = option(
        False, "thrust lag (a state) in the lifted design model (not in the paper)"
    )
    control_rate_hz: float = option(
        DEFAULT_CONTROL_RATE_HZ, "rate of the angle-reference stream of the sweep (Hz)", **_RATE
    )
    stagger: float | None = option(
        None, "azimuth phase between consecutive units (rad; default pi/k)"
    )
    phases: tuple[float, ...] | None = option(
        None, "each unit's azimuth phase offset (rad), overrides stagger", cli=False
    )


@dataclass(frozen=True)
class DPAllocationConfig(ControllerConfig):
    """Options of :class:`DPAllocation`."""

    allocation: str = option("qp", "thrust allocation", choices=ALLOCATIONS)
    solver: str = option("daqp", "QP solver of the constrained allocation", choices=SOLVERS)
    bandwidth_scale: float = option(
        1.0, "vessel-loop speed-up s (the input weight r / s^2)", **_POSITIVE
    )
    control_rate_hz: float = option(
        DEFAULT_DP_RATE_HZ, "vessel control and allocation rate (Hz)", **_RATE
    )
    Q: tuple[float, ...] | None = option(
        None, "vessel state weight diagonal (default Bryson)", cli=False
    )
    dofs: str | None = option(
        None,
        "held DOFs, comma-separated from X,Y,Z,phi,theta,psi, or 'all' (default the vehicle's)",
    )
    forbidden_sectors: tuple[tuple[str, float, float], ...] = option(
        (), "(unit, lo, hi) forbidden unit-angle sectors (rad, mod 2pi)", cli=False
    )
    trust_region: float = option(
        TRUST_REGION_RAD,
        "largest unit turn per allocation step (rad): where the QP's linearisation holds",
        low=0.0,
        low_open=True,
        high=math.pi,
    )
    sector_margin: float | None = option(
        None,
        "margin kept from each forbidden sector (rad; default: what the unit's servo can "
        "overrun, rate limit x velocity-servo time constant)",
        low=0.0,
        high=math.pi,
    )
    lag_phase_deg: float = option(
        30.0,
        "largest phase (deg) the thrusters' force lag T may cost at the vessel loop's "
        "bandwidth: the input weight is raised until every pole is within tan(phase)/T "
        "(LQR's 60 deg phase margin keeps 30 deg; 90 = no limit)",
        low=0.0,
        low_open=True,
        high=90.0,
    )
    integral: bool = option(
        False,
        "integral action: LQR with the integral of each held DOF's error as a state, against "
        "steady loads such as a current (off: the vessel LQR alone)",
    )
    integral_time: float | None = option(
        None,
        "integral time T_i (s): the integral state's Bryson maximum is the DOF's maximum held "
        "for T_i (default 10/omega_n, Fossen's PID rule K_i = omega_n K_p / 10, omega_n the "
        "slowest pole of the design without integral)",
        **_POSITIVE,
    )


@dataclass(frozen=True)
class DirectLQRConfig(ControllerConfig):
    """Options of :class:`DirectLQR`."""

    Q: tuple[float, ...] = option(
        DEFAULT_Q, "state weight diagonal (X, Z, theta, rates)", cli=False
    )
    R: tuple[float, ...] = option(DEFAULT_R, "input weight diagonal (1/N^2)", cli=False)
    force_limit: float | None = option(
        None,
        "magnitude limit of the commanded force (N; default: the units' total thrust)",
        **_POSITIVE,
    )
    control_rate_hz: float = option(DEFAULT_CONTROL_RATE_HZ, "control rate (Hz)", **_RATE)


@dataclass(frozen=True)
class NonlinearThrusterConfig(ControllerConfig):
    """Options of :class:`NonlinearThruster`."""

    cycle: float = option(
        1.0, "cycle time Δt (s); sets the slew rate 2π/Δt", low=0.0, low_open=True, high=MAX_CYCLE_S
    )
    width: float = option(0.05, "smoothed-signum width w (rad)", **_POSITIVE)
    signum: str = option("clip", "smoothed signum shape", choices=SIGNUM_SHAPES)
    Q: tuple[float, ...] = option(DEFAULT_Q, "state weight of the force LQR", cli=False)
    R: tuple[float, ...] = option(DEFAULT_R, "input weight of the force LQR", cli=False)
    force_limit: float | None = option(
        None, "thrust-level cap (N; default: the unit's total thrust)", **_POSITIVE
    )
    min_force: float = option(1e-6, "below this force magnitude (N) the unit holds still", low=0.0)
    control_rate_hz: float = option(DEFAULT_CONTROL_RATE_HZ, "control rate (Hz)", **_RATE)


@dataclass(frozen=True)
class TransitLQRConfig(ControllerConfig):
    """Options of :class:`TransitLQR` (depth and heading with the fins, REMUS 100)."""

    rpm: float | None = option(
        None,
        "shaft speed of the propellers (rpm; default their limit, REMUS 100's 1525)",
        **_POSITIVE,
    )
    depth_max: float = option(0.5, "Bryson maximum of the depth error (m)", **_POSITIVE)
    heading_max_deg: float = option(5.0, "Bryson maximum of the heading error (deg)", **_POSITIVE)
    depth_integral_max: float = option(
        5.0, "Bryson maximum of the depth error's integral (m s)", **_POSITIVE
    )
    heading_integral_max: float = option(
        0.5, "Bryson maximum of the heading error's integral (rad s)", **_POSITIVE
    )
    control_rate_hz: float = option(50.0, "control rate (Hz)", **_RATE)
