"""Generate the Odyssey IV MJCF from :class:`~odyssey_sim.vehicles.params.VehicleParams`.

The parameters module is the single source of the numbers; this module turns them into a
MuJoCo model in Menagerie style (``default`` classes, visual group 2, named elements, a
``hover`` keyframe). ``mjcf/odyssey4.xml`` is this generator's output for the default
parameters (``python -m odyssey_sim.plant.mjcf`` rewrites it; a test keeps them identical).

What MuJoCo computes and what it does not
-----------------------------------------
MuJoCo supplies rigid-body dynamics, gravity, the assembly servo and the thruster actuators
(force lag as ``dyntype="filterexact"``). Its fluid model is **off** (``density = viscosity =
0``): added mass, damping, fin lift and buoyancy come from :mod:`odyssey_sim.plant.hydrodynamics`,
applied by :class:`odyssey_sim.plant.simulator.Simulator` every step. Opening this file in
MuJoCo's own viewer (``python -m mujoco.viewer --mjcf mjcf/scene.xml``) therefore shows a vehicle
*in vacuum*: it falls under gravity and thrust acts on rigid-body inertia only.

Mass distribution
-----------------
The total mass, CG and inertia are those of the parameters. The assembly (mass
``assembly_mass``, its centre on the shaft, inertia symmetric about the shaft) is a child body;
the hull body's mass centre is offset by ``-m_a/m_h * p_a`` and its full inertia tensor is
chosen so that the composite CG is the hull frame origin and the composite inertia about it is
``diag(I_xx, I_yy, I_zz)`` at every assembly angle.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from odyssey_sim.conventions import FLIP
from odyssey_sim.resources import mjcf_path
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

MJCF_DIR = mjcf_path("")
DEFAULT_MJCF = mjcf_path("odyssey4.xml")

#: Actuator names, in the model's actuator order.
ACTUATORS = (
    "thruster_port",
    "thruster_starboard",
    "assembly_servo",
    "cross_bow",
    "cross_stern",
    "ideal_u",
    "ideal_v",
)


def _fmt(x: float) -> str:
    """Compact, deterministic number formatting for the XML."""
    return f"{float(x):.10g}"


def _vec(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_fmt(x) for x in v)


def hull_inertial(params: VehicleParams) -> tuple[float, np.ndarray, np.ndarray]:
    """Hull body's mass, mass-centre position and inertia tensor (MuJoCo body frame).

    Returns ``(m_h, c_h, I_h)`` with ``I_h`` about ``c_h`` such that hull + assembly have their
    composite CG at the origin and composite inertia ``diag(I_xx, I_yy, I_zz)``
    (parallel-axis theorem: ``I_O = I_c + m (|c|^2 1 - c c^T)``).
    """
    m_a = params.assembly_mass
    m_h = params.mass - m_a
    p_a = FLIP @ params.assembly_position
    c_h = -m_a / m_h * p_a
    i_total = np.diag([params.ixx, params.iyy, params.izz])  # diagonal: FLIP-invariant
    i_a = np.diag(
        [
            params.assembly_inertia_transverse,
            params.assembly_inertia_axial,
            params.assembly_inertia_transverse,
        ]
    )

    def shift(m: float, r: np.ndarray) -> np.ndarray:
        return m * (r @ r * np.eye(3) - np.outer(r, r))

    i_h = i_total - i_a - shift(m_a, p_a) - shift(m_h, c_h)
    eig = np.linalg.eigvalsh(i_h)
    if eig.min() <= 0 or 2 * eig.max() > eig.sum():
        raise ValueError(
            "hull inertia implied by 'ixx', 'iyy', 'izz' and the assembly's mass/inertia is not "
            "physical (negative or violates the triangle inequality)"
        )
    return m_h, c_h, i_h


def build_odyssey_mjcf(
    params: VehicleParams = DEFAULT_PARAMS,
    *,
    timestep: float = 0.002,
    thrust_lag: bool = True,
) -> str:
    """MJCF text of Odyssey IV for ``params``.

    Parameters
    ----------
    params : vehicle parameters (the single source of every number).
    timestep : physics step (s), see :mod:`odyssey_sim.plant.simulator` for the convergence
        argument.
    thrust_lag : model the thrusters' first-order force lag (time constant
        ``thrust_time_constant``); ``False`` makes thrust follow the command instantly.
    """
    p = params
    m_h, c_h, i_h = hull_inertial(p)
    full_inertia = [i_h[0, 0], i_h[1, 1], i_h[2, 2], i_h[0, 1], i_h[0, 2], i_h[1, 2]]
    a = p.length / 2
    b = p.diameter / 2
    p_a = FLIP @ p.assembly_position
    # Fin pair: each fin spans half of span = sqrt(AR * S), root at the hull surface.
    span = float(np.sqrt(p.fin_aspect_ratio * p.fin_area))
    chord = p.fin_area / span if span > 0 else 0.0
    root = b * np.sqrt(max(0.0, 1 - (p.fin_x / a) ** 2))
    fin_y = root + span / 4
    cb = FLIP @ p.center_of_buoyancy
    lag = (
        f'dyntype="filterexact" dynprm="{_fmt(p.thrust_time_constant)}" actearly="true"'
        if thrust_lag and p.thrust_time_constant > 0
        else ""
    )
    t_max = _fmt(p.max_thrust_per_thruster)
    c_max = _fmt(p.max_cross_thrust)
    f_max = _fmt(p.ideal_force_limit)
    slew = _fmt(p.max_slew_rate)
    pod_y = p.thruster_half_spacing
    i_ax = _fmt(p.assembly_inertia_axial)
    i_tr = _fmt(p.assembly_inertia_transverse)
    return f"""<!-- Odyssey IV (MIT Sea Grant) hovering AUV.
     GENERATED by odyssey_sim/plant/mjcf.py from odyssey_sim/vehicles/params.py:
     edit the parameters, not this file.
     Frames: MuJoCo x forward, y port, z up; see odyssey_sim/conventions.py.
     Hydrodynamics (added mass, damping, fin lift, buoyancy) are NOT in this file: they are
     applied by odyssey_sim.plant.simulator.Simulator. In MuJoCo's viewer the vehicle is in
     vacuum. -->
