"""One declarative term table for every env (hand prior, body prior, hand-object policy): reward terms,
termination terms and named observation pieces (issue 26).

A **reward term** is a pure function, the names of its inputs, and its own parameter block in
``configs/base.yaml`` (weight included)::

    # code: the function (constants come from the block, never written here) and its inputs
    @reward_term("hoi", inputs=("v_o",), source="supp. Regularisation")
    def r_still(v_o, alpha):
        return torch.exp(-alpha * v_o.norm(dim=-1))

    # configs/base.yaml, under the env's ``terms`` section (``hoi.reward.terms``,
    # ``body_prior_reward.terms``, ``hand_prior_reward.terms``):
    r_still: {weight: 0.5, alpha: 2.0}     # <its source>

``inputs`` name the per-step tensors (and shared settings) the env provides (``RewardTable.compute``
lists them when one is missing); every other argument of the function without a default is a key of its
block (an argument with a default that is not an input keeps its default). The
table is the env's ``terms`` section, in its order: a term with a block and no function, or a block
whose keys are not the function's parameters, fails naming the key. ``weight: 0`` drops a term.

One loop (``RewardTable.compute``) calls every term, multiplies it by its weight and sums in the
section's order (total = w_1 t_1, then total + w_k t_k: the float operations of a hand-written sum);
``RewardTable.log`` names the values the same way for every env:

    <prefix><term>            raw term, mean over worlds      (HOI/r_x, /body/r_xi)
    <prefix>weighted/<term>   weight x term                   (HOI/weighted/r_x)
    <prefix>episode/<term>    weight x term summed over each world's last finished episode, mean over
                              worlds (0 until a world finishes one; ``EpisodeSums``)
    <prefix><termination>     share of worlds that termination ends this step (HOI/fell, /body/fell)

``report.figures.CURVE_LABELS`` titles a tag by its last segment (the term name), so a term's curves
need one label entry. **Termination terms** (``termination_term``) are pure functions of named inputs
returning a (W,) bool; their union ends an episode. **Observation groups** (``ObsGroup``) are lists
of named pieces; a group's layout (``ObsGroup.layout``: piece -> slice of the flat vector) is fixed by
the first observation and checked on every later one.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Callable, Mapping, Optional, Sequence

import torch

_REWARDS: dict = {}        # env -> {name: Term}, in registration order
_TERMINATIONS: dict = {}   # env -> {name: Term}
WEIGHT = "weight"


@dataclass(frozen=True)
class Term:
    """A pure function, the names of the inputs it takes from the env, and the names of the parameters
    it takes from its config block (every other argument of the function)."""
    name: str
    func: Callable
    inputs: tuple
    params: tuple
    source: str = ""

    def __call__(self, inputs: Mapping, params: Mapping):
        try:
            args = {k: inputs[k] for k in self.inputs}
        except KeyError as e:
            raise KeyError(f"term '{self.name}' needs input {e.args[0]!r}; the env provides: "
                           f"{', '.join(sorted(inputs))}") from None
        return self.func(**args, **params)


def _term(env: str, registry: dict, func: Callable, inputs: Sequence[str], name: Optional[str], source: str) -> Term:
    name = name or func.__name__
    sig = inspect.signature(func).parameters
    bad = [i for i in inputs if i not in sig]
    if bad:
        raise TypeError(f"term '{name}' ({func.__module__}.{func.__qualname__}): inputs {bad} are not arguments "
                        f"of the function ({', '.join(sig)})")
    params = tuple(p for p, v in sig.items() if p not in inputs and v.default is inspect.Parameter.empty)
    if WEIGHT in params:
        raise TypeError(f"term '{name}': '{WEIGHT}' is the table's, not a parameter of the function")
    t = Term(name, func, tuple(inputs), params, source)
    registry.setdefault(env, {})[name] = t
    return t


def reward_term(env: str, inputs: Sequence[str], name: Optional[str] = None, source: str = ""):
    """Register ``func`` as reward term ``name`` (default: its ``__name__``) of ``env``; a decorator, or
    ``reward_term(env, inputs)(func)`` for an existing function. Its block in the env's ``terms`` section
    puts it in the table."""
    def register(func: Callable) -> Callable:
        _term(env, _REWARDS, func, inputs, name, source)
        return func
    return register


def termination_term(env: str, inputs: Sequence[str], name: Optional[str] = None, source: str = ""):
    """Register ``func`` (-> (W,) bool) as termination ``name`` of ``env`` (its arguments are all inputs)."""
    def register(func: Callable) -> Callable:
        t = _term(env, _TERMINATIONS, func, inputs, name, source)
        if t.params:
            raise TypeError(f"termination '{t.name}': every argument is an input (got parameters {list(t.params)})")
        return func
    return register


def reward_terms(env: str) -> dict:
    """{name: Term} registered for ``env`` (registration order)."""
    return dict(_REWARDS.get(env, {}))


def termination_names(env: str) -> tuple:
    """The termination terms registered for ``env`` (registration order)."""
    return tuple(_TERMINATIONS.get(env, {}))


def unregister(env: str, name: str) -> None:
    """Remove reward term ``name`` of ``env`` (tests that add one clean up)."""
    _REWARDS.get(env, {}).pop(name, None)


def log_keys(prefix: str, names: Sequence[str]) -> tuple:
    """(raw keys, weighted keys, episode keys) of reward terms ``names`` under ``prefix``."""
    return (tuple(f"{prefix}{n}" for n in names), tuple(f"{prefix}weighted/{n}" for n in names),
            tuple(f"{prefix}episode/{n}" for n in names))


class RewardTable:
    """The reward terms of ``env`` as configured by ``blocks`` (the env's ``terms`` section, at dotted
    ``where`` in the config): ``[(Term, weight, params)]`` in the section's order."""

    def __init__(self, env: str, blocks: Mapping, where: str):
        registered = _REWARDS.get(env, {})
        self.env, self.where, self.rows = env, where, []
        if not isinstance(blocks, Mapping):
            raise ValueError(f"{where} must map term names to their blocks ({{weight: ..., <params>}}), "
                             f"got {type(blocks).__name__}")
        for name, block in blocks.items():
            if name not in registered:
                raise ValueError(f"{where}.{name}: no reward term '{name}' is registered for the {env} env "
                                 f"(registered: {', '.join(registered) or 'none'}); register its function with "
                                 f"tasks.terms.reward_term('{env}', inputs=...) or remove the block")
            t = registered[name]
            block = dict(block or {})
            if WEIGHT not in block:
                raise ValueError(f"{where}.{name}: the block has no '{WEIGHT}' (0 drops the term)")
            keys = set(block) - {WEIGHT}
            missing, extra = sorted(set(t.params) - keys), sorted(keys - set(t.params))
            if missing or extra:
                raise ValueError(f"{where}.{name}: missing {missing}, unknown {extra}; the block holds '{WEIGHT}' "
                                 f"and the parameters of {t.func.__module__}.{t.func.__qualname__}: "
                                 f"{', '.join(t.params) or 'none'}")
            w = block[WEIGHT]
            if isinstance(w, bool) or not isinstance(w, (int, float)):
                raise ValueError(f"{where}.{name}.{WEIGHT} = {w!r}: a number")
            self.rows.append((t, float(w), {k: block[k] for k in t.params}))
        self.names = tuple(t.name for t, _, _ in self.rows)
        self.weights = {t.name: w for t, w, _ in self.rows}

    def params(self, name: str) -> dict:
        """The configured parameters of term ``name`` ({} when the table does not hold it)."""
        return next((dict(p) for t, _, p in self.rows if t.name == name), {})

    def compute(self, inputs: Mapping, zeros: torch.Tensor):
        """(total, {term: raw}, {term: weight x raw}) per world; ``zeros`` (W,) is the total of an empty table."""
        raw, weighted, total = {}, {}, None
        for t, w, params in self.rows:
            raw[t.name] = t(inputs, params)
            weighted[t.name] = w * raw[t.name]
            total = weighted[t.name] if total is None else total + weighted[t.name]
        return (zeros if total is None else total), raw, weighted

    def log(self, prefix: str, raw: Mapping, weighted: Mapping) -> dict:
        """{<prefix><term>: mean raw, ...} then {<prefix>weighted/<term>: mean weighted, ...}."""
        out = {f"{prefix}{n}": raw[n].mean() for n in self.names}
        out.update({f"{prefix}weighted/{n}": weighted[n].mean() for n in self.names})
        return out


