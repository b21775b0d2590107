"""The force-feedback follower law, written once for torch (the controller) and CasADi (the
leader's model of its partner).

After Wang and Schwager, "Kinematic multi-robot manipulation with no communication using force
feedback" (ICRA 2016): a follower knows neither the goal nor the leader's intent; it senses how
the object moves at its own contact and pushes along that motion, so that its effort adds to the
leader's (their force-amplification law f_i = k v_i, v_i the object's velocity at follower i's
contact).

Our robots are velocity-commanded through a locomotion layer with a load observer (see
``physics.kernels.base_robot_drive``): the applied planar force is
``F = m_r (u - v) / tau - l`` (base frame), with ``l`` the observer's load estimate, which is the
force the box exerts on the robot. The observer is integral action: any persistent velocity
error winds the force up to the traction limit, so a follower that only biases its *velocity*
command ends up pushing at full traction whatever the gain. The follower therefore closes the
loop on force, using its own locomotion state (v, l: proprioception, not communication):

    F_des = clip_Fcap(k_f v_c + f_c n),           T_des = clip_Tcap(k_t w_obj)
    u_xy  = v_xy + tau / m_r (F_des + l_xy),     u_w   = w + tau / I_r (T_des + l_z)

which makes the applied drive force equal F_des. v_c [m/s] (2): the object's velocity at the
follower's contact point in the follower's base frame; w_obj [rad/s]: the object's yaw rate;
n (2): unit vector from the follower to the object centre (its o_obj direction); v, w: the
follower's own base-frame velocity; l (3): its load estimate; clip_c: norm clip at c.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.options import StrictOptions


@dataclass(frozen=True)
class FollowerGains(StrictOptions):
    """Gains of the force-feedback follower (SI units).

    force_gain k_f [N s/m]: push force per unit of sensed contact velocity (Wang & Schwager's k);
    contact_force f_c [N]: constant push toward the object centre that keeps a free contact closed;
    force_cap [N]: largest push (below the traction limit, so the leader keeps authority);
    torque_gain k_t [N m s/rad]: yaw torque per unit of sensed object yaw rate; torque_cap [N m];
    relief_tilt_start, relief_tilt_end [rad]: tilt relief, a reflex on the follower's own IMU (the
    angle between its trunk's up axis and the vertical): the push is scaled by
    clip((relief_tilt_end - tilt) / (relief_tilt_end - relief_tilt_start), 0, 1), so a follower
    that starts to tip stops pushing (both 0: off; a robot that cannot tip, ``base``, is never
    relieved). The leader's model of the follower assumes the full push.

    Defaults are the ``base`` robot's; :data:`ROBOT_FOLLOWER_GAINS` holds each robot model's.
    """

    force_gain: float = 60.0
    contact_force: float = 5.0
    force_cap: float = 60.0
    torque_gain: float = 5.0
    torque_cap: float = 8.0
    relief_tilt_start: float = 0.0
    relief_tilt_end: float = 0.0

    option_noun = "follower gain"
    positive = ("force_cap", "torque_cap")

    def __post_init__(self) -> None:
        super().__post_init__()
        a, b = self.relief_tilt_start, self.relief_tilt_end
        if (a, b) != (0.0, 0.0) and not a < b <= math.pi / 2:
            raise ValueError(f"relief_tilt_start < relief_tilt_end <= pi/2 [rad] (or both 0: off), got {a!r} and {b!r}")

    def tilt_relief(self, tilt):
        """Scale [0, 1] of the push at ``tilt`` [rad] (a tensor), 1 where relief is off."""
        if self.relief_tilt_end == 0.0:
            return tilt * 0.0 + 1.0
        return ((self.relief_tilt_end - tilt) / (self.relief_tilt_end - self.relief_tilt_start)).clamp(0.0, 1.0)



LEGGED_FOLLOWER_GAINS = FollowerGains(force_gain=200.0, contact_force=60.0, force_cap=80.0, torque_gain=0.0,
                                      relief_tilt_start=math.radians(8.0), relief_tilt_end=math.radians(20.0))
"""The follower's gains on the legged robot (``EnvConfig(robot="legged")``), chosen by measurement
(2026-12-18, AMD EPYC, lf_mpc, legged, attached, one_goal; docs/results.md, "transfer", and the
sweep in docs/results/transfer_cpu_2026-12-18_legged_follower/). With the ``base`` gains the
follower adds force only once the box moves: on legs the leader alone delivers about 50-70 N,
about the 54 N friction of the 11 kg box, so the composite crept and the follower never helped
(SR<0.65 0.00). A constant push f_c of 60 N and a motion gain k_f of 200 N s/m (cap 80 N, below
the about 100 N the trot's two stance feet can transmit) move the box from rest; the yaw-torque
term is off because the legs' load observer is horizontal only (no yaw load l_z to close the
torque loop, so k_t w_obj was open positive feedback on the box's yaw rate). SR<0.65 measured:
f_c 60: 0.93 (100 trials, seed 0); f_c 50: 0.95 / 0.95 / 0.90 (20 trials, seeds 0/1/2) and 0.89
(100 trials, seed 0, every failure stalled 0.65-0.68 m short); f_c 40: 0.95 / 0.80 / 1.00;
f_c 30: 0.80 / 0.55; low-pass filters on the follower's velocity and load only added falls. The
leader's model of the follower uses the same gains; it assumes the uncapped linear law, which
overestimates the push above 0.1 m/s of box speed (a stated model error, corrected by re-planning).

Tilt relief 8-20 deg (2026-12-18, docs/results/transfer_cpu_2026-12-18_tilt_relief/): on two goals
in attached contact the latched follower, pushing hard while the leader turns the composite,
tipped in 25-40 % of episodes (SR<0.65 0.15-0.20). Fading its push out between 8 and 20 deg of its
own tilt: two goals 0.50 / 0.75 (20 trials, seeds 0 / 1) and 0.50 (40 trials, seed 2, held out),
falls 5-7.5 %; one goal at 100 trials 0.92 (seed 1; 0.92 without) and 0.87 (seed 2; 0.90
without), falls 1-2 % (2-6 % without)."""

ROBOT_FOLLOWER_GAINS = {"base": FollowerGains(), "legged": LEGGED_FOLLOWER_GAINS}
"""The follower's default gains per robot model (``EnvConfig.robot``); explicit gains override them."""


def follower_gains_for(robot: str) -> FollowerGains:
    """Default :class:`FollowerGains` of robot model ``robot``; raises listing the known models."""
    if robot not in ROBOT_FOLLOWER_GAINS:
        raise ValueError(f"no follower gains for robot model {robot!r}; valid: {sorted(ROBOT_FOLLOWER_GAINS)}")
    return ROBOT_FOLLOWER_GAINS[robot]


def follower_push_unclipped(gains: FollowerGains, vcx, vcy, w_obj, nx, ny):
    """Desired push (F_x, F_y [N], T_z [N m]) before the caps: (k_f v_c + f_c n, k_t w_obj).

    Elementwise arithmetic only, so torch tensors and CasADi symbols both work (the leader's
    NMPC uses this linear form: with the box speed bound of the NMPC, k_f v + f_c stays below the
    force cap, where the follower's law is exactly this).
    """
    return (gains.force_gain * vcx + gains.contact_force * nx,
            gains.force_gain * vcy + gains.contact_force * ny,
            gains.torque_gain * w_obj)
