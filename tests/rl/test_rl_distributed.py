"""Two CPU processes on gloo through rsl-rl's torchrun path: parameters identical after updates."""
import os
import socket
import subprocess
import sys

import pytest
import torch


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_ranks_identical_after_update(tmp_path):
    env = {**os.environ, "GIT_PYTHON_REFRESH": "quiet", "OMP_NUM_THREADS": "1", "FBG_NO_PROGRESS": "1"}
    cmd = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2", "--master_addr", "127.0.0.1",
           "--master_port", str(_free_port()), "-m", "fullbody_grasp.rl.dist_selftest", "--out", str(tmp_path)]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    r0 = torch.load(tmp_path / "rank0.pt")
    r1 = torch.load(tmp_path / "rank1.pt")
    for name in ("actor", "critic", "disc"):
        assert torch.equal(r0[name], r1[name]), f"{name} parameters differ across ranks"
    # the update really happened (not identical because nothing moved)
    assert not torch.equal(r0["disc"], r0["disc_before"])
