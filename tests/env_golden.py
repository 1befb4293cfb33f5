"""Byte-exact golden records of env steps (issue 26: the term-table refactor must not move a number).

``step_record(env, steps, seed)`` steps an env with seeded random actions and digests, per step, the
bytes of the reward, the dones, the time-outs and every observation group (sha256 of the contiguous
float32 / bool buffers), plus the logged scalars. ``check_golden(name, record)`` compares with
``tests/golden/env_steps.json``; ``FBG_WRITE_GOLDEN=1`` rewrites that entry instead (review the diff:
a changed digest means the env computes something else)."""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import torch

GOLDEN = Path(__file__).parent / "golden" / "env_steps.json"


def digest(t: torch.Tensor) -> str:
    return hashlib.sha256(t.detach().cpu().contiguous().numpy().tobytes()).hexdigest()[:16]


def step_record(env, steps: int = 6, seed: int = 0, scale: float = 0.3, logged=None) -> list:
    """One entry per step: {'reward', 'dones', 'time_outs', 'obs/<group>', 'log/<key>' (only the keys in
    ``logged``: the values, as digests)}."""
    g = torch.Generator().manual_seed(seed)
    out = []
    for _ in range(steps):
        a = scale * torch.randn(env.num_envs, env.num_actions, generator=g)
        obs, rew, dones, ex = env.step(a)
        rec = {"reward": digest(rew), "dones": digest(dones), "time_outs": digest(ex["time_outs"])}
        rec.update({f"obs/{k}": digest(v) for k, v in sorted(obs.items())})
        for k in logged or ():
            rec[f"log/{k}"] = digest(torch.as_tensor(ex["log"][k]))
        out.append(rec)
    return out


def check_golden(name: str, record: list) -> None:
    data = json.loads(GOLDEN.read_text()) if GOLDEN.is_file() else {}
    if os.environ.get("FBG_WRITE_GOLDEN") == "1":
        data[name] = record
        GOLDEN.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        return
    assert name in data, f"{GOLDEN} has no entry '{name}': run this test with FBG_WRITE_GOLDEN=1 and review the diff"
    want = data[name]
    assert len(want) == len(record)
    for i, (w, r) in enumerate(zip(want, record)):
        diff = sorted(k for k in set(w) | set(r) if w.get(k) != r.get(k))
        assert not diff, (f"{name}, step {i}: {diff} differ from {GOLDEN} (an env refactor moved a number; if the "
                          "change is intended, rerun with FBG_WRITE_GOLDEN=1 and say why in the commit)")
