"""Training-rate levers (issue 25), each behind a config key whose default is today's behaviour.

- ``fused_adam`` (``<section>.ppo.fused_adam``): the policy's and the discriminator's Adam with
  ``fused=True`` (one kernel for all parameters; CUDA, also accepted on CPU by torch >= 2.4).
- ``use_mixed_precision`` (``<section>.ppo.use_mixed_precision``, rsl-rl's own PPO key): bf16
  autocast over PPO's minibatch forward and loss (rsl-rl 5.5.1 ``PPO.update``), and here also over
  the rollout's policy inference (``DeferredPPO.act``) and the discriminator/encoder update's
  forward. The rollout must run under the same autocast: rsl-rl's flag alone recomputes the
  log-probabilities in bf16 against fp32 ones from the rollout, and with the constant std of
  0.05-0.1 a bf16 mean moves a 64-dimensional Gaussian's log-probability enough that the ratio of an
  *unchanged* policy is far from 1 (mean |ratio - 1| 0.05 on a random [256, 256] net, 0.5 with its
  weights x3; PPO clips at 0.2); with both in bf16 it is 0 there, and 0.001 vs 0.029 on the 2-D toy
  of tests/rl/test_rl_perf.py. Evaluation still runs the networks in fp32.
- ``defer_loss_reads`` (``<section>.ppo.defer_loss_reads``): rsl-rl 5.5.1's ``PPO.update`` reads
  its value / surrogate / entropy losses with ``.item()`` after every minibatch, a host
  synchronisation each. It has no hook for this (checked: ``rsl_rl/algorithms/ppo.py``, 5.5.1), so
  ``DeferredPPO.update`` runs the stock update while ``Tensor.item`` called *from that function's
  frame* returns a lazy scalar that keeps the sum on the device; the loss dictionary is read in one
  transfer at the end. Same numbers (tests/rl/test_rl_perf.py); not for multi-GPU runs (rsl-rl reads
  the broadcast learning rate with ``.item()`` in the same frame), where it stays off.
- ``tf32_matmul`` (``<section>.ppo.tf32_matmul``): float32 matrix products on CUDA in TF32 on the
  tensor cores (``torch.backends.cuda.matmul.fp32_precision = "tf32"``, torch's new API; mixing it
  with the legacy ``allow_tf32`` flag raises in torch >= 2.9) for the whole of ``runner.learn``:
  rollout inference and update alike, so the rollout's and the update's log-probabilities come
  from the same arithmetic (the reason bf16 autocasts ``act`` too). The previous setting is restored
  after ``learn``; evaluation runs in fp32. TF32 keeps fp32's range with a 10-bit mantissa: the
  numbers change at about 1e-3 relative per product. No effect on the CPU.
- ``batched_frozen_nets`` (``hoi.batched_frozen_nets``): the two frozen priors (body, hand) in one
  batched matrix product per layer instead of two MLP calls, and the two frozen discriminators
  likewise (``BatchedPriors``, ``BatchedDiscriminators``); inputs are zero-padded to the wider
  prior's width, which adds exact zeros. Same actions / style rewards within fp32 rounding.
"""
from __future__ import annotations

import contextlib
import sys

import torch
import torch.nn as nn
from rsl_rl.algorithms import PPO

from .style import style_reward

PERF_KEYS = ("fused_adam", "defer_loss_reads", "use_mixed_precision", "tf32_matmul")


def adam(params, lr: float, fused: bool = False, cls=torch.optim.Adam):
    """``cls(params, lr=lr)``, fused when asked (``torch.optim.Adam(fused=True)``)."""
    return cls(params, lr=lr, fused=True) if fused else cls(params, lr=lr)


@contextlib.contextmanager
def tf32_matmul(enabled: bool):
    """While active and ``enabled``, CUDA float32 matmuls run in TF32; the previous precision is
    restored on exit (a no-op when not ``enabled``)."""
    if not enabled:
        yield
        return
    mm = torch.backends.cuda.matmul
    prev = mm.fp32_precision
    mm.fp32_precision = "tf32"
    try:
        yield
    finally:
        mm.fp32_precision = prev


# ---- deferred loss reads --------------------------------------------------------------------------
class LazyScalar:
    """A device scalar standing in for a Python float inside rsl-rl's loss sums (+, /)."""

    __slots__ = ("t",)

    def __init__(self, t: torch.Tensor):
        self.t = t

    @staticmethod
    def _v(x):
        return x.t if isinstance(x, LazyScalar) else x

    def __add__(self, other):
        return LazyScalar(self.t + self._v(other))

    __radd__ = __add__

    def __truediv__(self, n):
        return LazyScalar(self.t / self._v(n))

    def __float__(self) -> float:
        return float(self.t)


