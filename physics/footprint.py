"""The part of a robot model that the task sees, shared by every model (:mod:`physics.robots`,
:mod:`physics.legged`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotFootprint:
    """What every robot model shares with the task: the standing footprint (placement checks of
    ``TransportEnv.reset_to``, drawing) and the command limits. Go1-sized for both models."""

    length: float = 0.60
    """[m] footprint length incl. the legs' envelope; Go1 is 0.645 m long standing."""
    width: float = 0.30
    """[m] footprint width incl. the legs' envelope; Go1 is 0.28 m wide."""
    max_speed: float = 1.0
    """[m/s] command limit on vx and vy (the CoLF paper's command range)."""
    max_yaw_rate: float = 1.0
    """[rad/s] command limit on wz."""

    @property
    def contact_reach(self) -> float:
        """[m] from the robot's centre, along its heading, to the front of the shapes whose contact
        with the box counts (the contact flags and ``attached`` latching): where a robot docks.
        The single-body robot's collision box spans the footprint: half its length."""
        return 0.5 * self.length
