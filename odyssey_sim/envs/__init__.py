"""Gymnasium environments (optional extra ``[rl]``): ``import odyssey_sim.envs`` registers
``OdysseyHover-v0`` (the default vehicle) and ``OdysseyHover-<vehicle>-v0`` for every
registered vehicle, all :class:`~odyssey_sim.envs.hover.OdysseyHoverEnv` on that vehicle and,
unless ``scenario=`` is given, the vehicle's own default scenario (``surface-dp`` for csad)."""

from __future__ import annotations

import gymnasium as gym

from odyssey_sim.envs.hover import OdysseyHoverEnv
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, vehicle_names

__all__ = ["OdysseyHoverEnv", "ENV_IDS", "env_id"]

_ENTRY = "odyssey_sim.envs.hover:OdysseyHoverEnv"


def env_id(vehicle: str) -> str:
    """The environment id of ``vehicle``."""
    return f"OdysseyHover-{vehicle}-v0"


def _register(name: str, vehicle: str) -> None:
    if name not in gym.registry:  # importing twice (or reloading) registers once
        gym.register(id=name, entry_point=_ENTRY, kwargs={"vehicle": vehicle})


_register("OdysseyHover-v0", DEFAULT_VEHICLE)
for _name in vehicle_names():
    _register(env_id(_name), _name)

#: Every id this package registers.
ENV_IDS: tuple[str, ...] = ("OdysseyHover-v0", *(env_id(n) for n in vehicle_names()))
