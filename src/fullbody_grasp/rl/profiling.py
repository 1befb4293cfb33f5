"""Profile one training iteration (issue 19): torch profiler over one ``runner.learn(1)`` with the
loop's parts labelled, so the trace splits into simulation, observation/reward, frozen-prior and
policy inference, discriminators and the PPO update.

    FBG_PROFILE_DIR=reports/gpu/profile/body_prior python stages/train_body_prior.py --profile gpu

writes, after one untimed warm-up iteration, ``trace.json`` (chrome://tracing / Perfetto),
``ops.txt`` (the top operators by device and host time) and ``breakdown.json``: wall time of each
labelled part summed over the iteration (host clock after a device synchronisation at each part's
end, so the parts add up to the iteration). Warp's kernels (the physics) run inside ``env.step``.
"""
from __future__ import annotations

import contextlib
import json
import time
from collections import defaultdict
from pathlib import Path

import torch

from ..log import get_logger

log = get_logger("rl.profiling")


def _sync(device) -> None:
    if torch.cuda.is_available() and str(device).startswith("cuda"):
        torch.cuda.synchronize()


class _Parts:
    """Wrap callables so that each call is a labelled, synchronised, timed region."""

    def __init__(self, device):
        self.device, self.t, self.n, self._undo = device, defaultdict(float), defaultdict(int), []

    def wrap(self, obj, attr: str, label: str) -> None:
        if obj is None or not hasattr(obj, attr):
            return
        fn = getattr(obj, attr)

        def timed(*a, **k):
            _sync(self.device)
            t0 = time.perf_counter()
            with torch.profiler.record_function(label):
                out = fn(*a, **k)
                _sync(self.device)
            self.t[label] += time.perf_counter() - t0
            self.n[label] += 1
            return out

        setattr(obj, attr, timed)
        self._undo.append((obj, attr, fn))

    def undo(self) -> None:
        for obj, attr, fn in reversed(self._undo):
            setattr(obj, attr, fn)
        self._undo.clear()


def _label_parts(runner, parts: _Parts) -> None:
    """Label the loop's parts; for the hand-object policy (``HierarchicalVecEnv``) also the base
    env's step, the frozen priors (``low_level_actions``) and the frozen discriminators (``style``)."""
    env, alg = runner.env, runner.alg
    parts.wrap(env, "step", "env.step (sim + sensors + obs/reward + resets)")
    base = getattr(env, "base", None)
    parts.wrap(base, "step", "env.step/base env step (HOI task env)")
    parts.wrap(env, "low_level_actions", "env.step/frozen prior inference")
    for d in ("disc_body", "disc_hand"):
        parts.wrap(getattr(env, d, None), "style", "env.step/frozen discriminators (r_S)")
    scene = getattr(env, "scene", None) or getattr(base, "scene", None)
    parts.wrap(scene, "step", "env.step/scene.step (physics: PD + substeps + sensors)")
    parts.wrap(alg, "act", "policy inference (act)")
    parts.wrap(alg, "process_env_step", "process_env_step (style/encoder rewards, storage)")
    parts.wrap(alg, "compute_returns", "compute_returns (GAE)")
    parts.wrap(alg, "update", "update (PPO + discriminator/encoder)")


def profile_iteration(runner, out_dir: Path, device) -> dict:
    """One warm-up ``learn(1)``, then one profiled ``learn(1)``; returns the breakdown written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runner.learn(1)                      # warm-up: compilation, graph capture, allocator
    runner.current_learning_iteration += 1   # learn() leaves it at the last iteration done
    acts = [torch.profiler.ProfilerActivity.CPU]
    if torch.cuda.is_available() and str(device).startswith("cuda"):
        acts.append(torch.profiler.ProfilerActivity.CUDA)
    parts = _Parts(device)
    _label_parts(runner, parts)
    _sync(device)
    t0 = time.perf_counter()
    try:
        with torch.profiler.profile(activities=acts, record_shapes=False) as prof:
            runner.learn(1)
            _sync(device)
    finally:
        parts.undo()
    runner.current_learning_iteration += 1
    wall = time.perf_counter() - t0
    prof.export_chrome_trace(str(out / "trace.json"))
    sort = "self_cuda_time_total" if len(acts) > 1 else "self_cpu_time_total"
    with contextlib.suppress(Exception):
        (out / "ops.txt").write_text(prof.key_averages().table(sort_by=sort, row_limit=40))
    n_env = int(getattr(runner.env, "num_envs", 0))
    steps = int(runner.cfg.get("num_steps_per_env", 0))
    br = {"iteration_wall_s": round(wall, 4), "num_envs": n_env, "steps_per_env": steps,
          "env_steps_per_s_profiled": round(n_env * steps / wall, 1) if wall > 0 else None,
          "device": str(device),
          "device_name": torch.cuda.get_device_name() if len(acts) > 1 else "cpu",
          "note": "parts are synchronised at their ends (profiling slows the loop); nested parts "
                  "(env.step/...) are inside their parent",
          "parts_s": {k: round(v, 4) for k, v in sorted(parts.t.items())},
          "parts_calls": dict(parts.n),
          "parts_fraction_of_iteration": {k: round(v / wall, 4) for k, v in sorted(parts.t.items())}}
    (out / "breakdown.json").write_text(json.dumps(br, indent=2) + "\n")
    log.info("profiled one iteration (%.3f s): %s", wall, br["parts_fraction_of_iteration"])
    return br
