"""Simulation: robots, controllers, disturbances and the loop that turns a reference into a `SimLog`.

The names below load on first use (PEP 562): importing one module of the package (the plant's loop
imports `trajsim.sim.controllers`) must not import every other, which would close a cycle through
`simulate` and the plant.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

_HOMES = {
    "ControllerConfig": "trajsim.sim.controllers",
    "Disturbance": "trajsim.sim.disturbances",
    "Payload": "trajsim.sim.disturbances",
    "Push": "trajsim.sim.disturbances",
    "SimLog": "trajsim.sim.log",
    "Robot": "trajsim.sim.robot",
    "load_robot": "trajsim.sim.robot",
    "simulate": "trajsim.sim.simulation",
    "simulate_many": "trajsim.sim.simulation",
    "shares_a_batch": "trajsim.sim.simulation",
}
__all__ = [  # noqa: RUF022 - the order of _HOMES
    "CONTROLLER_KINDS",
    "ControllerConfig",
    "Disturbance",
    "Payload",
    "Push",
    "SimLog",
    "Robot",
    "load_robot",
    "simulate",
    "simulate_many",
    "shares_a_batch",
]

if TYPE_CHECKING:
    from trajsim.sim.controllers import KINDS as CONTROLLER_KINDS
    from trajsim.sim.controllers import ControllerConfig
    from trajsim.sim.disturbances import Disturbance, Payload, Push
    from trajsim.sim.log import SimLog
    from trajsim.sim.robot import Robot, load_robot
    from trajsim.sim.simulation import shares_a_batch, simulate, simulate_many


def __getattr__(name: str) -> Any:
    if name == "CONTROLLER_KINDS":
        return import_module("trajsim.sim.controllers").KINDS
    if name in _HOMES:
        return getattr(import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'trajsim.sim' has no attribute {name!r}")
