"""L_CE against the closed-form Gaussian NLL; where its gradient goes; PPO loss values."""

import math

import pytest
import torch

from rl import checkpoint as ckpt
from rl.algorithm import MAPPO, bound_loss, clipped_surrogate_loss, clipped_value_loss, cross_entropy_loss
from rl.config import TrainConfig
from rl.storage import RolloutStorage

DIMS = {"leader": 13, "follower": 11, "critic": 15}


def test_cross_entropy_equals_closed_form_gaussian_nll():
    mean = torch.tensor([[0.0, 1.0, -1.0]])
    std = torch.tensor([1.0, 0.5, 2.0])
    leader_action = torch.tensor([[1.0, 1.0, 1.0]])
    # Per component 0.5*((a-mu)/sigma)^2 + log(sigma) + 0.5*log(2*pi):
    half_log_2pi = 0.5 * math.log(2 * math.pi)
    expected = (0.5 + 0.0 + half_log_2pi) + (0.0 + math.log(0.5) + half_log_2pi) + (0.5 + math.log(2.0) + half_log_2pi)
    loss = cross_entropy_loss(mean, std.log(), leader_action)
    assert loss.item() == pytest.approx(expected, rel=1e-6)
    assert loss.item() == pytest.approx(3.756815599614018, rel=1e-6)


def test_cross_entropy_is_batch_mean_and_matches_torch_normal():
    g = torch.Generator().manual_seed(1)
    mean, log_std, action = torch.randn(64, 3, generator=g), 0.3 * torch.randn(3, generator=g), torch.randn(64, 3, generator=g)
    reference = -torch.distributions.Normal(mean, log_std.exp()).log_prob(action).sum(-1).mean()
    torch.testing.assert_close(cross_entropy_loss(mean, log_std, action), reference)


def _algorithm_and_batch(method="colf", samples=32, update_precision="float32", action_bound=None, **fields):
    torch.manual_seed(0)
    cfg = TrainConfig.from_flat(method=method, num_envs=samples, num_steps_per_env=1, num_mini_batches=1,
                      update_precision=update_precision, **fields)
    model = ckpt.build_model(cfg, DIMS)
    alg = MAPPO(model, cfg, ce_coef=0.03 if method == "colf" else 0.0, action_bound=action_bound)
    storage = RolloutStorage(1, samples, DIMS)
    obs = {k: torch.randn(samples, d) for k, d in DIMS.items()}
    actions, log_probs = alg.act(obs["leader"], obs["follower"])
    values, values_normalized = alg.values(obs["critic"])
    storage.add(obs, actions, log_probs, values, values_normalized, torch.randn(samples, 2),
                torch.zeros(samples, dtype=torch.bool), torch.zeros(samples))
    storage.compute_returns(torch.zeros(samples), 0.99, 0.95)
    batch = next(storage.mini_batches(1, 1))
    return alg, batch


def _grads(module):
    return [p.grad for p in module.parameters()]


def test_cross_entropy_gradient_reaches_follower_only():
    alg, batch = _algorithm_and_batch()
    losses = alg.compute_losses(batch, batch["advantages"])
    losses["cross_entropy"].backward()
    model = alg.model
    assert all(g is None or g.abs().max() == 0 for g in _grads(model.leader)), "L_CE reached the leader"
    assert all(g is None or g.abs().max() == 0 for g in _grads(model.critic)), "L_CE reached the critic"
    trunk = [p.grad for p in model.follower.net.parameters()]
    assert all(g is not None and g.abs().max() > 0 for g in trunk)
    assert model.follower.aux_log_std.grad.abs().max() > 0
    # The leader's sampled action in the batch is a constant target: no graph behind it.
    assert not batch["actions"].requires_grad


def test_lambda_changes_follower_gradient_but_not_leader_gradient():
    alg, batch = _algorithm_and_batch()
    adv = batch["advantages"]

    def total_grads(ce_coef):
        alg.model.zero_grad(set_to_none=True)
        alg.ce_coef = ce_coef
        alg.total_loss(alg.compute_losses(batch, adv)).backward()
        return ([p.grad.clone() for p in alg.model.leader.parameters()],
                [p.grad.clone() for p in alg.model.follower.net.parameters()])

    leader_with, follower_with = total_grads(0.03)
    leader_without, follower_without = total_grads(1e-12)
    for a, b in zip(leader_with, leader_without):
        torch.testing.assert_close(a, b)
    assert any((a - b).abs().max() > 1e-6 for a, b in zip(follower_with, follower_without))


def test_mappo_follower_has_no_auxiliary_head_and_positive_lambda_is_refused():
    alg, batch = _algorithm_and_batch("mappo")
    assert "cross_entropy" not in alg.compute_losses(batch, batch["advantages"])
    with pytest.raises(ValueError, match="colf"):
        ckpt.build_model(TrainConfig(method="mappo", ce_coef=0.1), DIMS)


def test_bound_loss_by_hand():
    # bound (1, 1, 0.5): row 1 exceeds by 1.5 (vx) and 0.25 (wz); row 2 lies inside
    mean = torch.tensor([[2.5, -0.3, -0.75], [0.9, -1.0, 0.5]])
    expected = (1.5 ** 2 + 0.25 ** 2 + 0.0) / 2
    assert bound_loss(mean, torch.tensor([1.0, 1.0, 0.5])).item() == pytest.approx(expected)
    assert bound_loss(mean.clamp(-0.5, 0.5), torch.tensor([1.0, 1.0, 0.5])).item() == 0.0


