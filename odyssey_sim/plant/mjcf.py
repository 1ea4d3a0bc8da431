"""Generate a vehicle's MJCF from its :class:`~odyssey_sim.vehicles.spec.VehicleSpec`.

The description is the single source of the numbers; this module turns it into a MuJoCo model
in Menagerie style (``default`` classes, visual group 2, named elements, a ``hover`` keyframe).
``mjcf/odyssey4.xml`` is this generator's output for the default Odyssey IV
(``python -m odyssey_sim.plant.mjcf`` rewrites the committed files; a test keeps them
identical).

What MuJoCo computes and what it does not
-----------------------------------------
MuJoCo supplies rigid-body dynamics, gravity, the azimuth drives (velocity servos) and the
thruster actuators (force lag as ``dyntype="filterexact"``). Its fluid model is **off**
(``density = viscosity = 0``): added mass, damping, fin lift and buoyancy come from
:mod:`odyssey_sim.plant.hydrodynamics`, applied by :class:`odyssey_sim.plant.simulator.Simulator`
every step. MuJoCo's own viewer on the bare file therefore shows a vehicle *in vacuum*; the
``odyssey-sim`` commands apply the hydrodynamics.

Names (what the simulator, runner and recording look up)
--------------------------------------------------------
Body ``hull`` on the free joint ``root``; per azimuth unit a body and hinge joint named as the
unit and a drive actuator ``<unit>_drive``; per thruster a site and an actuator named as the
thruster (actuator order: each unit's thrusters then its drive, then the fixed thrusters, then
the control fins and the propellers, then the ideal-wrench actuators ``ideal_X ... ideal_N``
when asked for).

Control fins and propellers (:class:`~odyssey_sim.vehicles.spec.ControlFin`,
:class:`~odyssey_sim.vehicles.spec.Propeller`) are MuJoCo actuators whose *activation* is the
fin angle (rad) or the shaft speed (rpm): ``dyntype="filterexact"`` with the servo or
shaft-speed time constant, the control range the angle or rpm limit, and no force of their
own (``gainprm="0"``, zero gear): the hydrodynamics read the activation and apply the fin's
lift or the propeller's thrust, which depend on the flow. Their lag is part of the model and
stays on without the thrust lag.

Mass distribution
-----------------
Each unit (mass ``m_u``, centre on its axis at ``p_u``, inertia symmetric about the axis) is a
child body; the hull body's mass centre is ``-sum m_u p_u / m_h`` and its full inertia tensor is
chosen so that the composite CG is the hull frame origin and the composite inertia about it is
the hull's ``I_g`` (principal moments or a full tensor with products of inertia) at every unit
angle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import InputError
from odyssey_sim.resources import mjcf_path
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.spec import AzimuthUnit, Thruster, VehicleSpec

MJCF_DIR = mjcf_path("")
DEFAULT_MJCF = mjcf_path("odyssey4.xml")
#: Ideal-wrench actuator names, Fossen body axes ``[X, Y, Z, K, M, N]``.
IDEAL_AXES: tuple[str, ...] = ("X", "Y", "Z", "K", "M", "N")
IDEAL_ACTUATORS: tuple[str, ...] = tuple(f"ideal_{a}" for a in IDEAL_AXES)


def drive_name(unit: AzimuthUnit) -> str:
    """Actuator name of a unit's drive."""
    return f"{unit.name}_drive"


def _fmt(x: float) -> str:
    """Compact, deterministic number formatting for the XML."""
    return f"{float(x):.10g}"


def _vec(v: np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_fmt(x + 0.0) for x in v)  # + 0.0: no "-0"


