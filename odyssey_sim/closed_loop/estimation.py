"""What the controller sees: the true state (``truth``) or a Kalman estimate from the sensors.

The runner asks the estimator for the controller's :class:`~odyssey_sim.interfaces.Measurement`
at every controller call and tells it every command it applied. ``truth`` returns the plant's
state (plus the scenario's state noise, unchanged from before estimators existed). ``kalman``
reads the navigation suite (:mod:`odyssey_sim.closed_loop.sensors`) and runs
:class:`~odyssey_sim.linear.estimator.KalmanFilter` on the controller's own design model:

* a cyclic controller with a lifted model (``controller.lifted_model()`` → ``(Φ, Γ, widths)``,
  split-ZOH) is filtered once per cycle ``Δt`` at the sample instants ``t_k``, with the cycle's
  ``n`` commanded unit totals as ``u[k]``; between instants the controller gets the last
  estimate (its sub-interval calls do not use the state);
* any other controller is filtered at its own call period ``h`` on the ZOH of the hover model
  with the plant's first-order force lag on its two inputs (``ḟ = (u - f)/τ``, two more
  states: the controller's design neglects the lag, the filter need not, and without it the
  filter trusts a model that delivers force 68 ms early), ``u`` the commanded body force
  ``(u_U, u_V)``: an ideal
  wrench's ``(X, Z)``, or each unit's total thrust along ``(cos α, sin α)`` at the measured
  unit angle (a unit's axis point; the moment of a fixed thruster is out of the 3-DOF model).

The unit angles and rates are passed through from the drive encoders (taken as exact). The
filter's initial estimate is the true state plus one draw of each channel's noise (a starting
fix), with that covariance. The disturbance the filter assumes is a white body force of
``disturbance_std`` N per axis held per control sample (:data:`DEFAULT_DISTURBANCE_STD`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.closed_loop.sensors import NAV_SUITE, NavigationSensors, SensorSuite
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand
from odyssey_sim.linear.discretize import split_zoh, zoh
from odyssey_sim.linear.estimator import CHANNEL_ORDER, CHANNEL_ROWS, FilterModel, KalmanFilter
from odyssey_sim.linear.model import control_point, hover_linear_model, mass_matrix_3dof

ESTIMATORS: tuple[str, ...] = ("truth", "kalman")
#: [G] Body-force disturbance (N, 1 sigma per axis, held per control sample) the filter assumes
#: when none is given: it also stands for the unmodelled lag and drag of the plant.
DEFAULT_DISTURBANCE_STD = 5.0
#: [G] Model-error pitch moment (N m, 1 sigma, held per control sample) the filter adds to its
#: process noise: the quadratic drag, fin lift and (for a design without it) the thrust lag
#: act on pitch, which a body force at the CG alone never excites; without it the filter's
#: pitch variance collapses and it stops listening to the IMU. About the moment of 20 N on
#: the assembly's 0.1 m lever.
MODEL_MOMENT_STD = 2.0
#: Hold (s) the model-error levels above refer to: the 0.25 s sub-interval of the default
#: split-ZOH. A filter holding its noise for ``h`` uses ``std * sqrt(MODEL_HOLD_S / h)``: the
#: same white-noise power per second (a 2 ms hold of 2 N m would be ~nothing).
MODEL_HOLD_S = 0.25
#: Innovation columns of the trajectory: the channels' components in CHANNEL_ORDER.
INNOVATION_NAMES: tuple[str, ...] = tuple(
    f"{n}_{i}" for n in CHANNEL_ORDER for i in range(len(CHANNEL_ROWS[n]))
)


def disturbance_input(vehicle) -> np.ndarray:
    """``B_d`` (6×2): the hover model's input matrix of a body force ``(X, Z)`` at the CG."""
    return hover_linear_model(vehicle, point=(0.0, 0.0, 0.0)).B


def moment_input(vehicle) -> np.ndarray:
    """``B_m`` (6×1): the hover model's input column of a pitch moment (N m)."""
    m3 = mass_matrix_3dof(vehicle)
    b = np.zeros((6, 1))
    b[3:, 0] = np.linalg.solve(m3, [0.0, 0.0, 1.0])
    return b


def _model_noise(Phi_hold, q: int, moment_std: float) -> np.ndarray:
    """``σ_m² G_m G_mᵀ`` padded to the design state (q)."""
    Gm = np.vstack([Phi_hold, np.zeros((q - Phi_hold.shape[0], Phi_hold.shape[1]))])
    return moment_std**2 * Gm @ Gm.T