<mujoco model="odyssey4">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_fmt(timestep)}" integrator="Euler" gravity="0 0 {_fmt(-p.gravity)}"
          density="0" viscosity="0"/>

  <default>
    <default class="odyssey4">
      <geom contype="0" conaffinity="0" group="2"/>
      <site group="3"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="thruster">
        <general ctrlrange="-{t_max} {t_max}" gainprm="{_fmt(p.thrust_gain)}" {lag}/>
      </default>
      <default class="cross_thruster">
        <general ctrlrange="-{c_max} {c_max}" {lag}/>
      </default>
      <default class="ideal">
        <general ctrlrange="-{f_max} {f_max}" gainprm="{_fmt(p.thrust_gain)}" {lag}/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull_yellow" rgba="0.95 0.75 0.1 1"/>
    <material name="fin_grey" rgba="0.3 0.3 0.32 1"/>
    <material name="pod_black" rgba="0.08 0.08 0.08 1"/>
    <material name="shaft_steel" rgba="0.6 0.6 0.65 1"/>
  </asset>

  <worldbody>
    <body name="hull" childclass="odyssey4">
      <freejoint name="root"/>
      <!-- hull {_fmt(m_h)} kg; with the assembly {_fmt(p.mass)} kg, CG at the origin -->
      <inertial pos="{_vec(c_h)}" mass="{_fmt(m_h)}" fullinertia="{_vec(full_inertia)}"/>
      <geom name="hull" class="visual" type="ellipsoid" size="{_fmt(a)} {_fmt(b)} {_fmt(b)}"
            material="hull_yellow"/>
      <geom name="fin_port" class="visual" type="box" pos="{_fmt(p.fin_x)} {_fmt(fin_y)} 0"
            size="{_fmt(chord / 2)} {_fmt(span / 4)} 0.01" material="fin_grey"/>
      <geom name="fin_starboard" class="visual" type="box" pos="{_fmt(p.fin_x)} {_fmt(-fin_y)} 0"
            size="{_fmt(chord / 2)} {_fmt(span / 4)} 0.01" material="fin_grey"/>
      <site name="cg" pos="0 0 0" size="0.02"/>
      <site name="cb" pos="{_vec(cb)}" size="0.02" rgba="0 0.4 1 1"/>
      <site name="imu" pos="0 0 0" size="0.02"/>
      <!-- IDEAL body-force pair at the assembly axis (direct LQR only; not a real thruster) -->
      <site name="ideal_force" pos="{_vec(p_a)}" size="0.02" rgba="1 0 1 1"/>
      <site name="cross_bow" pos="{_fmt(p.cross_thruster_x)} 0 0" size="0.03"/>
      <site name="cross_stern" pos="{_fmt(-p.cross_thruster_x)} 0 0" size="0.03"/>
      <body name="assembly" pos="{_vec(p_a)}">
        <!-- slip ring: no range, the angle accumulates past 2 pi -->
        <joint name="assembly" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{_fmt(p.assembly_mass)}"
                  diaginertia="{i_tr} {i_ax} {i_tr}"/>
        <geom name="shaft" class="visual" type="cylinder" size="0.025 {_fmt(pod_y)}"
              zaxis="0 1 0" material="shaft_steel"/>
        <geom name="pod_port" class="visual" type="cylinder" pos="0 {_fmt(pod_y)} 0"
              size="0.06 0.15" zaxis="1 0 0" material="pod_black"/>
        <geom name="pod_starboard" class="visual" type="cylinder" pos="0 {_fmt(-pod_y)} 0"
              size="0.06 0.15" zaxis="1 0 0" material="pod_black"/>
        <site name="thruster_port" pos="0 {_fmt(pod_y)} 0" size="0.03"/>
        <site name="thruster_starboard" pos="0 {_fmt(-pod_y)} 0" size="0.03"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- vectored pair: thrust along the assembly's x axis, rotating with it -->
    <general name="thruster_port" class="thruster" site="thruster_port" gear="1 0 0 0 0 0"/>
    <general name="thruster_starboard" class="thruster" site="thruster_starboard"
             gear="1 0 0 0 0 0"/>
    <!-- assembly drive: velocity servo; |rate command| <= max slew rate -->
    <velocity name="assembly_servo" class="odyssey4" joint="assembly" kv="{_fmt(p.servo_kv)}"
              ctrlrange="-{slew} {slew}"/>
    <!-- cross-body thrusters, positive to starboard (MuJoCo -y) -->
    <general name="cross_bow" class="cross_thruster" site="cross_bow" gear="0 -1 0 0 0 0"/>
    <general name="cross_stern" class="cross_thruster" site="cross_stern" gear="0 -1 0 0 0 0"/>
    <!-- IDEAL body forces (u_U forward, u_V down) at the assembly axis: no azimuth dynamics,
         but the thrusters' force lag and thrust gain, like every actuator -->
    <general name="ideal_u" class="ideal" site="ideal_force" gear="1 0 0 0 0 0"/>
    <general name="ideal_v" class="ideal" site="ideal_force" gear="0 0 -1 0 0 0"/>
  </actuator>

  <sensor>
    <framepos name="hull_pos" objtype="site" objname="cg"/>
    <framequat name="hull_quat" objtype="site" objname="cg"/>
    <velocimeter name="hull_vel" site="imu"/>
    <gyro name="hull_gyro" site="imu"/>
    <jointpos name="assembly_angle" joint="assembly"/>
    <jointvel name="assembly_rate" joint="assembly"/>
    <actuatorfrc name="thrust_port" actuator="thruster_port"/>
    <actuatorfrc name="thrust_starboard" actuator="thruster_starboard"/>
  </sensor>

  <keyframe>
    <key name="hover" qpos="0 0 0 1 0 0 0 0" qvel="0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
"""


def write_default_mjcf(path: Path = DEFAULT_MJCF) -> Path:
    """Regenerate ``mjcf/odyssey4.xml`` from the default parameters."""
    path.write_text(build_odyssey_mjcf(DEFAULT_PARAMS))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description="Regenerate mjcf/odyssey4.xml from params.py")
    parser.add_argument("--out", type=Path, default=DEFAULT_MJCF)
    args = parser.parse_args()
    print(write_default_mjcf(args.out))


if __name__ == "__main__":
    main()
