"""Issue 26's must-show for every env: a new reward term is one function plus one config block.

``check_added_term`` registers a test-only term through the mechanism a user has
(``tasks.terms.reward_term``), adds its block to the env's ``terms`` section by a config override,
builds the env with and without it from the same seed, steps both with the same actions and asserts
that the term's raw, weighted and per-episode values are logged under the env's names and that the
reward changed by exactly weight x value (bitwise: the table adds the new term last)."""
from __future__ import annotations

import torch

WEIGHT, ALPHA = 0.5, 2.0
seen: list = []     # the probes' last values (per world)


# test-only terms, one per input they read (a term's argument names are its inputs and block keys)
def r_probe_body(body_pos, alpha):
    """alpha x the last body's z (prior envs)."""
    seen.append(alpha * body_pos[:, -1, 2])
    return seen[-1]


def r_probe_hand(x, alpha):
    """alpha x the last hand point's z in the object frame (HOI)."""
    seen.append(alpha * x[:, -1, 2])
    return seen[-1]


PROBES = {"body_pos": r_probe_body, "x": r_probe_hand}


def check_added_term(make, terms_env: str, section: str, prefix: str, input_name: str, steps: int = 3) -> None:
    """``make(cfg) -> env`` builds the env from a config; ``input_name`` one of the env's per-step inputs
    (a per-world tensor (W, ...)) the probe term reads."""
    from fullbody_grasp.config import load_config
    from fullbody_grasp.tasks.terms import RewardTable, reward_term, unregister

    seen.clear()
    base_cfg = load_config("smoke")
    try:
        reward_term(terms_env, (input_name,), name="r_probe", source="test-only")(PROBES[input_name])
        base = make(base_cfg)
        assert f"{prefix}r_probe" not in base.LOG_KEYS             # a function without a block is not in the table
        cfg = load_config("smoke", overrides=[f"{section}.terms.r_probe.weight={WEIGHT}",
                                              f"{section}.terms.r_probe.alpha={ALPHA}"])
        env = make(cfg)
        assert {f"{prefix}r_probe", f"{prefix}weighted/r_probe",
                                           f"{prefix}episode/r_probe"} <= set(env.LOG_KEYS)
        g = torch.Generator().manual_seed(3)
        for _ in range(steps):
            a = 0.2 * torch.randn(env.num_envs, env.num_actions, generator=g)
            _, r0, d0, ex0 = base.step(a.clone())
            seen.clear()
            _, r1, d1, ex1 = env.step(a.clone())
            assert len(seen) == 1
            v = seen[0]
            assert torch.equal(d0, d1) and v.abs().max() > 0
            assert torch.equal(r1, r0 + WEIGHT * v)                  # exactly weight x value more
            log = ex1["log"]
            assert tuple(log) == tuple(env.LOG_KEYS)
            assert torch.equal(log[f"{prefix}r_probe"], v.mean())
            assert torch.equal(log[f"{prefix}weighted/r_probe"], (WEIGHT * v).mean())
            changed = {k for k in ex0["log"] if not torch.equal(ex0["log"][k], log[k])}
            assert changed <= {f"{prefix}r_T"}                     # every other value unchanged; the total moved
            if f"{prefix}r_T" in log:
                assert torch.equal(log[f"{prefix}r_T"], r1.mean())
        # a block whose term has no function fails naming the key and the fix
        unregister(terms_env, "r_probe")
        try:
            RewardTable(terms_env, getattr_path(cfg, section).terms, f"{section}.terms")
        except ValueError as e:
            assert f"{section}.terms.r_probe" in str(e) and "reward_term" in str(e)
        else:
            raise AssertionError("a block without a registered term was accepted")
    finally:
        unregister(terms_env, "r_probe")


def getattr_path(obj, dotted: str):
    for p in dotted.split("."):
        obj = getattr(obj, p)
    return obj
