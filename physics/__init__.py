"""physics: the vectorised Newton scene of two quadrupeds pushing a box (see :class:`TransportEnv`)."""

import warp as wp

wp.config.log_level = 30  # warnings and errors only: keeps JSON output on stdout clean

from physics.config import CONTACT_MODES, SCENARIOS, SOLVERS, EnvConfig  # noqa: E402
from physics.env import ROBOT_ENVS, TransportEnv  # noqa: E402
from physics.legged_env import LeggedTransportEnv  # noqa: E402

ROBOT_ENVS["legged"] = LeggedTransportEnv  # TransportEnv(EnvConfig(robot="legged")) builds this subclass

__all__ = ["EnvConfig", "LeggedTransportEnv", "TransportEnv", "SCENARIOS", "CONTACT_MODES", "SOLVERS"]