def test_clipped_ce_target_is_the_clipped_sampled_action_and_bound_loss_enters_the_total():
    bound = torch.tensor([0.2, 0.2, 0.2])  # small, so that some of the sampled leader actions lie past it
    alg, batch = _algorithm_and_batch(action_bound=bound, ce_target="clipped", bound_loss_coef=0.5)
    assert (batch["actions"][:, 0].abs() > 0.2).any()
    losses = alg.compute_losses(batch, batch["advantages"])
    aux_mean = alg.model.follower.heads(batch["obs/follower"])[1]
    clipped = batch["actions"][:, 0].clamp(-0.2, 0.2)
    torch.testing.assert_close(losses["cross_entropy"], cross_entropy_loss(aux_mean, alg.model.follower.aux_log_std, clipped))
    raw = cross_entropy_loss(aux_mean, alg.model.follower.aux_log_std, batch["actions"][:, 0])
    assert (losses["cross_entropy"] - raw).abs() > 1e-3
    for robot, actor in (("leader", alg.model.leader), ("follower", alg.model.follower)):
        torch.testing.assert_close(losses[f"bound_{robot}"], bound_loss(actor.heads(batch[f"obs/{robot}"])[0], bound))
    without = dict(losses, bound_leader=torch.zeros(()), bound_follower=torch.zeros(()))
    torch.testing.assert_close(alg.total_loss(losses) - alg.total_loss(without),
                               0.5 * (losses["bound_leader"] + losses["bound_follower"]))
    # the default target is the sampled action itself, and without an action bound there is no bound loss
    alg, batch = _algorithm_and_batch()
    losses = alg.compute_losses(batch, batch["advantages"])
    assert "bound_leader" not in losses
    aux_mean = alg.model.follower.heads(batch["obs/follower"])[1]
    torch.testing.assert_close(losses["cross_entropy"],
                               cross_entropy_loss(aux_mean, alg.model.follower.aux_log_std, batch["actions"][:, 0]))
    with pytest.raises(ValueError, match="need the action bound"):
        _algorithm_and_batch(ce_target="clipped")


def test_clipped_surrogate_and_value_loss_by_hand():
    # ratios e^0 = 1 and e^0.5 = 1.6487 (clipped to 1.2); advantages 2 and 1
    loss = clipped_surrogate_loss(torch.tensor([0.0, 0.5]), torch.zeros(2), torch.tensor([2.0, 1.0]), 0.2)
    assert loss.item() == pytest.approx(-(2.0 + 1.2) / 2)
    # negative advantage: min picks the unclipped 1.6487 * -1
    loss = clipped_surrogate_loss(torch.tensor([0.5]), torch.zeros(1), torch.tensor([-1.0]), 0.2)
    assert loss.item() == pytest.approx(math.exp(0.5))
    # value 1.0 from old 0.0 with clip 0.2 -> clipped 0.2; target 1.0: max(0, 0.64) = 0.64
    assert clipped_value_loss(torch.tensor([1.0]), torch.zeros(1), torch.ones(1), 0.2).item() == pytest.approx(0.64)


def test_bfloat16_update_gives_float32_losses_near_the_float32_ones():
    """update_precision=bfloat16 runs the network passes in bfloat16 (autocast); the losses and
    their gradients stay float32 and within bfloat16's rounding of the float32 ones."""
    reference, batch = _algorithm_and_batch()
    mixed, _ = _algorithm_and_batch(update_precision="bfloat16")
    mixed.model.load_state_dict(reference.model.state_dict())
    exact = reference.compute_losses(batch, batch["advantages"])
    rounded = mixed.compute_losses(batch, batch["advantages"])
    for name in ("surrogate_leader", "surrogate_follower", "cross_entropy", "value"):
        assert rounded[name].dtype == torch.float32, name
        assert rounded[name].item() == pytest.approx(exact[name].item(), rel=0.05, abs=0.02), name
    mixed.total_loss(rounded).backward()
    reference.total_loss(exact).backward()
    for a, b in zip(mixed.model.parameters(), reference.model.parameters()):
        assert a.dtype == torch.float32 and a.grad.dtype == torch.float32
    cosine = torch.nn.functional.cosine_similarity(
        torch.cat([p.grad.flatten() for p in mixed.model.critic.parameters()]),
        torch.cat([p.grad.flatten() for p in reference.model.critic.parameters()]), dim=0)
    assert cosine > 0.99


@pytest.mark.parametrize("flags, expected", [({"avx2", "fma"}, "float32"), ({"avx2", "avx512f", "amx_bf16"}, "bfloat16"),
                                             ({"avx512f", "avx512_bf16"}, "bfloat16")])
def test_auto_update_precision_picks_bfloat16_only_on_cpus_with_bfloat16_matrix_units(monkeypatch, flags, expected):
    """The default ``auto`` never picks bfloat16 on an AVX2-only CPU (where autocast was 18 times
    slower than float32); explicit choices are kept whatever the CPU."""
    from physics import hardware
    from rl.config import resolve_update_precision

    monkeypatch.setattr(hardware, "cpu_flags", lambda: frozenset(flags))
    assert TrainConfig().update_precision == "auto"
    assert resolve_update_precision("auto", "cpu") == expected
    assert resolve_update_precision("float32", "cpu") == "float32" and resolve_update_precision("bfloat16", "cpu") == "bfloat16"
    alg, _ = _algorithm_and_batch(update_precision="auto")
    assert alg.update_precision == expected
    assert resolve_update_precision("auto", "cuda:0") == "float32"  # launch-bound on a GPU: float32 measured faster
