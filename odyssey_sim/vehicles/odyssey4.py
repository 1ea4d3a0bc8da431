"""Odyssey IV descriptions built from :class:`~odyssey_sim.vehicles.params.VehicleParams`.

* :func:`odyssey4` — the vehicle of the paper: one slip-ring pitching assembly carrying the two
  surge thrusters (port and starboard, side by side on one shaft), two cross-body thrusters
  (bow and stern, pushing to starboard), and the ideal body-force point at the assembly axis.
* :func:`odyssey4_twin` — the same hull with each surge thruster on its **own** independently
  driven slip-ring assembly (two azimuth units, one thruster each), for the multi-unit designs.

Every number comes from ``params`` (source-tagged there); the twin's per-unit split of the
assembly's mass and inertia is tagged where it is made.
"""

from __future__ import annotations

from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams
from odyssey_sim.vehicles.spec import AzimuthUnit, FinPair, Hull, IdealWrench, Thruster, VehicleSpec

#: Thrust direction at assembly angle 0: forward. The hinge axis is body ``-y`` (port, the
#: MuJoCo ``+y``), so a positive angle turns the thrust from forward towards *down*:
#: alpha = +pi/2 pushes along body +z (conventions: ``(cos alpha, sin alpha)`` in ``(x, z)``).
FORWARD = (1.0, 0.0, 0.0)
ASSEMBLY_AXIS = (0.0, -1.0, 0.0)
STARBOARD = (0.0, 1.0, 0.0)


def hull_of(params: VehicleParams) -> Hull:
    """The :class:`Hull` of ``params``: mass, inertia, ``M_A``, plant and design damping, drag,
    buoyancy, fins."""
    return Hull(
        mass=params.mass,
        inertia=(params.ixx, params.iyy, params.izz),
        added_mass=params.added_mass_matrix(),
        linear_damping=params.linear_damping_matrix(),
        quadratic_damping=tuple(params.quadratic_damping()),
        design_damping=params.design_damping_matrix(),
        buoyancy=params.buoyancy,
        center_of_buoyancy=tuple(params.center_of_buoyancy),
        length=params.length,
        diameter=params.diameter,
        fins=(
            FinPair(
                x=params.fin_x,
                area=params.fin_area,
                lift_slope=params.fin_lift_slope,
                aspect_ratio=params.fin_aspect_ratio,
                drag_coefficient=params.fin_drag_coefficient,
                roll_drag=params.fin_roll_drag,
            ),
        ),
        rho=params.rho,
        gravity=params.gravity,
    )


def _cross_thrusters(params: VehicleParams) -> tuple[Thruster, ...]:
    # No thrust gain on the cross-body pair: ``thrust_gain`` is the vectored pair's calibration.
    return tuple(
        Thruster(
            name=name,
            position=(x, 0.0, 0.0),
            direction=STARBOARD,
            max_thrust=params.max_cross_thrust,
            time_constant=params.thrust_time_constant,
        )
        for name, x in (
            ("cross_bow", params.cross_thruster_x),
            ("cross_stern", -params.cross_thruster_x),
        )
    )


def _ideal(params: VehicleParams) -> IdealWrench:
    return IdealWrench(
        point=tuple(params.assembly_position),
        force_limit=params.ideal_force_limit,
        # moments are not used by the paper's designs; a limit of the same force at 1 m
        moment_limit=params.ideal_force_limit,
        time_constant=params.thrust_time_constant,
        gain=params.thrust_gain,
    )


def _surge_thruster(name: str, y: float, params: VehicleParams) -> Thruster:
    return Thruster(
        name=name,
        position=(0.0, y, 0.0),
        direction=FORWARD,
        max_thrust=params.max_thrust_per_thruster,
        time_constant=params.thrust_time_constant,
        gain=params.thrust_gain,
    )


def odyssey4(params: VehicleParams = DEFAULT_PARAMS) -> VehicleSpec:
    """Odyssey IV as in the paper: one slip-ring assembly with both surge thrusters."""
    half = params.thruster_half_spacing
    assembly = AzimuthUnit(
        name="assembly",
        axis_point=tuple(params.assembly_position),
        axis=ASSEMBLY_AXIS,
        thrusters=(
            _surge_thruster("thruster_port", -half, params),
            _surge_thruster("thruster_starboard", half, params),
        ),
        rate_limit=params.max_slew_rate,
        angle_range=None,  # slip ring
        mass=params.assembly_mass,
        inertia_axial=params.assembly_inertia_axial,
        inertia_transverse=params.assembly_inertia_transverse,
        servo_kv=params.servo_kv,
        servo_kp=params.servo_kp,
    )
    return VehicleSpec(
        name="odyssey4",
        hull=hull_of(params),
        azimuth_units=(assembly,),
        fixed_thrusters=_cross_thrusters(params),
        ideal_wrench=_ideal(params),
        held_dofs=("X", "Z", "theta"),
        description="MIT Sea Grant Odyssey IV: one slip-ring pitching assembly (2 surge "
        "thrusters), 2 cross-body thrusters",
        parameters=params,
    )


def odyssey4_twin(params: VehicleParams = DEFAULT_PARAMS) -> VehicleSpec:
    """Odyssey IV with each surge thruster on its own slip-ring assembly (two azimuth units).

    Each unit is one pod on a stub shaft at ``y = ∓ thruster_half_spacing``: half the
    assembly's mass [F]; about its own shaft the pod is a 0.06 m-radius cylinder of
    ``assembly_mass / 2`` [G] (axial ``m r² / 2``), transversely a 0.30 m-long cylinder
    (``m (3 r² + l²) / 12``) [G]; the same servo gains scaled by the axial inertia [F], so the
    velocity loop keeps the single assembly's 10 ms time constant.
    """
    half = params.thruster_half_spacing
    m_unit = 0.5 * params.assembly_mass
    radius, length = 0.06, 0.30  # m [G] pod size, as drawn in the single-assembly model
    axial = 0.5 * m_unit * radius**2
    transverse = m_unit * (3 * radius**2 + length**2) / 12.0
    kv = params.servo_kv * axial / params.assembly_inertia_axial
    x_a, _, z_a = params.assembly_position
    units = tuple(
        AzimuthUnit(
            name=f"assembly_{side}",
            axis_point=(x_a, y, z_a),
            axis=ASSEMBLY_AXIS,
            thrusters=(_surge_thruster(f"thruster_{side}", 0.0, params),),
            rate_limit=params.max_slew_rate,
            angle_range=None,
            mass=m_unit,
            inertia_axial=axial,
            inertia_transverse=transverse,
            servo_kv=kv,
            servo_kp=params.servo_kp,
        )
        for side, y in (("port", -half), ("starboard", half))
    )
    return VehicleSpec(
        name="odyssey4-twin",
        hull=hull_of(params),
        azimuth_units=units,
        fixed_thrusters=_cross_thrusters(params),
        ideal_wrench=_ideal(params),
        held_dofs=("X", "Z", "theta"),
        description="Odyssey IV hull, each surge thruster on its own slip-ring assembly "
        "(2 azimuth units), 2 cross-body thrusters",
        parameters=params,
    )


__all__ = ["odyssey4", "odyssey4_twin", "hull_of"]
