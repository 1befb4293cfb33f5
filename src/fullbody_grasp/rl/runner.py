"""rsl-rl's OnPolicyRunner with two seams changed: torch.distributed on CPU (gloo) and resume.

rsl-rl 5.5.1 initialises NCCL and requires device cuda:LOCAL_RANK whenever WORLD_SIZE > 1; for
CPU processes (tests, CI) we initialise gloo instead and keep everything else of its path
(parameter broadcast, gradient averaging in buckets, rank-0 logging).
"""
from __future__ import annotations

import os

import torch
from rsl_rl.runners import OnPolicyRunner


class ASERunner(OnPolicyRunner):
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
