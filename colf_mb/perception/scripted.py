"""A scripted pusher that acts on the observations only (o_obj, o_goal of each robot).

It exists to exercise perception in closed loop (benchmarks, checks): each robot walks to a point
0.75 m behind the box on the side away from its goal estimate (the two robots 0.2 m apart sideways),
then pushes toward the goal at 0.5 m/s while turning to face the box. It is not a policy of the paper.
"""

from __future__ import annotations

import torch

APPROACH_M = 0.75
SIDE_M = 0.2
PUSH_SPEED = 0.5
GAIN = 1.5


class ObservationPusher:
    name = "scripted_pusher"
    follower_observes_goal = True
    """Both robots read o_goal (``symmetric``), so under perception both search for the goal."""

    def reset(self, env, env_ids=None) -> None:
        pass

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        sym = obs["symmetric"]
        o_obj, o_goal = sym[..., 0:2], sym[..., 2:4]
        to_goal = o_goal - o_obj
        d = to_goal / to_goal.norm(dim=-1, keepdim=True).clamp(min=1e-6)
        side = torch.stack([-d[..., 1], d[..., 0]], -1) * torch.tensor([SIDE_M, -SIDE_M], device=sym.device)[None, :, None]
        approach = o_obj - APPROACH_M * d + side
        far = approach.norm(dim=-1, keepdim=True) > 0.15
        v = torch.where(far, GAIN * approach, PUSH_SPEED * d)
        wz = GAIN * torch.atan2(o_obj[..., 1], o_obj[..., 0])
        return torch.cat([v.clamp(-1, 1), wz.clamp(-1, 1)[..., None]], -1)
