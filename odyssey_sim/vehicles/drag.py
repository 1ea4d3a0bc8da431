"""Linear damping of a hull: the laminar (Stokes-layer) skin friction a plant keeps, and the
describing-function equivalent of quadratic drag a linear design model uses in its place.

Two different linear numbers describe "the damping at hover" and must not be added twice:

* **Plant, small signal.** At hover amplitudes the flow round the hull oscillates at a low
  Keulegan-Carpenter number (Odyssey IV at 5 deg pitch: ``KC = U T / D ~ 0.6``), where the
  viscous force is linear in velocity: Stokes' oscillating boundary layer of thickness
  ``sqrt(2 nu / omega)``. A plate sliding tangentially in it feels the shear
  ``tau = rho sqrt(omega nu / 2) u`` (Stokes 1851; Batchelor 1967, sec. 4.3, the dissipative
  part), and a cylinder of diameter ``D`` moving across it the force per length
  ``sqrt(2) pi rho D sqrt(nu omega) u`` — the leading, linear term of Wang's (1968) low-KC drag
  ``C_D = 3 pi^3 / (2 KC) (pi beta)^(-1/2)``, ``beta = D^2 / (nu T)``, taken through its
  describing function (Sarpkaya & Isaacson 1981, sec. 3.6). The plant adds the quadratic form
  drag ``d |nu| nu`` to it; at rest its derivative is this linear part alone.
* **Design model.** A linear model cannot carry ``d |nu| nu``; the equivalent linear
  coefficient with the same energy loss per cycle of a sinusoid of amplitude ``a`` is the
  describing function ``8 / (3 pi) d a`` (Gelb & Vander Velde 1968; Fossen 2021 sec. 6.4 uses
  the same equivalence). The design damping is the plant's linear part plus that.

Every function returns the magnitude (positive) of a damping coefficient, SI units.
"""

from __future__ import annotations

import math

import numpy as np

FloatOrArray = float | np.ndarray

#: Describing-function gain of ``|x| x`` for a sinusoid of unit amplitude: ``8 / (3 pi)``.
DESCRIBING_FUNCTION_QUADRATIC = 8.0 / (3.0 * math.pi)


def stokes_shear_coefficient(rho: float, kinematic_viscosity: float, omega: float) -> float:
    """Tangential Stokes-layer shear per unit area and velocity, ``rho sqrt(omega nu / 2)``
    (N s/m^3): kg/m^3, m^2/s, rad/s."""
    return rho * math.sqrt(omega * kinematic_viscosity / 2.0)


def stokes_wang_crossflow_coefficient(
    rho: float, kinematic_viscosity: float, omega: float
) -> float:
    """Cross-flow force per unit length, diameter and velocity of a cylinder at low KC,
    ``sqrt(2) pi rho sqrt(nu omega)`` (N s/m^3; multiply by the local diameter)."""
    return math.sqrt(2.0) * math.pi * rho * math.sqrt(kinematic_viscosity * omega)


def describing_function_damping(quadratic: FloatOrArray, amplitude: FloatOrArray) -> FloatOrArray:
    """Linear coefficient ``8 / (3 pi) d a`` equivalent to ``d |v| v`` at amplitude ``a``
    (element-wise for arrays: one coefficient per DOF)."""
    return DESCRIBING_FUNCTION_QUADRATIC * quadratic * amplitude


def spheroid_wetted_area(length: float, diameter: float) -> float:
    """Surface area of a prolate spheroid (m^2): ``2 pi b^2 (1 + a asin(e) / (b e))`` with
    ``a = L/2``, ``b = D/2``, ``e = sqrt(1 - b^2/a^2)``; a sphere when ``L = D``."""
    a, b = length / 2.0, diameter / 2.0
    if a <= b:
        return 4.0 * math.pi * b * b
    e = math.sqrt(1.0 - (b / a) ** 2)
    return 2.0 * math.pi * b * b * (1.0 + a * math.asin(e) / (b * e))


def spheroid_stokes_damping(
    rho: float, kinematic_viscosity: float, omega: float, length: float, diameter: float
) -> tuple[float, float, float, float]:
    """Stokes-layer linear damping of a prolate spheroid, ``(axial, cross-flow, roll,
    pitch/yaw)`` in N s/m, N s/m, N m s, N m s.

    Strip theory on the local diameter ``D(x) = D sqrt(1 - (2x/L)^2)``:

    * axial: tangential shear on the wetted area, ``c_t S``;
    * cross-flow (heave, sway): ``c_w int D(x) dx = c_w pi D L / 4``;
    * pitch, yaw: ``c_w int D(x) x^2 dx = c_w pi D (L/2)^3 / 8``;
    * roll: the surface slides at ``p r``, arm ``r``: ``c_t int 2 pi r(x)^3 dx =
      c_t 2 pi (D/2)^3 (L/2) 3 pi / 8`` (slender body, the slope of the surface neglected).
    """
    c_t = stokes_shear_coefficient(rho, kinematic_viscosity, omega)
    c_w = stokes_wang_crossflow_coefficient(rho, kinematic_viscosity, omega)
    half_length, radius = length / 2.0, diameter / 2.0
    axial = c_t * spheroid_wetted_area(length, diameter)
    crossflow = c_w * math.pi * diameter * length / 4.0
    pitch = c_w * math.pi * diameter * half_length**3 / 8.0
    roll = c_t * 2.0 * math.pi * radius**3 * half_length * 3.0 * math.pi / 8.0
    return axial, crossflow, roll, pitch


def rotating_plate_drag(
    rho: float, drag_coefficient: float, chord: float, root: float, tip: float
) -> float:
    """Quadratic roll drag ``k`` (N m s^2) of a pair of flat plates rolling about the hull
    axis, ``K = -k |p| p``: each plate (chord ``c``, from span station ``root`` to ``tip``, m)
    meets the cross-flow ``p y`` at station ``y``; the strip drag ``1/2 rho C_D c |p y| p y dy``
    at arm ``y``, summed over both plates, is the closed form

    ``k = 2 * 1/2 rho C_D c int_root^tip y^3 dy = rho C_D c (tip^4 - root^4) / 4``.
    """
    return rho * drag_coefficient * chord * (tip**4 - root**4) / 4.0
