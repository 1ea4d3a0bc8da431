"""A new vehicle is a description, not new simulator code.

A smaller hovering AUV: a 1.2 m spheroid hull with one slip-ring assembly carrying a single
thruster, and the paper's split-ZOH design built for it. Every number below is an
illustrative guess [G] for this example (Lamb's k-factors would give the added masses of a
real spheroid); a real vehicle's description tags each number with its source, as
``odyssey_sim/vehicles/params.py`` does. Run: ``python examples/custom_vehicle.py``.
"""

import numpy as np

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.io.recording import save_recording
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.spec import AzimuthUnit, Hull, Thruster, VehicleSpec

mass = 60.0  # kg [G]
hull = Hull(
    mass=mass,
    inertia=(0.9, 6.0, 6.0),  # kg m^2 [G]
    added_mass=np.diag([4.0, 50.0, 50.0, 0.1, 3.0, 3.0]),  # M_A [G]
    linear_damping=np.diag([3.0, 20.0, 20.0, 0.5, 3.0, 3.0]),  # D_L [G]
    quadratic_damping=(10.0, 80.0, 80.0, 0.5, 8.0, 8.0),  # [G]
    # design_damping (what the linear designs use) defaults to D_L; Odyssey IV's adds the
    # drag's describing function, odyssey_sim.vehicles.drag.describing_function_damping
    buoyancy=mass * 9.81,  # neutral
    center_of_buoyancy=(0.0, 0.0, -0.03),  # CB 3 cm above the CG (z down) [G]
    length=1.2,
    diameter=0.3,
)
unit = AzimuthUnit(
    name="pod",
    # 15 cm forward of and 5 cm above the CG: the lever arm that gives thrust pitch authority
    # (at the CG, pitch would be left to the righting moment alone and never settle)
    axis_point=(0.15, 0.0, -0.05),
    axis=(0.0, -1.0, 0.0),  # as Odyssey's: +pi/2 turns forward thrust into down
    thrusters=(Thruster("pod_thruster", (0.0, 0.2, 0.0), (1.0, 0.0, 0.0), max_thrust=40.0),),
    rate_limit=4 * np.pi,
    mass=3.0,
    inertia_axial=0.02,
    inertia_transverse=0.03,
    servo_kv=2.0,
)
vehicle = VehicleSpec(name="mini-auv", hull=hull, azimuth_units=(unit,))

if __name__ == "__main__":
    controller = make_controller("split-zoh", vehicle=vehicle, cycle=1.0)
    result = run_closed_loop(controller, "default", duration=30.0)
    print(result.metrics["settling_time_s"], "peak thrust", result.metrics["peak_thrust_N"])
    print(save_recording(result.trajectory, "mini-auv.rrd", model=result.model))
