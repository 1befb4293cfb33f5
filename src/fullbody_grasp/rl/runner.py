"""rsl-rl's OnPolicyRunner with five seams changed: torch.distributed on CPU (gloo), resume, a
wall-clock budget, ``learn`` under the TF32 lever when configured (``rl.perf.tf32_matmul``), and
rsl-rl's ``init_at_random_ep_len`` taken from the train config (once per runner).

rsl-rl 5.5.1 initialises NCCL and requires device cuda:LOCAL_RANK whenever WORLD_SIZE > 1; for
CPU processes (tests, CI) we initialise gloo instead and keep everything else of its path
(parameter broadcast, gradient averaging in buckets, rank-0 logging).

Budget (issue 22): ``runner.deadline`` (a ``time.time()`` value, or None). rsl-rl's ``learn`` calls
``logger.log`` once per finished iteration, after ``current_learning_iteration`` is set and before
the periodic save; the wrapped ``log`` records the iteration's timing (``runner.iter_log``) and
raises ``BudgetReached`` when the next iteration (estimated as long as this one) would end after the
deadline. ``rl.train.run_training`` catches it and saves ``model_<it>.pt``: the run stops at an
iteration boundary and the next run resumes at ``it + 1``.
"""
from __future__ import annotations

import os
import statistics
import time

import torch
from rsl_rl.runners import OnPolicyRunner

from .perf import tf32_matmul


class BudgetReached(Exception):
    """Raised after iteration ``it`` when the wall-clock budget leaves no room for another."""

    def __init__(self, it: int):
        super().__init__(f"wall-clock budget reached after iteration {it}")
        self.it = it


class ASERunner(OnPolicyRunner):
    def __init__(self, env, train_cfg: dict, log_dir=None, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        self.deadline = None
        self._ep_len_drawn = False         # init_at_random_ep_len applied by a learn of this runner
        self.iter_log: list[dict] = []     # one row per finished iteration of this process
        self._log_fn = self.logger.log
        self.logger.log = self._log_and_check

    def learn(self, num_learning_iterations: int, init_at_random_ep_len=None):
        """rsl-rl's ``learn``, under the TF32 lever when the algorithm asks for it (``rl.perf.tf32_matmul``).

        ``init_at_random_ep_len`` (None: the train config's key of that name, ``<section>.ppo``) is
        rsl-rl's own argument: every world's episode counter is drawn from [0, max_episode_length), so
        the first episodes time out at different steps. Only the runner's first ``learn`` does it (a
        benchmark or the profiler calling ``learn`` again does not redraw the counters of running
        episodes); a GPU call's process builds a fresh env and runner, so each call draws once."""
        if init_at_random_ep_len is None:
            init_at_random_ep_len = bool(self.cfg.get("init_at_random_ep_len", False)) and not self._ep_len_drawn
        self._ep_len_drawn = self._ep_len_drawn or bool(init_at_random_ep_len)
        with tf32_matmul(getattr(self.alg, "tf32_matmul", False)):
            return super().learn(num_learning_iterations, init_at_random_ep_len=bool(init_at_random_ep_len))

    def _log_and_check(self, **kw) -> None:
        self._log_fn(**kw)
        it, dur = int(kw["it"]), float(kw["collect_time"]) + float(kw["learn_time"])
        ld = kw.get("loss_dict") or {}
        rew = list(getattr(self.logger, "rewbuffer", []))
        eplen = list(getattr(self.logger, "lenbuffer", []))
        self.iter_log.append({"it": it, "t_end": time.time(), "collect_s": float(kw["collect_time"]),
                              "learn_s": float(kw["learn_time"]),
                              "mean_reward": statistics.mean(rew) if rew else None,
                              "mean_episode_length": statistics.mean(eplen) if eplen else None,
                              **{k: float(v) for k, v in ld.items() if isinstance(v, (int, float))}})
        if self.deadline is not None and it < int(kw["total_it"]) - 1 and time.time() + dur > self.deadline:
            raise BudgetReached(it)

    def _configure_multi_gpu(self) -> None:
        world = int(os.getenv("WORLD_SIZE", "1"))
        if world > 1 and str(self.device).startswith("cpu"):
            self.gpu_world_size = world
            self.is_distributed = True
            self.gpu_local_rank = int(os.getenv("LOCAL_RANK", "0"))
            self.gpu_global_rank = int(os.getenv("RANK", "0"))
            self.cfg["multi_gpu"] = {"global_rank": self.gpu_global_rank, "local_rank": self.gpu_local_rank,
                                     "world_size": world}
            if not torch.distributed.is_initialized():
                torch.distributed.init_process_group(backend="gloo", rank=self.gpu_global_rank, world_size=world)
            return
        super()._configure_multi_gpu()
