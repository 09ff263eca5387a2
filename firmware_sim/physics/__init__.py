"""Vehicle physics behind one Protocol, vectorised over the fleet (arrays shaped (n, ...))."""

from firmware_sim.physics.rigid_body import RigidBodyPhysics
from firmware_sim.physics.state import ActuatorCommands, FleetState, PhysicalParams, Physics

__all__ = ["ActuatorCommands", "FleetState", "PhysicalParams", "Physics", "RigidBodyPhysics"]