class TerminationTable:
    """The termination terms registered for ``env`` (all of them: an env's terminations are its code)."""

    def __init__(self, env: str):
        self.terms = tuple(_TERMINATIONS.get(env, {}).values())
        self.names = tuple(t.name for t in self.terms)

    def compute(self, inputs: Mapping, false: torch.Tensor):
        """(their union (W,) bool, {name: (W,) bool}); ``false`` the union of none."""
        out = {t.name: t(inputs, {}) for t in self.terms}
        union = None
        for v in out.values():
            union = v if union is None else union | v
        return (false if union is None else union), out

    def log(self, prefix: str, values: Mapping) -> dict:
        return {f"{prefix}{n}": values[n].float().mean() for n in self.names}


class EpisodeSums:
    """Per-world sums of the weighted reward terms over the running episode and over the last finished
    one (allocated once; masked torch ops, no host synchronisation)."""

    def __init__(self, names: Sequence[str], num_envs: int, device):
        self.names = tuple(names)
        self.running = torch.zeros(num_envs, len(self.names), device=device)
        self.last = torch.zeros(num_envs, len(self.names), device=device)

    def add(self, weighted: Mapping) -> None:
        if self.names:
            self.running += torch.stack([weighted[n] for n in self.names], -1)

    def end(self, dones: torch.Tensor, prefix: str) -> dict:
        """Close the episodes of ``dones``; {<prefix>episode/<term>: mean over worlds of the last finished
        episode's sum}."""
        if not self.names:
            return {}
        d = dones.view(-1, 1)
        self.last.copy_(torch.where(d, self.running, self.last))
        self.running.masked_fill_(d, 0.0)
        mean = self.last.mean(0)
        return {f"{prefix}episode/{n}": mean[k] for k, n in enumerate(self.names)}


