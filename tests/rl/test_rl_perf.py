"""Issue-25 training-rate levers (rl.perf) compute what the default path computes.

- batched frozen priors / discriminators: the same actions and style rewards as one call per net;
- deferred loss reads: the same losses and the same parameters as stock rsl-rl PPO, same seed, and
  the lazy path was taken (rsl-rl's per-minibatch ``.item()`` returned device scalars);
- fused Adam: the same parameters as the unfused Adam (CPU fused kernel, within fp32 rounding);
- TF32 matmuls: on through the rollout and the update, off again afterwards, no effect on CPU numbers;
- bf16 autocast on the CPU: finite losses near fp32's, and with the fp32 output layers the
  unchanged policy's probability ratio stays inside PPO's clip range (without them it does not).
"""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.rl.toy_env import CircleToyEnv

torch.set_num_threads(1)

TOY = dict(num_envs=32, actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32], disc_hidden=[32, 16], latent_dim=4,
           learning_rate=3e-3, init_std=0.1, num_mini_batches=4, num_learning_epochs=2, gamma=0.95,
           gradient_penalty=0.1, demo_buffer_size=2000, replay_buffer_size=2000, num_steps_per_env=8,
           init_at_random_ep_len=False)   # the levers' comparisons on the batches these tolerances were set on


def _runner(**kw):
    from fullbody_grasp.rl.runner import ASERunner
    from fullbody_grasp.rl.train import rsl_train_cfg

    torch.manual_seed(0)
    p = cfg_replace(load_config("smoke").hand_prior, **{**TOY, **kw})
    return ASERunner(CircleToyEnv(num_envs=p.num_envs, seed=0), rsl_train_cfg(p), log_dir=None)


def _learn(runner, iterations=2):
    """Train; return the loss dicts of every update and the actor's parameters."""
    alg, seen = runner.alg, []
    upd = alg.update

    def rec():
        out = upd()
        seen.append(out)
        return out

    alg.update = rec
    torch.manual_seed(1)
    runner.learn(iterations)
    return seen, [p.detach().clone() for p in alg.actor.parameters()] + [p.detach().clone() for p in alg.disc.parameters()]


def test_deferred_loss_reads_same_losses_as_stock_ppo(monkeypatch):
    from fullbody_grasp.rl import perf

    item0 = torch.Tensor.item
    stock_losses, stock_params = _learn(_runner())
    lazy = []
    orig = perf.LazyScalar.__init__

    def counting(self, t):
        lazy.append(1)
        orig(self, t)

    monkeypatch.setattr(perf.LazyScalar, "__init__", counting)
    r = _runner(defer_loss_reads=True)
    assert r.alg.defer_loss_reads
    lazy_losses, lazy_params = _learn(r)
    # rsl-rl reads value, surrogate and entropy once per minibatch: 3 x epochs x minibatches per update
    assert len(lazy) >= 3 * TOY["num_learning_epochs"] * TOY["num_mini_batches"] * 2
    assert all(isinstance(v, float) for d in lazy_losses for v in d.values())
    for a, b in zip(stock_losses, lazy_losses):
        assert a.keys() == b.keys()
        for k in a:     # Python float64 sums of fp32 values vs an fp32 sum on the device
            assert b[k] == pytest.approx(a[k], rel=1e-5, abs=1e-7), k
    for a, b in zip(stock_params, lazy_params):   # the reads do not touch the computation
        assert torch.equal(a, b)
    assert torch.Tensor.item is item0      # restored after every update


def test_fused_adam_same_parameters():
    _, plain = _learn(_runner(), iterations=1)
    r = _runner(fused_adam=True)
    assert r.alg.optimizer.defaults.get("fused") and r.alg.disc_optimizer.defaults.get("fused")
    _, fused = _learn(r, iterations=1)
    for a, b in zip(plain, fused):
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)


def test_tf32_lever_is_on_for_the_rollout_and_the_update_only_and_leaves_cpu_numbers_unchanged():
    """The TF32 lever (rl.perf.tf32_matmul) holds through ``learn`` (policy inference in the rollout and
    the update see the same precision), is restored afterwards (evaluation runs in fp32), and on the
    CPU, where cuBLAS is not involved, trains bit for bit like the default."""
    mm = torch.backends.cuda.matmul
    before = mm.fp32_precision

    def record(runner):
        seen = {"act": set(), "update": set()}
        alg = runner.alg
        act, upd = alg.act, alg.update

        def act_rec(obs):
            seen["act"].add(mm.fp32_precision)
            return act(obs)

        def upd_rec():
            seen["update"].add(mm.fp32_precision)
            return upd()

        alg.act, alg.update = act_rec, upd_rec
        return seen

    r_off = _runner()
    seen_off = record(r_off)
    _, p_off = _learn(r_off, iterations=2)
    r_on = _runner(tf32_matmul=True)
    assert r_on.alg.tf32_matmul and not r_off.alg.tf32_matmul
    seen_on = record(r_on)
    _, p_on = _learn(r_on, iterations=2)
    assert seen_on == {"act": {"tf32"}, "update": {"tf32"}}
    assert seen_off == {"act": {before}, "update": {before}} and before != "tf32"
    assert mm.fp32_precision == before          # restored after learn
    for a, b in zip(p_off, p_on):
        assert torch.equal(a, b)


def test_bf16_autocast_cpu_update_close_to_fp32():
    fp32, _ = _learn(_runner(), iterations=1)
    r = _runner(use_mixed_precision=True)
    assert r.alg.use_mixed_precision
    bf16, _ = _learn(r, iterations=1)
    for k in ("value", "surrogate", "disc_loss", "enc_loss"):
        assert torch.isfinite(torch.tensor(bf16[0][k])), k
        assert bf16[0][k] == pytest.approx(fp32[0][k], rel=0.1, abs=2e-3), k


