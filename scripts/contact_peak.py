#!/usr/bin/env python
"""Measure the peak contacts per world of a humanoid lying on the floor (docs/evaluation.md
"Contact capacity"): the neutral humanoid built from ``results/<p>/body_model`` (wide joint
limits, as data/grasp_check.py builds it), 4 worlds, started lying on its back / front / side and
standing, PD holding the T-pose for 3 s, a 6 cm box on the floor beside it. Prints the peak per
world and whether any world overflowed at ``eval.nconmax``.

    python scripts/contact_peak.py --profile smoke [--seconds 3]
"""
import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", default="smoke")
    ap.add_argument("--seconds", type=float, default=3.0)
    a = ap.parse_args(argv)
    import numpy as np
    import torch
    from scipy.spatial.transform import Rotation

    from fullbody_grasp.config import load_config
    from fullbody_grasp.eval.hold import _contacts_per_world, eval_sim_cfg
    from fullbody_grasp.humanoid.build import build_humanoid
    from fullbody_grasp.pipeline.stage import results_dir
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.sim.testing import primitive_object

    torch.set_num_threads(1)
    cfg = load_config(a.profile)
    mf = results_dir(cfg) / "body_model" / "smplx" / "SMPLX_NEUTRAL.npz"
    if not mf.is_file():
        raise SystemExit(f"{mf} not found: run the prepare_body_model stage first")
    work = Path(tempfile.mkdtemp(prefix="contact_peak_"))
    wide = {k: [[-179.0, 179.0], [-89.0, 89.0], [-179.0, 179.0]] for k in cfg.humanoid.default_limits_deg}
    hd = work / "humanoid"
    hd.mkdir()
    summary = build_humanoid(mf, dataclasses.replace(cfg.humanoid, default_limits_deg=wide), hd, pose_stats=None)
    (hd / "summary.json").write_text(json.dumps(summary))
    primitive_object(work / "objects" / "box", cfg, "box", size=(0.06, 0.06, 0.06), mass=0.2)
    scfg = eval_sim_cfg(cfg)
    W = 4
    sc = Scene(scfg, hd, work / "objects" / "box", W, "cpu")
    up = Rotation.from_euler("x", np.pi / 2)             # SMPL-X y-up -> z-up: standing
    rots = [Rotation.from_euler("x", -np.pi / 2) * up, Rotation.from_euler("x", np.pi / 2) * up,
            Rotation.from_euler("y", np.pi / 2) * up, up]   # lying on the back, the front, the side; standing
    z = [0.2, 0.2, 0.25, 1.0]
    root = torch.tensor([[0.0, 0.0, z[w], *rots[w].as_quat()] for w in range(W)], dtype=torch.float32)
    obj = torch.tensor([[0.4, 0.3, 0.03, 0, 0, 0, 1.0]] * W)
    far = torch.tensor([[50.0, 0.0, 0.75, 0, 0, 0, 1.0]] * W)
    sc.reset(root_pose=root, joint_q=torch.zeros(W, sc.num_actions), object_pose=obj, table_pose=far)
    sc.overflow_t.zero_()
    peak = np.zeros(W, int)
    zero = torch.zeros(W, sc.num_actions)
    from fullbody_grasp.eval.hold import hold_actions
    for _ in range(int(a.seconds * cfg.sim.policy_hz)):
        s = sc.state()
        sc.step(hold_actions(zero, s["joint_q"], sc.limit_centre, sc.is_hand, sc.k_s))
        peak = np.maximum(peak, _contacts_per_world(sc))
    print(json.dumps({"profile": a.profile, "nconmax_per_world": int(scfg.sim.nconmax), "njmax": int(sc.njmax),
                      "peak_contacts_per_world": peak.tolist(), "overflow_worlds": sc.overflow_count,
                      "starts": ["back", "front", "side", "standing"]}))


if __name__ == "__main__":
    main()