def lifted_model_of(controller: Controller) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(Φ, Γ, widths)`` of a controller designed on a lifted cycle model, else ``None``.

    ``controller.lifted_model()`` when it has one; otherwise a cyclic controller with ``Phi``,
    ``Gamma`` and ``n`` sub-intervals of a constant spin (split-ZOH) gives its even widths.
    """
    lifted = getattr(controller, "lifted_model", None)
    if callable(lifted):
        return lifted()
    Phi, Gamma = getattr(controller, "Phi", None), getattr(controller, "Gamma", None)
    n, cycle = getattr(controller, "n", None), controller.cycle_s
    if Phi is None or Gamma is None or n is None or cycle is None:
        return None
    if getattr(controller, "sweep_amplitude", None) is not None:
        return None  # the sweep is called at its control rate, not once per sub-interval
    return np.asarray(Phi), np.asarray(Gamma), np.full(int(n), float(cycle) / int(n))


def filter_model(
    controller: Controller, period: float, moment_std: float = MODEL_MOMENT_STD
) -> tuple[FilterModel, bool]:
    """The controller's design model as a :class:`FilterModel` (with the model-error moment
    noise ``moment_std``, N m), and whether it is lifted."""
    vehicle = controller.vehicle
    Bd = disturbance_input(vehicle)
    lifted = lifted_model_of(controller)
    if lifted is not None:
        Phi, Gamma, widths = lifted
        unit = vehicle.azimuth_units[0]
        A = hover_linear_model(vehicle, point=unit.axis_point).A
        _, Gw6 = split_zoh(A, [Bd] * len(widths), widths)
        Gw = np.vstack([Gw6, np.zeros((Phi.shape[0] - 6, Gw6.shape[1]))])
        _, Gm = split_zoh(A, [moment_input(vehicle)] * len(widths), widths)
        Qm = _model_noise(Gm, Phi.shape[0], moment_std)
        return FilterModel(Phi, Gamma, Gw, float(np.sum(widths)), Qm), True
    point = control_point(vehicle)
    m = hover_linear_model(vehicle, point=point)
    tau = _force_lag(controller)
    scale = math.sqrt(MODEL_HOLD_S / float(period))
    # model error of a continuous filter: the moment and a force of DEFAULT_DISTURBANCE_STD,
    # both at the power of the 0.25 s hold (the held disturbance itself is too weak at 2 ms)
    moment_std = moment_std * scale
    force_std = DEFAULT_DISTURBANCE_STD * scale
    if tau <= 0.0:
        Phi, Gamma = zoh(m.A, m.B, period)
        _, Gw = zoh(m.A, Bd, period)
        _, Gm = zoh(m.A, moment_input(vehicle), period)
        Qm = _model_noise(Gm, 6, moment_std) + _model_noise(Gw, 6, force_std)
        return FilterModel(Phi, Gamma, Gw, float(period), Qm), False
    # the plant's first-order force lag on (u_U, u_V): states f (2), f' = (u - f) / tau
    A = np.zeros((8, 8))
    A[:6, :6] = m.A
    A[:6, 6:] = m.B
    A[6:, 6:] = -np.eye(2) / tau
    B = np.zeros((8, 2))
    B[6:, :] = np.eye(2) / tau
    Phi, Gamma = zoh(A, B, period)
    _, Gw = zoh(A, np.vstack([Bd, np.zeros((2, 2))]), period)
    _, Gm = zoh(A, np.vstack([moment_input(vehicle), np.zeros((2, 1))]), period)
    Qm = _model_noise(Gm, 8, moment_std) + _model_noise(Gw, 8, force_std)
    return FilterModel(Phi, Gamma, Gw, float(period), Qm), False


def _force_lag(controller: Controller) -> float:
    """The force lag (s) of what a continuous controller commands: the ideal wrench's, else
    the first unit thruster's (0: none)."""
    vehicle = controller.vehicle
    if controller.uses_ideal_wrench and vehicle.ideal_wrench is not None:
        return float(vehicle.ideal_wrench.time_constant)
    for unit in vehicle.azimuth_units:
        return float(unit.thrusters[0].time_constant)
    return 0.0


@dataclass
class EstimateLog:
    """Per filter instant: time (s), estimate (paper state), its std, innovations (NaN where a
    channel delivered nothing), columns :data:`INNOVATION_NAMES`."""

    t: list[float] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)
    std: list[np.ndarray] = field(default_factory=list)
    innovation: list[np.ndarray] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        n = len(self.t)
        return {
            "t": np.array(self.t),
            "state": np.array(self.state).reshape(n, 6),
            "std": np.array(self.std).reshape(n, 6),
            "innovation": np.array(self.innovation).reshape(n, len(INNOVATION_NAMES)),
        }


class TruthEstimator:
    """The true state (plus the scenario's state noise, if any): the historical behaviour."""

    name = "truth"

    def __init__(self, noise=None) -> None:
        self.noise = noise
        self.log = None

    def measure(self, sim) -> Measurement:
        m = sim.measurement()
        if self.noise is not None:
            m = Measurement(m.t, m.state + self.noise.sample(), m.unit_angles, m.unit_rates)
        return m

    def command(self, cmd: PlantCommand, unit_angles: Mapping[str, float]) -> None:
        """Truth needs no input."""

    def trajectory_fields(self) -> dict[str, np.ndarray]:
        """Nothing to add to the trajectory."""
        return {}