def test_bf16_rollout_and_update_agree_ratio_of_unchanged_policy_is_one():
    """With the lever, the rollout's log-probabilities (DeferredPPO.act under autocast) and the
    update's (rsl-rl's autocast) come from the same bf16 network: the ratio of the unchanged policy
    is 1 (within bf16 rounding). rsl-rl's flag alone (rollout in fp32, update in bf16) moves it well away from 1 at the
    priors' constant std: the reason act is autocast too."""
    from rsl_rl.algorithms import PPO

    from fullbody_grasp.rl.ase import with_latent

    r = _runner(use_mixed_precision=True, init_std=0.055, actor_hidden_dims=[256, 256])
    alg, env = r.alg, r.env
    with torch.no_grad():
        for p in alg.actor.parameters():
            p.mul_(3.0)                  # means of order 1, as a trained policy's
    obs = env.get_observations().to(alg.device)
    obs_z = with_latent(obs, alg.latents)

    def ratio_dev(rollout):
        with torch.inference_mode():
            torch.manual_seed(3)
            actions = rollout().clone()
            lp_rollout = alg.transition.actions_log_prob.clone().float()
            with alg.autocast():         # the update's recomputation (PPO.update under rsl-rl's autocast)
                alg.actor(obs_z, stochastic_output=True)
                lp_update = alg.actor.get_output_log_prob(actions).float()
        return float((torch.exp(lp_update - lp_rollout) - 1).abs().mean())

    with_lever = ratio_dev(lambda: alg.act(obs))                 # ASE.act -> DeferredPPO.act (autocast)
    flag_only = ratio_dev(lambda: PPO.act(alg, obs_z))           # stock act, fp32 rollout
    # measured on this toy (2-D action): 0.001 with the lever, 0.029 with rsl-rl's flag alone
    assert with_lever < 5e-3 and with_lever < flag_only / 10, (with_lever, flag_only)


def _prior(obs_dim, latent, n_act, hidden, seed):
    from fullbody_grasp.rl.hierarchical import FrozenPrior

    torch.manual_seed(seed)
    p = FrozenPrior(obs_dim, latent, n_act, hidden, "relu", True)
    with torch.no_grad():
        for q in p.parameters():
            q.normal_(0, 0.3)
        nz = p.actor.obs_normalizer
        nz._mean.normal_(0, 1)          # non-trivial running statistics
        nz._var.uniform_(0.5, 2.0)
        nz._std.copy_(nz._var.sqrt())
    return p


def test_batched_priors_same_actions_as_two_calls():
    from fullbody_grasp.rl.perf import BatchedPriors

    body, hand = _prior(40, 8, 30, [64, 32], 0), _prior(25, 6, 45, [64, 32], 1)
    n = 257
    fb, zb, fh, zh = torch.randn(n, 40), torch.randn(n, 8), torch.randn(n, 25), torch.randn(n, 6)
    want_b, want_h = body.decode(fb, zb), hand.decode(fh, zh)
    got_b, got_h = BatchedPriors(body, hand).decode(fb, zb, fh, zh)
    assert got_b.shape == want_b.shape and got_h.shape == want_h.shape
    torch.testing.assert_close(got_b, want_b, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(got_h, want_h, rtol=1e-5, atol=1e-5)
    assert not torch.equal(got_b[:, :30], got_h[:, :30])   # not one prior's output twice
    with pytest.raises(ValueError, match="hidden sizes differ"):
        BatchedPriors(body, _prior(25, 6, 45, [64, 16], 2))


def test_batched_discriminators_same_style_rewards():
    from fullbody_grasp.rl.hierarchical import FrozenDiscriminator
    from fullbody_grasp.rl.perf import BatchedDiscriminators

    torch.manual_seed(0)
    db, dh = FrozenDiscriminator(50, [64, 32], 8, cond_dim=6), FrozenDiscriminator(34, [64, 32], 8)
    for d in (db, dh):
        with torch.no_grad():
            for q in d.parameters():
                q.normal_(0, 0.3)
        d.net.update_normalization(3.0 * torch.randn(500, d.net.trunk[0].in_features) + 1.0)
    pb, ph = torch.randn(300, 50), torch.randn(300, 34)
    sb, sh = BatchedDiscriminators(db, dh).styles(pb, ph, 1e-4)
    torch.testing.assert_close(sb, db.style(pb, 1e-4), rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(sh, dh.style(ph, 1e-4), rtol=1e-5, atol=1e-5)


def test_hierarchical_env_batched_low_level_actions():
    """HierarchicalVecEnv.low_level_actions: the batched path gives the per-prior path's actions."""
    from tensordict import TensorDict

    from fullbody_grasp.rl.hierarchical import HierarchicalVecEnv

    body, hand = _prior(40 + 6, 8, 30, [64, 32], 0), _prior(25, 6, 45, [64, 32], 1)
    n = 64

    class Base:
        num_envs, device, cfg, max_episode_length, episode_length_buf = n, "cpu", {}, 10, torch.zeros(n)

        def get_observations(self):
            return TensorDict({"prior_body": torch.randn(n, 40), "prior_hand": torch.randn(n, 25),
                               "targets_gt": torch.randn(n, 6), "tguid_active": (torch.rand(n, 1) > 0.5).float()},
                              batch_size=[n])

    env = HierarchicalVecEnv(Base(), body, hand)
    obs, act = env.get_observations(), torch.randn(n, env.num_actions)
    want = env.low_level_actions(act, obs)
    env.batch_frozen_nets()
    got = env.low_level_actions(act, obs)
    torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)
