"""GAE and returns against values computed by hand (see the comments for the arithmetic)."""

import torch

from rl.storage import RolloutStorage, compute_gae

GAMMA, LAM = 0.9, 0.5


def _rollout():
    # 2 environments, 3 steps, 2 robots. Env 0 times out at step 1 (V(final obs) = 10);
    # env 1 terminates at step 1 (no bootstrap).
    rewards = torch.tensor([[[1.0, 3.0]] * 2, [[2.0, 0.0]] * 2, [[0.0, 4.0]] * 2])  # [T=3, N=2, R=2]
    values = torch.tensor([[1.0, 1.0], [2.0, 2.0], [0.5, 0.5]])
    dones = torch.tensor([[False, False], [True, True], [False, False]])
    bootstrap = torch.tensor([[0.0, 0.0], [10.0, 0.0], [0.0, 0.0]])
    last_values = torch.tensor([3.0, 3.0])
    return rewards, values, dones, bootstrap, last_values


def test_gae_with_mid_rollout_time_out_and_termination():
    advantages, returns = compute_gae(*_rollout(), gamma=GAMMA, lam=LAM)
    # t=2: delta = r + 0.9*3 - 0.5 = r + 2.2                    -> A2 = (2.2, 6.2) in both envs
    # t=1, time-out:    delta = r + 0.9*10 - 2 = r + 7, no carry -> A1 = (9, 7)
    # t=1, terminated:  delta = r - 2, no carry                  -> A1 = (0, -2)
    # t=0: delta = r + 0.9*2 - 1 = r + 0.8 = (1.8, 3.8); A0 = delta + 0.45*A1
    #      time-out env: (1.8 + 4.05, 3.8 + 3.15) = (5.85, 6.95); terminated env: (1.8, 2.9)
    expected = torch.tensor([[[5.85, 6.95], [1.8, 2.9]],
                             [[9.0, 7.0], [0.0, -2.0]],
                             [[2.2, 6.2], [2.2, 6.2]]])
    torch.testing.assert_close(advantages, expected)
    # R_hat = V + mean over robots of A: (1 + 6.4, 1 + 2.35), (2 + 8, 2 - 1), (0.5 + 4.2, 0.5 + 4.2)
    torch.testing.assert_close(returns, torch.tensor([[7.4, 3.35], [10.0, 1.0], [4.7, 4.7]]))


def test_lambda_one_gives_discounted_returns():
    rewards, values, dones, bootstrap, last_values = _rollout()
    advantages, returns = compute_gae(rewards, values, dones, bootstrap, last_values, gamma=GAMMA, lam=1.0)
    # Env 0 with lam = 1: the return of each robot from t=0 is r0 + 0.9*(r1 + 0.9*10) (episode ends at t=1)
    robot_returns_t0 = torch.tensor([1.0 + 0.9 * (2.0 + 9.0), 3.0 + 0.9 * (0.0 + 9.0)])
    torch.testing.assert_close(advantages[0, 0] + values[0, 0], robot_returns_t0)
    torch.testing.assert_close(returns[0, 0], robot_returns_t0.mean())


def test_storage_computes_the_same_and_minibatches_cover_every_sample():
    rewards, values, dones, bootstrap, last_values = _rollout()
    storage = RolloutStorage(3, 2, {"leader": 1, "follower": 1, "critic": 1})
    for t in range(3):
        obs = {k: torch.full((2, 1), float(10 * t)) + torch.arange(2.0)[:, None] for k in ("leader", "follower", "critic")}
        storage.add(obs, torch.zeros(2, 2, 3), torch.zeros(2, 2), values[t], values[t], rewards[t], dones[t],
                    bootstrap[t])
    storage.compute_returns(last_values, GAMMA, LAM)
    expected_adv, expected_ret = compute_gae(rewards, values, dones, bootstrap, last_values, GAMMA, LAM)
    torch.testing.assert_close(storage.advantages, expected_adv)
    seen = torch.cat([b["obs/leader"][:, 0] for b in storage.mini_batches(3, 1, torch.Generator().manual_seed(0))])
    assert sorted(seen.tolist()) == [0.0, 1.0, 10.0, 11.0, 20.0, 21.0]
