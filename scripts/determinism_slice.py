#!/usr/bin/env python
"""Hashes of a small slice of the pipeline, to compare runs and machines (issue 23, "Determinism
across machines"; tests/test_determinism.py runs it twice under different hash seeds and BLAS
thread counts and compares):

    python scripts/determinism_slice.py /tmp/slice     # prints HASHES {...}; run it on two machines

The slice touches each source of numbers a stage has: the synthetic SMPL-X model and one synthetic
sequence (numpy, scipy, torch kinematics), three ASE iterations on the toy env (torch networks,
rsl-rl, seeded draws) and ten steps of the warp/MuJoCo scene with the stick humanoid (warp CPU
kernels).
"""
import hashlib, json, sys
from pathlib import Path

if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
    print(__doc__)
    raise SystemExit(0 if sys.argv[1:] in (["-h"], ["--help"]) else 2)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import fullbody_grasp  # noqa: F401  (first: pins the CPU code paths)
import numpy as np
import torch

torch.set_num_threads(1)
out, tmp = {}, Path(sys.argv[1])
h = lambda *arrs: hashlib.md5(b"".join(np.ascontiguousarray(np.asarray(a)).tobytes() for a in arrs)).hexdigest()

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
cfg = load_config("smoke")

# 1. synthetic body model and one synthetic sequence
from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
from fullbody_grasp.data import kinematics as K
from fullbody_grasp.data.synthetic import generate_sequence, make_subject
mf = write_synthetic_smplx(tmp / "bm", seed=0)
out["body_model"] = hashlib.md5(Path(mf).read_bytes()).hexdigest()
buf = K.load_smplx_buffers(str(mf))
subj = make_subject(buf, "s2", 0, cfg.data.synthetic.betas_std)
seq = generate_sequence(buf, subj, "mug", "lift", 0, cfg.data.synthetic, 0, cfg.sim.table_height, 120.0)
out["sequence"] = h(seq.fullpose, seq.transl, seq.object_transl, seq.object_global_orient, seq.contact_object)

# 2. a few ASE iterations on the toy env
from fullbody_grasp.rl.toy_env import CircleToyEnv
from fullbody_grasp.rl.train import train_ase
torch.manual_seed(0)
p = cfg_replace(cfg.hand_prior, num_envs=16, actor_hidden_dims=[16], critic_hidden_dims=[16], disc_hidden=[16],
                latent_dim=4, max_iterations=3, save_interval=100, num_mini_batches=2, num_learning_epochs=2,
                demo_buffer_size=1000, replay_buffer_size=1000)
runner = train_ase(CircleToyEnv(num_envs=16, seed=0), p, tmp / "ase", resume=False)
mods = sorted((k, m) for k, m in vars(runner.alg).items() if isinstance(m, torch.nn.Module))
assert mods, "no networks found on the algorithm"
out["ase"] = h(*[v.detach().cpu().numpy() for _, m in mods for v in m.state_dict().values()])

# 3. the warp/MuJoCo scene: stick humanoid and a box, random PD targets
from fullbody_grasp.sim import Scene
from fullbody_grasp.sim.testing import primitive_object
from fullbody_grasp.tasks.envs.testing import stick_humanoid_mjcf
primitive_object(tmp / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=0.5)
stick = stick_humanoid_mjcf(tmp / "stick" / "humanoid.xml")
sc = Scene(cfg, stick.parent, tmp / "objects" / "box", 2, "cpu")
sc.reset()
g = torch.Generator().manual_seed(0)
for _ in range(10):
    sc.step(0.2 * torch.randn(2, sc.num_actions, generator=g))
out["scene"] = h(*[v.cpu().numpy() for _, v in sorted(sc.state().items())])
print("HASHES " + json.dumps(out))
