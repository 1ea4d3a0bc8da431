"""A user's controller in ~30 lines: PD on (X, Z, theta) projected onto the turning thrust.

The desired body force is a PD law ``F = -Kp [X, Z] - Kd [Xdot, Zdot]`` (rotated into the body
frame), the assembly is steered towards it at its slew limit, and only the component of ``F``
along the assembly's *current* direction is commanded (never thrust the wrong way while it
turns). Pitch is left to the hydrostatic righting moment, which is lightly damped: X and Z
settle in about 6 s but theta does not settle within 30 s — why the paper's designs put theta
in the model. Run it here, or from the command line:

    odyssey-sim run --controller examples.custom_controller:ProjectedPD --duration 20
"""

import math
from dataclasses import dataclass

from odyssey_sim.interfaces import Controller, ControllerConfig, PlantCommand, UnitCommand, option


@dataclass(frozen=True)
class ProjectedPDConfig(ControllerConfig):
    kp: float = option(400.0, "position gain (N/m)")
    kd: float = option(900.0, "velocity gain (N s/m)")


class ProjectedPD(Controller):
    name = "projected-pd"
    Config = ProjectedPDConfig
    continuous_time = True  # sampled every update_period (default 2 ms)

    def __init__(self, config=None, **options):
        super().__init__(config, **options)
        self.unit = self.vehicle.azimuth_units[0]

    def reset(self, measurement):
        """Stateless."""

    def update(self, m):
        X, Z, theta, Xd, Zd, _ = m.state
        fx, fz = (
            -self.config.kp * X - self.config.kd * Xd,
            -self.config.kp * Z - self.config.kd * Zd,
        )
        c, s = math.cos(theta), math.sin(theta)  # inertial (X, Z) -> body (x, z), nose-up theta
        bx, bz = c * fx - s * fz, s * fx + c * fz
        alpha = m.unit_angles[self.unit.name]
        error = math.remainder(math.atan2(bz, bx) - alpha, 2 * math.pi)
        rate = max(-1.0, min(1.0, error / 0.1)) * self.unit.rate_limit
        along = bx * math.cos(alpha) + bz * math.sin(alpha)
        n = len(self.unit.thrusters)  # the unit's thrusters share the thrust equally
        thrust = (max(0.0, along) / n,) * n
        return PlantCommand(units={self.unit.name: UnitCommand(thrust=thrust, rate=rate)})


if __name__ == "__main__":
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io.recording import save_recording
    from odyssey_sim.io.tables import format_metrics_table

    result = run_closed_loop(ProjectedPD(kp=400.0), "default", duration=20.0)
    print(format_metrics_table([result.metrics]))
    print(save_recording(result.trajectory, "projected-pd.rrd", model=result.model))
