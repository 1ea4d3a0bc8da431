"""Odyssey IV hovering-control testbed on MuJoCo (after F.S. Hover, "Linearized hovering
control with one or more azimuthing thrusters").

Conventions (frames, signs, state order): :mod:`odyssey_sim.conventions`.
Parameters (with sources): :mod:`odyssey_sim.vehicles.params`.
"""

__version__ = "0.1.0"
