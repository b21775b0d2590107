"""physics: the vectorised Newton scene of two quadrupeds pushing a box (see :class:`TransportEnv`)."""

import warp as wp

wp.config.log_level = 30  # warnings and errors only: keeps JSON output on stdout clean

from physics.config import CONTACT_MODES, SCENARIOS, SOLVERS, EnvConfig  # noqa: E402
from physics.env import TransportEnv  # noqa: E402
import physics.legged_env  # noqa: E402,F401  (registers EnvConfig(robot="legged"))

__all__ = ["EnvConfig", "TransportEnv", "SCENARIOS", "CONTACT_MODES", "SOLVERS"]