_PPO_UPDATE_CODE = PPO.update.__code__


@contextlib.contextmanager
def deferred_item_reads():
    """While active, ``Tensor.item()`` called directly from ``rsl_rl``'s ``PPO.update`` returns a
    ``LazyScalar`` (detached); every other ``.item()`` call is untouched."""
    orig = torch.Tensor.item

    def item(self):
        if sys._getframe(1).f_code is _PPO_UPDATE_CODE:
            return LazyScalar(self.detach().float())
        return orig(self)

    torch.Tensor.item = item
    try:
        yield
    finally:
        torch.Tensor.item = orig


def resolve(d: dict) -> dict:
    """Replace every ``LazyScalar`` value of ``d`` by its float, in one device-to-host transfer."""
    keys = [k for k, v in d.items() if isinstance(v, LazyScalar)]
    if keys:
        vals = torch.stack([d[k].t.reshape(()) for k in keys]).tolist()
        d = {**d, **dict(zip(keys, vals))}
    return d


class DeferredPPO(PPO):
    """rsl-rl's PPO with the levers above: ``perf_cfg`` = {fused_adam, defer_loss_reads, tf32_matmul} (all
    False = stock PPO); ``use_mixed_precision`` is rsl-rl's own argument (here also over ``act``)."""

    def __init__(self, actor, critic, storage, *, perf_cfg: dict | None = None, **ppo_kwargs):
        super().__init__(actor, critic, storage, **ppo_kwargs)
        p = dict(perf_cfg or {})
        unknown = set(p) - set(PERF_KEYS)
        if unknown:
            raise KeyError(f"perf_cfg: unknown keys {sorted(unknown)} (known: {PERF_KEYS})")
        self.fused_adam = bool(p.get("fused_adam", False))
        self.defer_loss_reads = bool(p.get("defer_loss_reads", False))
        self.tf32_matmul = bool(p.get("tf32_matmul", False))   # applied by rl.runner.ASERunner.learn

    def autocast(self):
        """bf16 autocast on this algorithm's device when ``use_mixed_precision``, else a no-op."""
        return torch.autocast(device_type=torch.device(self.device).type, dtype=torch.bfloat16,
                              enabled=bool(self.use_mixed_precision))

    def act(self, obs):
        if not self.use_mixed_precision:
            return super().act(obs)
        with self.autocast():
            return super().act(obs).float()

    def policy_adam(self, cls=torch.optim.Adam):
        """A fresh Adam over PPO's parameters (same groups' params, same lr), fused if configured."""
        return adam([p for g in self.optimizer.param_groups for p in g["params"]], self.learning_rate,
                    self.fused_adam, cls)

    def update(self) -> dict[str, float]:
        if not self.defer_loss_reads or self.is_multi_gpu:
            return super().update()
        with deferred_item_reads():
            out = super().update()
        return resolve(out)


# ---- batched frozen networks ----------------------------------------------------------------------
def _linears(seq: nn.Module) -> tuple[list, list]:
    """(Linear layers, the activation after each but the last) of an MLP Sequential that is exactly
    Linear, act, Linear, act, ..., Linear (rsl-rl's MLP without last activation; our trunk + head)."""
    mods = list(seq)
    lins, acts = mods[0::2], mods[1::2]
    if not mods or len(mods) % 2 == 0 or any(type(m) is not nn.Linear and not isinstance(m, nn.Linear) for m in lins) \
            or any(isinstance(a, nn.Linear) for a in acts):
        raise ValueError(f"StackedMLP: expected Linear, activation, ..., Linear; got {[type(m).__name__ for m in mods]}")
    return lins, acts