class KalmanEstimator:
    """The Kalman filter between the sensors and the controller (module docstring)."""

    name = "kalman"

    def __init__(
        self,
        controller: Controller,
        model,
        period: float,
        *,
        seed: int = 0,
        suite: SensorSuite = NAV_SUITE,
        disturbance_std: float = DEFAULT_DISTURBANCE_STD,
    ) -> None:
        self.controller = controller
        self.sensors = NavigationSensors(model, suite, seed)
        self.suite = suite
        self.fmodel, self.lifted = filter_model(controller, period)
        self.disturbance_std = float(disturbance_std)
        self.std = {n: suite.channel(n).std for n in CHANNEL_ORDER}
        self._init_rng = np.random.default_rng([int(seed), 7])
        unit = controller.vehicle.azimuth_units
        self._units = tuple(u.name for u in unit)
        self.filter: KalmanFilter | None = None
        self._inputs: list[float] = []
        self._force = np.zeros(2)
        self._next_t = 0.0
        self._estimate = np.zeros(6)
        self.log = EstimateLog()

    # ---- the runner's interface -----------------------------------------------------------
    def measure(self, sim) -> Measurement:
        """The estimate at ``sim``'s time (a filter step when an instant is due)."""
        t = sim.time
        if self.filter is None:
            self._start(sim)
        elif t + 0.5 * sim.dt >= self._next_t:
            reading = self.sensors.read_current(sim.model, sim.data)
            self.filter.predict(self._input())
            self.filter.update(reading.values, clone=reading.usbl_triggered)
            self._record(t)
            self._next_t += self.fmodel.period
        return Measurement(
            t=t,
            state=self.filter.state,
            unit_angles=sim.unit_angles(),
            unit_rates=sim.unit_rates(),
        )

    def command(self, cmd: PlantCommand, unit_angles: Mapping[str, float]) -> None:
        """Record the input the filter predicts with (``unit_angles`` in rad, at the command)."""
        if self.lifted:
            self._inputs.append(sum(sum(u.thrust) for u in cmd.units.values()))
            return
        if cmd.ideal_wrench is not None:
            self._force = np.array([cmd.ideal_wrench[0], cmd.ideal_wrench[2]], dtype=float)
            return
        force = np.zeros(2)
        for name, uc in cmd.units.items():
            a = float(unit_angles[name])
            force += sum(uc.thrust) * np.array([math.cos(a), math.sin(a)])
        self._force = force

    def trajectory_fields(self) -> dict[str, np.ndarray]:
        """The :class:`~odyssey_sim.closed_loop.trajectory.Trajectory` estimator fields."""
        a = self.log.arrays()
        return {
            "estimate_t": a["t"],
            "estimate": a["state"],
            "estimate_std": a["std"],
            "innovation": a["innovation"],
        }

    # ---- internals -------------------------------------------------------------------------
    def _input(self) -> np.ndarray:
        if not self.lifted:
            return self._force
        n = self.fmodel.Gamma.shape[1]
        u = np.zeros(n)
        got = self._inputs[-n:]
        u[: len(got)] = got
        self._inputs = []
        return u

    def _start(self, sim) -> None:
        reading = self.sensors.read_current(sim.model, sim.data)
        x = sim.paper_state()
        std0 = np.zeros(6)
        for n, rows in CHANNEL_ROWS.items():
            for r in rows:
                std0[r] = max(std0[r], self.std[n])
        q = self.fmodel.q
        s0 = np.zeros(q)
        s0[:6] = x + std0 * self._init_rng.standard_normal(6)
        P0 = np.zeros((q, q))
        P0[:6, :6] = np.diag(std0**2)
        self.filter = KalmanFilter(self.fmodel, self.disturbance_std, self.std, s0, P0)
        # the starting fix stands for this instant's readings; the USBL triggered now is cloned
        self.filter.update({}, clone=reading.usbl_triggered)
        self._record(sim.time)
        self._next_t = sim.time + self.fmodel.period

    def _record(self, t: float) -> None:
        f = self.filter
        nu = np.full(len(INNOVATION_NAMES), np.nan)
        i = 0
        for n in CHANNEL_ORDER:
            k = len(CHANNEL_ROWS[n])
            if n in f.innovation:
                nu[i : i + k] = f.innovation[n]
            i += k
        self.log.t.append(float(t))
        self.log.state.append(f.state)
        self.log.std.append(f.state_std)
        self.log.innovation.append(nu)


def make_estimator(
    name: str,
    controller: Controller,
    model,
    period: float,
    *,
    seed: int = 0,
    noise=None,
    suite: SensorSuite = NAV_SUITE,
    disturbance_std: float = DEFAULT_DISTURBANCE_STD,
):
    """``truth`` (with the scenario's state ``noise``) or ``kalman`` for ``controller``."""
    if name == "truth":
        return TruthEstimator(noise)
    if name == "kalman":
        return KalmanEstimator(
            controller, model, period, seed=seed, suite=suite, disturbance_std=disturbance_std
        )
    raise InputError(f"estimator must be one of {ESTIMATORS}, got {name!r}", "estimator")