def _mj(v: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """Fossen body-frame vector -> MuJoCo body frame."""
    return FLIP @ np.asarray(v, dtype=float)


def _unit_inertia_mj(unit: AzimuthUnit) -> np.ndarray:
    """A unit's inertia about its own centre, MuJoCo body frame (symmetric about the axis)."""
    k = _mj(unit.axis)
    return unit.inertia_transverse * np.eye(3) + (
        unit.inertia_axial - unit.inertia_transverse
    ) * np.outer(k, k)


def hull_inertial(vehicle: VehicleSpec) -> tuple[float, np.ndarray, np.ndarray]:
    """Hull body's mass, mass-centre position and inertia tensor (MuJoCo body frame).

    Returns ``(m_h, c_h, I_h)`` with ``I_h`` about ``c_h`` such that hull + units have their
    composite CG at the origin and composite inertia ``diag(I_xx, I_yy, I_zz)``
    (parallel-axis theorem: ``I_O = I_c + m (|c|^2 1 - c c^T)``).
    """
    hull = vehicle.hull

    def shift(m: float, r: np.ndarray) -> np.ndarray:
        return m * (r @ r * np.eye(3) - np.outer(r, r))

    m_units = sum(u.mass for u in vehicle.azimuth_units)
    m_h = hull.mass - m_units
    moment = sum((u.mass * _mj(u.axis_point) for u in vehicle.azimuth_units), np.zeros(3))
    c_h = -moment / m_h
    if np.ndim(hull.inertia) == 1:
        i_h = np.diag(hull.inertia).astype(float)  # diagonal: FLIP-invariant
    else:  # products of inertia: the flip diag(1, -1, -1) changes the xy and xz signs
        i_h = FLIP @ hull.inertia_tensor() @ FLIP
    for u in vehicle.azimuth_units:
        i_h = i_h - _unit_inertia_mj(u) - shift(u.mass, _mj(u.axis_point))
    i_h = i_h - shift(m_h, c_h)
    eig = np.linalg.eigvalsh(i_h)
    if eig.min() <= 0 or 2 * eig.max() > eig.sum():
        raise InputError(
            f"vehicle {vehicle.name!r}: the hull inertia implied by the composite inertia and "
            "the units' mass and inertia is not physical (negative or violates the triangle "
            "inequality)"
        )
    return m_h, c_h, i_h


def _lag(t_const: float, thrust_lag: bool) -> str:
    if thrust_lag and t_const > 0:
        return f' dyntype="filterexact" dynprm="{_fmt(t_const)}" actearly="true"'
    return ""


def _thruster_actuator(t: Thruster, thrust_lag: bool) -> str:
    gear = _vec(np.concatenate((_mj(t.direction), np.zeros(3))))
    ahead, astern = _fmt(t.max_thrust), _fmt(t.astern_limit)  # MuJoCo clips ctrl to them
    gain = f' gainprm="{_fmt(t.gain)}"' if t.gain != 1.0 else ""
    return (
        f'    <general name="{t.name}" class="thruster" site="{t.name}" gear="{gear}"\n'
        f'             ctrlrange="-{astern} {ahead}"{gain}{_lag(t.time_constant, thrust_lag)}/>'
    )


def _control_actuator(name: str, limit: float, time_constant: float) -> str:
    """A control fin's or propeller's actuator: its activation is the angle or shaft speed."""
    lim = _fmt(limit)
    return (
        f'    <general name="{name}" class="thruster" site="cg" gear="0 0 0 0 0 0" gainprm="0"\n'
        f'             ctrlrange="-{lim} {lim}" dyntype="filterexact" '
        f'dynprm="{_fmt(time_constant)}"/>'
    )


def _control_visuals(vehicle: VehicleSpec) -> str:
    """A plate per control fin (normal to its lift axis, chord along x) and a disc per
    propeller, visual only."""
    out = []
    for f in vehicle.control_fins:
        chord = float(np.sqrt(f.area))
        out.append(
            f'      <geom name="fin_{f.name}" class="visual" type="box" '
            f'pos="{_vec(_mj(f.position))}"\n            size="{_fmt(chord / 2)} '
            f'{_fmt(chord / 2)} 0.004" zaxis="{_vec(_mj(f.lift_axis))}" material="fin_grey"/>'
        )
    for p in vehicle.propellers:
        out.append(
            f'      <geom name="prop_{p.name}" class="visual" type="cylinder" '
            f'pos="{_vec(_mj(p.position))}"\n            size="{_fmt(p.diameter / 2)} 0.01" '
            f'zaxis="{_vec(_mj(p.direction))}" material="pod_black"/>'
        )
    return "\n".join(out)


def _visual_scale(vehicle: VehicleSpec) -> float:
    """Size of pods and shafts relative to Odyssey IV's (1 for a submerged hull; a surface
    vessel's scale with its beam, so a lab model's pods are not drawn as large as a 2 m AUV's)."""
    beam = vehicle.hull.beam
    return 1.0 if beam is None else min(1.0, beam / 1.5)


def _pod(t: Thruster, indent: str, scale: float = 1.0) -> str:
    """A thruster's visual pod (a cylinder along its thrust direction) and its site."""
    pos = _vec(_mj(t.position))
    zaxis = _vec(_mj(t.direction))
    size = f"{_fmt(0.06 * scale)} {_fmt(0.15 * scale)}"
    return (
        f'{indent}<geom name="pod_{t.name}" class="visual" type="cylinder" pos="{pos}"\n'
        f'{indent}      size="{size}" zaxis="{zaxis}" material="pod_black"/>\n'
        f'{indent}<site name="{t.name}" pos="{pos}" size="0.03"/>'
    )


def _unit_body(unit: AzimuthUnit, scale: float = 1.0) -> str:
    axis = _vec(_mj(unit.axis))
    i_u = _unit_inertia_mj(unit)
    inertia = _vec([i_u[0, 0], i_u[1, 1], i_u[2, 2], i_u[0, 1], i_u[0, 2], i_u[1, 2]])
    if unit.angle_range is None:
        joint_limit = "<!-- slip ring: no range, the angle accumulates past 2 pi -->"
        rng = ""
    else:
        joint_limit = "<!-- hard angle limit -->"
        rng = f' range="{_vec(unit.angle_range)}" limited="true"'
    offsets = [np.asarray(_mj(t.position)) for t in unit.thrusters]
    half_len = max(0.05 * scale, max(abs(float(o @ _mj(unit.axis))) for o in offsets))
    pods = "\n".join(_pod(t, "        ", scale) for t in unit.thrusters)
    return f"""      <body name="{unit.name}" pos="{_vec(_mj(unit.axis_point))}">
        {joint_limit}
        <joint name="{unit.name}" type="hinge" axis="{axis}"{rng}/>
        <inertial pos="0 0 0" mass="{_fmt(unit.mass)}" fullinertia="{inertia}"/>
        <geom name="shaft_{unit.name}" class="visual" type="cylinder"
              size="{_fmt(0.025 * scale)} {_fmt(half_len)}" zaxis="{axis}" material="shaft_steel"/>
{pods}
      </body>"""


def _fins(vehicle: VehicleSpec) -> str:
    hull = vehicle.hull
    a, b = hull.length / 2, (hull.diameter or hull.beam or 0.0) / 2
    out = []
    for k, fin in enumerate(vehicle.hull.fins):
        # each fin spans half of span = sqrt(AR * S), root at the hull surface
        span = float(np.sqrt(fin.aspect_ratio * fin.area))
        chord = fin.area / span if span > 0 else 0.0
        root = b * np.sqrt(max(0.0, 1 - (fin.x / a) ** 2))
        fin_y = root + span / 4
        tag = "" if k == 0 else f"_{k}"
        size = f"{_fmt(chord / 2)} {_fmt(span / 4)} 0.01"
        for side, y in (("port", fin_y), ("starboard", -fin_y)):
            out.append(
                f'      <geom name="fin_{side}{tag}" class="visual" type="box" '
                f'pos="{_fmt(fin.x)} {_fmt(y)} 0"\n            size="{size}" material="fin_grey"/>'
            )
    return "\n".join(out)


def _hull_geom(vehicle: VehicleSpec) -> str:
    """The hull's visual: an ellipsoid of length x diameter (submerged), or for a surface
    vessel a box of length x beam x draft under the waterline (the body origin's height)."""
    hull = vehicle.hull
    if hull.beam is not None and hull.draft is not None:
        size = f"{_fmt(hull.length / 2)} {_fmt(hull.beam / 2)} {_fmt(hull.draft / 2)}"
        return (
            f'      <geom name="hull" class="visual" type="box" size="{size}"\n'
            f'            pos="0 0 {_fmt(-hull.draft / 2)}" material="hull_yellow"/>'
        )
    a, b = hull.length / 2, hull.diameter / 2
    return (
        f'      <geom name="hull" class="visual" type="ellipsoid" size="{_fmt(a)} {_fmt(b)} '
        f'{_fmt(b)}"\n            material="hull_yellow"/>'
    )


def build_mjcf(
    vehicle: VehicleSpec,
    *,
    timestep: float = 0.002,
    thrust_lag: bool = True,
    ideal_wrench: bool = False,
) -> str:
    """MJCF text of ``vehicle``.

    Parameters
    ----------
    vehicle : the description (the single source of every number).
    timestep : physics step (s), see :mod:`odyssey_sim.plant.simulator`.
    thrust_lag : model the thrusters' first-order force lag; ``False`` makes thrust follow the
        command instantly.
    ideal_wrench : add the ideal body-wrench actuators (direct LQR); the vehicle must have an
        :class:`~odyssey_sim.vehicles.spec.IdealWrench`.
    """
    hull = vehicle.hull
    m_h, c_h, i_h = hull_inertial(vehicle)
    full_inertia = [i_h[0, 0], i_h[1, 1], i_h[2, 2], i_h[0, 1], i_h[0, 2], i_h[1, 2]]
    cb = _mj(hull.center_of_buoyancy)
    fixed_sites = "\n".join(
        f'      <site name="{t.name}" pos="{_vec(_mj(t.position))}" size="0.03"/>'
        for t in vehicle.fixed_thrusters
    )
    units = "\n".join(_unit_body(u, _visual_scale(vehicle)) for u in vehicle.azimuth_units)
    actuators: list[str] = []
    for u in vehicle.azimuth_units:
        actuators += [_thruster_actuator(t, thrust_lag) for t in u.thrusters]
        slew = _fmt(u.rate_limit)
        actuators.append(
            f'    <velocity name="{drive_name(u)}" class="vehicle" joint="{u.name}" '
            f'kv="{_fmt(u.servo_kv)}"\n              ctrlrange="-{slew} {slew}"/>'
        )
    actuators += [_thruster_actuator(t, thrust_lag) for t in vehicle.fixed_thrusters]
    actuators += [
        _control_actuator(f.name, f.max_angle, f.time_constant) for f in vehicle.control_fins
    ]
    actuators += [_control_actuator(p.name, p.max_rpm, p.time_constant) for p in vehicle.propellers]
    ideal_site = ""
    if ideal_wrench:
        iw = vehicle.ideal_wrench
        if iw is None:
            raise InputError(f"vehicle {vehicle.name!r} has no ideal body wrench")
        ideal_site = (
            "      <!-- IDEAL body wrench (direct LQR only; not a real thruster) -->\n"
            f'      <site name="ideal_wrench" pos="{_vec(_mj(iw.point))}" size="0.02" '
            'rgba="1 0 1 1"/>'
        )
        gain = f' gainprm="{_fmt(iw.gain)}"' if iw.gain != 1.0 else ""
        lag = _lag(iw.time_constant, thrust_lag)
        for k, name in enumerate(IDEAL_ACTUATORS):
            gear = np.zeros(6)
            gear[k] = 1.0
            gear = np.concatenate((_mj(gear[:3]), _mj(gear[3:])))
            lim = _fmt(iw.force_limit if k < 3 else iw.moment_limit)
            actuators.append(
                f'    <general name="{name}" class="thruster" site="ideal_wrench" '
                f'gear="{_vec(gear)}"\n             ctrlrange="-{lim} {lim}"{gain}{lag}/>'
            )
    sensors = [
        '    <framepos name="hull_pos" objtype="site" objname="cg"/>',
        '    <framequat name="hull_quat" objtype="site" objname="cg"/>',
        '    <velocimeter name="hull_vel" site="imu"/>',
        '    <gyro name="hull_gyro" site="imu"/>',
    ]
    for u in vehicle.azimuth_units:
        sensors += [
            f'    <jointpos name="{u.name}_angle" joint="{u.name}"/>',
            f'    <jointvel name="{u.name}_rate" joint="{u.name}"/>',
        ]
    sensors += [
        f'    <actuatorfrc name="{t.name}_force" actuator="{t.name}"/>'
        for t in vehicle.all_thrusters
    ]
    # ---- navigation suite (odyssey_sim.closed_loop.sensors reads these; noise added there) --
    sensors += [
        "    <!-- navigation suite: depth, IMU (attitude, rate), DVL, USBL; all at the CG -->",
        '    <framepos name="nav_depth" objtype="site" objname="cg"/>',
        '    <framequat name="nav_attitude" objtype="site" objname="cg"/>',
        '    <gyro name="nav_gyro" site="cg"/>',
        '    <velocimeter name="nav_dvl" site="cg"/>',
        '    <framepos name="nav_usbl" objtype="site" objname="cg"/>',
    ]
    # ---- end navigation suite ---------------------------------------------------------------
    nq_units = len(vehicle.azimuth_units)
    hover_qpos = "0 0 0 1 0 0 0" + " 0" * nq_units
    hover_qvel = "0 0 0 0 0 0" + " 0" * nq_units
    body_parts = [
        _fins(vehicle),
        _control_visuals(vehicle),
        '      <site name="cg" pos="0 0 0" size="0.02"/>',
        f'      <site name="cb" pos="{_vec(cb)}" size="0.02" rgba="0 0.4 1 1"/>',
        '      <site name="imu" pos="0 0 0" size="0.02"/>',
        ideal_site,
        fixed_sites,
        units,
    ]
    body = "\n".join(part for part in body_parts if part)
    return f"""<!-- {vehicle.name}: {vehicle.description}
     GENERATED by odyssey_sim/plant/mjcf.py from the vehicle description: edit the
     description, not this file. Frames: MuJoCo x forward, y port, z up (conventions.py).
     Hydrodynamics (added mass, damping, fin lift, buoyancy) are NOT in this file: they are
     applied by odyssey_sim.plant.simulator.Simulator. In MuJoCo's bare viewer the vehicle is
     in vacuum; `odyssey-sim view` shows it with the hydrodynamics. -->
<mujoco model="{vehicle.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_fmt(timestep)}" integrator="Euler" gravity="0 0 {_fmt(-hull.gravity)}"
          density="0" viscosity="0"/>

  <default>
    <default class="vehicle">
      <geom contype="0" conaffinity="0" group="2"/>
      <site group="3"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="thruster">
        <general/>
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
    <body name="hull" childclass="vehicle">
      <freejoint name="root"/>
      <!-- hull {_fmt(m_h)} kg; with the units {_fmt(hull.mass)} kg, CG at the origin -->
      <inertial pos="{_vec(c_h)}" mass="{_fmt(m_h)}" fullinertia="{_vec(full_inertia)}"/>
{_hull_geom(vehicle)}
{body}
    </body>
  </worldbody>

  <actuator>
{chr(10).join(actuators)}
  </actuator>

  <sensor>
{chr(10).join(sensors)}
  </sensor>

  <keyframe>
    <key name="hover" qpos="{hover_qpos}" qvel="{hover_qvel}"/>
  </keyframe>
</mujoco>
"""


def committed_models() -> dict[str, Path]:
    """The generated MJCF files kept in ``mjcf/``: vehicle name -> path."""
    return {
        "odyssey4": DEFAULT_MJCF,
        "odyssey4-twin": mjcf_path("odyssey4-twin.xml"),
        "csad": mjcf_path("csad.xml"),
        "supply": mjcf_path("supply.xml"),
        "semisub": mjcf_path("semisub.xml"),
        "otter": mjcf_path("otter.xml"),
        "remus100": mjcf_path("remus100.xml"),
    }


def write_committed_models() -> list[Path]:
    """Regenerate every file of :func:`committed_models` from the registered descriptions."""
    written = []
    for name, path in committed_models().items():
        path.write_text(build_mjcf(get_vehicle(name)))
        written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_committed_models():
        print(written_path)