class StackedMLP(nn.Module):
    """K MLPs with the same hidden sizes and activation, evaluated by one ``baddbmm`` per layer.
    Input widths and output widths may differ: the first weight is zero-padded to the widest
    input, the last to the widest output (sliced off again)."""

    def __init__(self, mlps: list, activations: list | None = None):
        super().__init__()
        layer_lists = [_linears(m) for m in mlps]
        hidden = [[lin.out_features for lin in ls[:-1]] for ls, _ in layer_lists]
        if any(h != hidden[0] for h in hidden):
            raise ValueError(f"StackedMLP: the networks' hidden sizes differ ({hidden}): batch only networks of one "
                             "architecture (priors.*.ppo.actor_hidden_dims / disc_hidden)")
        kinds = [[type(a) for a in acts] for _, acts in layer_lists]
        if any(k != kinds[0] for k in kinds):
            raise ValueError(f"StackedMLP: the networks' activations differ ({kinds})")
        self.acts = nn.ModuleList(layer_lists[0][1]) if activations is None else nn.ModuleList(activations)
        self.in_dims = [ls[0].in_features for ls, _ in layer_lists]
        self.out_dims = [ls[-1].out_features for ls, _ in layer_lists]
        n_layers = len(layer_lists[0][0])
        ws, bs = [], []
        for li in range(n_layers):
            rows = max(ls[li].out_features for ls, _ in layer_lists)
            cols = max(ls[li].in_features for ls, _ in layer_lists)
            w = torch.zeros(len(mlps), rows, cols, dtype=layer_lists[0][0][li].weight.dtype,
                            device=layer_lists[0][0][li].weight.device)
            b = torch.zeros(len(mlps), 1, rows, dtype=w.dtype, device=w.device)
            for k, (ls, _) in enumerate(layer_lists):
                lin = ls[li]
                w[k, :lin.out_features, :lin.in_features] = lin.weight.detach()
                if lin.bias is not None:
                    b[k, 0, :lin.out_features] = lin.bias.detach()
            ws.append(w.transpose(1, 2).contiguous())   # (K, in, out): x @ W^T
            bs.append(b)
        self.ws = nn.ParameterList([nn.Parameter(w, requires_grad=False) for w in ws])
        self.bs = nn.ParameterList([nn.Parameter(b, requires_grad=False) for b in bs])

    @torch.no_grad()
    def forward(self, xs: list) -> list:
        n = xs[0].shape[0]
        if any(x.shape[0] != n for x in xs):
            raise ValueError("StackedMLP: every input needs the same batch size")
        width = self.ws[0].shape[1]
        h = torch.stack([nn.functional.pad(x, (0, width - x.shape[-1])) for x in xs])
        last = len(self.ws) - 1
        for i, (w, b) in enumerate(zip(self.ws, self.bs)):
            h = torch.baddbmm(b, h, w)
            if i < last:
                h = self.acts[i](h)
        return [h[k, :, :d] for k, d in enumerate(self.out_dims)]


class BatchedPriors(nn.Module):
    """The body and hand ``FrozenPrior`` decoded in one stacked MLP call: ``decode(feats_b, z_b,
    feats_h, z_h) -> (a_b, a_h)``, each prior's own input normalisation and output mapping kept."""

    def __init__(self, body, hand):
        super().__init__()
        self.body, self.hand = body, hand
        self.stack = StackedMLP([body.actor.mlp, hand.actor.mlp])

    def _latent(self, prior, feats, z):
        from tensordict import TensorDict

        from .ase import LATENT_GROUP   # lazy: rl.ase imports this module (DeferredPPO)

        return prior.actor.get_latent(TensorDict({"policy": feats, LATENT_GROUP: z}, batch_size=[feats.shape[0]]))

    @torch.no_grad()
    def decode(self, feats_b, z_b, feats_h, z_h):
        lb, lh = self._latent(self.body, feats_b, z_b), self._latent(self.hand, feats_h, z_h)
        ob, oh = self.stack([lb, lh])
        out = []
        for prior, o in ((self.body, ob), (self.hand, oh)):
            d = prior.actor.distribution
            out.append(d.deterministic_output(o) if d is not None else o)
        return out[0], out[1]


class BatchedDiscriminators(nn.Module):
    """The body and hand ``FrozenDiscriminator`` in one stacked call: ``styles(pair_b, pair_h, eps)
    -> (style_b, style_h)`` = -log(max(1 - sigmoid(D), eps)) of each, own input normalisation kept."""

    def __init__(self, disc_b, disc_h):
        super().__init__()
        self.disc_b, self.disc_h = disc_b, disc_h
        nets = [disc_b.net, disc_h.net]
        self.stack = StackedMLP([nn.Sequential(*n.trunk, n.disc_head) for n in nets])

    @torch.no_grad()
    def styles(self, pair_b, pair_h, eps: float):
        lb, lh = self.stack([self.disc_b.net.normalize(pair_b), self.disc_h.net.normalize(pair_h)])
        return style_reward(lb.squeeze(-1), eps), style_reward(lh.squeeze(-1), eps)
