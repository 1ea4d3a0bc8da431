"""What the controller sees: the true state (``truth``) or a Kalman estimate from the sensors.

The runner asks the estimator for the controller's :class:`~odyssey_sim.interfaces.Measurement`
at every controller call, lets it observe the plant at every sensor sample epoch between calls
(:attr:`KalmanEstimator.next_due`, :meth:`KalmanEstimator.observe`) and tells it every command
it applied. ``truth`` returns the plant's state (plus the scenario's state noise, unchanged from
before estimators existed). ``kalman`` reads the navigation suite
(:mod:`odyssey_sim.closed_loop.sensors`) and runs
:class:`~odyssey_sim.linear.estimator.MultiRateKalmanFilter` on the plant's linear model
(:func:`plant_model`):

* every sample of every channel is used at its own instant (attitude and rate at 100 Hz,
  depth at 10 Hz, DVL at 5 Hz, the USBL fix 0.3 s after its 1 Hz trigger, through a cloned
  position); between events the filter predicts exactly (one block exponential per sub-step,
  :class:`~odyssey_sim.linear.estimator.SubstepMaps`) with the commanded levels held, each
  unit's thrust along its *measured* angle (drive encoders, taken as exact) turning at the
  commanded rate, and the thrusters' first-order force lag as a state (the plant's lag: on
  unless the run turns it off) — whatever the controller's design assumes;
* the controller gets the estimate at its call: for split-ZOH the estimate at each cycle
  boundary has used every sample of the cycle.

Model (:func:`plant_model`): the vertical-plane hover model of the controller's vehicle
(:func:`~odyssey_sim.linear.lifted.held_model`, each unit at its axis point), one input channel
per azimuth unit (its total thrust), per fixed thruster acting on the plane, or per axis
``(X, Z)`` of an ideal wrench (at :func:`~odyssey_sim.linear.model.control_point`); a body-force
disturbance ``(X, Z)`` at the CG of ``disturbance_std`` N per axis, drawn afresh at every
command and held (:data:`DEFAULT_DISTURBANCE_STD`); a white model-error pitch moment of the
power of :data:`MODEL_MOMENT_STD` held :data:`MODEL_HOLD_S` (intensity
``MODEL_MOMENT_STD² · MODEL_HOLD_S`` N² m² s). The filter's initial estimate is the true state
plus one draw of each channel's noise (a starting fix), with that covariance; the lag states
start at the plant's zero thrust.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.closed_loop.sensors import NAV_SUITE, TIME_TOL, NavigationSensors, SensorSuite
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand
from odyssey_sim.linear.estimator import (
    CHANNEL_ORDER,
    CHANNEL_ROWS,
    InputChannel,
    MultiRateKalmanFilter,
    PlantModel,
    SubstepMaps,
)
from odyssey_sim.linear.model import control_point, hover_linear_model, mass_matrix_3dof

ESTIMATORS: tuple[str, ...] = ("truth", "kalman")
#: [G] Body-force disturbance (N, 1 sigma per axis, held per controller command) the filter
#: assumes when none is given (the noise study's default disturbance).
DEFAULT_DISTURBANCE_STD = 5.0
#: [G] Model-error pitch moment (N m, 1 sigma at a :data:`MODEL_HOLD_S` hold): the quadratic
#: drag, fin lift and damping act on pitch, which a body force at the CG alone never excites.
#: About the moment of 20 N on the assembly's 0.1 m lever.
MODEL_MOMENT_STD = 2.0
#: Hold (s) the model-error level above refers to; the filter uses white noise of the same
#: power, intensity ``MODEL_MOMENT_STD² · MODEL_HOLD_S`` (N² m² s).
MODEL_HOLD_S = 0.25
#: The DOFs the navigation suite measures (the paper state's).
VERTICAL_PLANE: tuple[str, ...] = ("X", "Z", "theta")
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


@dataclass(frozen=True)
class ChannelKey:
    """Where input channel ``i`` of :func:`plant_model` reads its level: ``kind`` ``"unit"``
    (a unit's total thrust, along its measured angle), ``"fixed"`` (a fixed thruster) or
    ``"ideal"`` (ideal-wrench component ``index``)."""

    kind: str
    name: str
    index: int = 0


def plant_model(
    controller: Controller,
    *,
    thrust_lag: bool = True,
    moment_std: float = MODEL_MOMENT_STD,
) -> tuple[PlantModel, tuple[ChannelKey, ...]]:
    """The filter's :class:`PlantModel` of ``controller``'s vehicle and what each input channel
    reads (module docstring). Raises :class:`InputError` for a controller holding DOFs other
    than the vertical plane the navigation suite measures."""
    from odyssey_sim.linear.lifted import held_model

    vehicle = controller.vehicle
    held = tuple(getattr(controller, "held_dofs", vehicle.held_dofs))
    if held != VERTICAL_PLANE:
        raise InputError(
            f"estimator kalman: the navigation suite measures {', '.join(VERTICAL_PLANE)}; "
            f"controller {controller.name!r} holds {', '.join(held)} on {vehicle.name!r}",
            "estimator",
        )
    hm = held_model(vehicle, VERTICAL_PLANE)
    channels: list[InputChannel] = []
    keys: list[ChannelKey] = []
    if controller.uses_ideal_wrench and vehicle.ideal_wrench is not None:
        B = hover_linear_model(vehicle, point=control_point(vehicle)).B
        tau = float(vehicle.ideal_wrench.time_constant) if thrust_lag else 0.0
        for j, index in enumerate((0, 2)):
            channels.append(InputChannel(B[:, j].copy(), np.zeros(6), tau))
            keys.append(ChannelKey("ideal", "ideal", index))
    else:
        for unit, cols in zip(vehicle.azimuth_units, hm.units, strict=True):
            if np.abs(cols.B0).max() > 1e-12 * max(1.0, np.abs(cols.Bc).max()):
                raise InputError(
                    f"estimator kalman: unit {unit.name!r} pushes along its axis", "estimator"
                )
            tau = float(unit.thrusters[0].time_constant) if thrust_lag else 0.0
            channels.append(InputChannel(cols.Bc.copy(), cols.Bs.copy(), tau))
            keys.append(ChannelKey("unit", unit.name))
        by_name = {t.name: t for t in vehicle.fixed_thrusters}
        for j, name in enumerate(hm.fixed_names):
            tau = float(by_name[name].time_constant) if thrust_lag else 0.0
            channels.append(InputChannel(hm.fixed[:, j].copy(), np.zeros(6), tau))
            keys.append(ChannelKey("fixed", name))
    Bd = disturbance_input(vehicle)
    Bn = moment_input(vehicle)
    Wn = np.array([[float(moment_std) ** 2 * MODEL_HOLD_S]])
    return PlantModel(hm.A, tuple(channels), Bd, Bn, Wn), tuple(keys)


def command_levels(cmd: PlantCommand, keys: tuple[ChannelKey, ...]) -> np.ndarray:
    """Each channel's commanded level (N) in ``cmd``."""
    out = np.zeros(len(keys))
    for i, k in enumerate(keys):
        if k.kind == "unit":
            uc = cmd.units.get(k.name)
            out[i] = 0.0 if uc is None else float(sum(uc.thrust))
        elif k.kind == "fixed":
            out[i] = float(cmd.fixed.get(k.name, 0.0))
        elif cmd.ideal_wrench is not None:
            out[i] = float(cmd.ideal_wrench[k.index])
    return out


def command_rates(cmd: PlantCommand, keys: tuple[ChannelKey, ...]) -> np.ndarray:
    """Each channel's commanded turn rate (rad/s): a unit's, else 0."""
    out = np.zeros(len(keys))
    for i, k in enumerate(keys):
        if k.kind == "unit":
            uc = cmd.units.get(k.name)
            out[i] = 0.0 if uc is None else float(uc.rate)
    return out


def channel_angles(angles: Mapping[str, float], keys: tuple[ChannelKey, ...]) -> np.ndarray:
    """Each channel's direction (rad): a unit's measured angle, else 0."""
    return np.array([float(angles[k.name]) if k.kind == "unit" else 0.0 for k in keys])


@dataclass
class EstimateLog:
    """Per filter event with a sensor sample: time (s), estimate (paper state), its std,
    innovations (NaN where a channel delivered nothing), columns :data:`INNOVATION_NAMES`."""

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
    """The multi-rate Kalman filter between the sensors and the controller (module
    docstring). ``period`` (s) is the controller's call period (unused by the filter, which
    runs at the sensor epochs and the calls)."""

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
        thrust_lag: bool = True,
    ) -> None:
        self.controller = controller
        self.period = float(period)
        self.sensors = NavigationSensors(model, suite, seed)
        self.suite = suite
        self.pmodel, self.keys = plant_model(controller, thrust_lag=thrust_lag)
        self.maps = SubstepMaps(self.pmodel)
        self.disturbance_std = float(disturbance_std)
        self.std = {n: suite.channel(n).std for n in CHANNEL_ORDER}
        self._init_rng = np.random.default_rng([int(seed), 7])
        self.filter: MultiRateKalmanFilter | None = None
        n = len(self.keys)
        self._levels = np.zeros(n)
        self._rates = np.zeros(n)
        self._alphas = np.zeros(n)
        self._t = 0.0
        self.log = EstimateLog()

    # ---- the runner's interface -----------------------------------------------------------
    @property
    def next_due(self) -> float:
        """Time (s) of the next sensor sample or USBL delivery (the runner observes then)."""
        return self.sensors.next_due()

    def observe(self, sim) -> None:
        """A filter event at ``sim``'s time: predict to now, update with the samples due."""
        if self.filter is None:
            self._start(sim)
        else:
            self._event(sim)

    def measure(self, sim) -> Measurement:
        """The estimate at ``sim``'s time (after the event there)."""
        if self.filter is None:
            self._start(sim)
        elif sim.time > self._t + TIME_TOL or sim.time + TIME_TOL >= self.sensors.next_due():
            self._event(sim)
        return Measurement(
            t=sim.time,
            state=self.filter.state,
            unit_angles=sim.unit_angles(),
            unit_rates=sim.unit_rates(),
        )

    def command(self, cmd: PlantCommand, unit_angles: Mapping[str, float]) -> None:
        """The levels (N) and rates the prediction holds from now on (``unit_angles`` in rad,
        at the command); a new held disturbance starts."""
        self._levels = command_levels(cmd, self.keys)
        self._rates = command_rates(cmd, self.keys)
        self._alphas = channel_angles(unit_angles, self.keys)
        if self.filter is not None:
            self.filter.reset_disturbance()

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
    def _event(self, sim) -> None:
        t = float(sim.time)
        w = round(t - self._t, 9)  # the float sum of physics steps: exact widths share a cache
        f = self.filter
        if w > 0.0:
            F, G = self.maps.transition(w, self._alphas, self._rates)
            f.predict(F, G, self.maps.noise(w), self._levels)
        self._t = t
        self._alphas = channel_angles(sim.unit_angles(), self.keys)
        if t + TIME_TOL < self.sensors.next_due():
            f.innovation = {}
            return  # a controller call between sensor epochs: the prediction only
        reading = self.sensors.read_current(sim.model, sim.data)
        f.update(reading.values)
        if reading.usbl_triggered:
            f.clone()
        if reading.values or reading.usbl_triggered:
            self._record(t)

    def _start(self, sim) -> None:
        reading = self.sensors.read_current(sim.model, sim.data)
        x = sim.paper_state()
        std0 = np.zeros(6)
        for n, rows in CHANNEL_ROWS.items():
            for r in rows:
                std0[r] = max(std0[r], self.std[n])
        pm = self.pmodel
        s0 = np.zeros(pm.q)
        s0[:6] = x + std0 * self._init_rng.standard_normal(6)
        P0 = np.zeros((pm.q, pm.q))
        P0[:6, :6] = np.diag(std0**2)
        ds = pm.d_slice
        P0[ds, ds] = self.disturbance_std**2 * np.eye(pm.r)
        self.filter = MultiRateKalmanFilter(pm, self.std, self.disturbance_std, s0, P0)
        self._t = float(sim.time)
        self._alphas = channel_angles(sim.unit_angles(), self.keys)
        # the starting fix stands for this instant's readings; the USBL triggered now is cloned
        if reading.usbl_triggered:
            self.filter.clone()
        self._record(self._t)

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
    thrust_lag: bool = True,
):
    """``truth`` (with the scenario's state ``noise``) or ``kalman`` for ``controller``
    (``thrust_lag``: the plant has the thrusters' force lag, so the filter models it)."""
    if name == "truth":
        return TruthEstimator(noise)
    if name == "kalman":
        return KalmanEstimator(
            controller,
            model,
            period,
            seed=seed,
            suite=suite,
            disturbance_std=disturbance_std,
            thrust_lag=thrust_lag,
        )
    raise InputError(f"estimator must be one of {ESTIMATORS}, got {name!r}", "estimator")


__all__ = [
    "DEFAULT_DISTURBANCE_STD",
    "ESTIMATORS",
    "KalmanEstimator",
    "MODEL_MOMENT_STD",
    "TruthEstimator",
    "make_estimator",
    "plant_model",
]
