"""Vehicle physics behind one Protocol, vectorised over the fleet (arrays shaped (n, ...))."""

from __future__ import annotations

import numpy as np

from firmware_sim.physics.rigid_body import RigidBodyPhysics
from firmware_sim.physics.state import ActuatorCommands, FleetState, PhysicalParams, Physics

__all__ = ["ActuatorCommands", "FleetState", "PhysicalParams", "Physics", "RigidBodyPhysics", "make_physics"]


def make_physics(backend: str, state: FleetState, params: PhysicalParams, first_order: np.ndarray) -> Physics:
    """The fleet's physics: "numpy" (the reference) or "compiled" (numba, imported only then)."""
    if backend == "numpy":
        return RigidBodyPhysics(state, params, first_order)
    if backend == "compiled":
        from firmware_sim.physics.compiled import CompiledRigidBodyPhysics

        return CompiledRigidBodyPhysics(state, params, first_order)
    raise ValueError(f"unknown physics backend {backend!r}")