@dataclass
class ObsGroup:
    """An observation group as a list of named pieces, concatenated in order along the last axis."""
    name: str
    pieces: tuple
    sizes: dict = field(default_factory=dict)      # piece -> width, fixed by the first ``assemble``

    def assemble(self, values: Mapping) -> torch.Tensor:
        """The flat (W, D) group from ``values`` {piece: (W, ...)} (each piece flattened per world)."""
        missing = [p for p in self.pieces if p not in values]
        if missing:
            raise KeyError(f"observation group '{self.name}': pieces {missing} not computed")
        parts = [values[p].reshape(values[p].shape[0], -1) for p in self.pieces]
        if not self.sizes:
            self.sizes = {p: int(t.shape[-1]) for p, t in zip(self.pieces, parts)}
        else:
            for p, t in zip(self.pieces, parts):
                if t.shape[-1] != self.sizes[p]:
                    raise ValueError(f"observation group '{self.name}': piece '{p}' has width {t.shape[-1]}, "
                                     f"the layout fixed {self.sizes[p]}")
        return parts[0] if len(parts) == 1 else torch.cat(parts, -1)

    def layout(self) -> dict:
        """{piece: slice} of the flat group (after the first observation)."""
        if not self.sizes:
            raise RuntimeError(f"observation group '{self.name}': no observation computed yet")
        out, start = {}, 0
        for p in self.pieces:
            out[p] = slice(start, start + self.sizes[p])
            start += self.sizes[p]
        return out

    @property
    def size(self) -> int:
        return sum(self.sizes.values())
