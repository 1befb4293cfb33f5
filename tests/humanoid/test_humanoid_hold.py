"""The built humanoid holds its own pose against gravity (issue 18).

The SMPL-X humanoid built from the synthetic model with the default gain rule
(``humanoid.pd_gain_mode: gravity``), its root pinned (kinematic pelvis, pose rewritten every
step), is reset to a reaching pose (right arm forward and down, elbow bent, some finger flexion,
spine bent) in world 0 and the T-pose in world 1, with the PD targets on that pose; after 0.5 s
(15 policy steps) the right wrist must be within 2 cm of where it started. With the inertia-only
rule (``natural_frequency``) the same reach sagged 36 cm (docs/decisions.md, "PD gains").
A second test checks the rule itself: each hinge's static sag under its subtree's weight
(M g r / kp) is at most ``humanoid.pd_sag_rad``.
"""
import dataclasses
import json

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.grasp_rig import hinge_names  # noqa: F401 (also used by test_sim_contact_stability)
from fullbody_grasp.sim.testing import primitive_object

torch.set_num_threads(1)
HOLD_STEPS = 15   # policy steps at 30 Hz = 0.5 s
REACH = {"right_shoulder_y": 1.0, "right_shoulder_z": 0.4, "right_elbow_y": 0.6, "right_collar_z": 0.1,
         "left_shoulder_z": -1.2, "spine2_x": 0.2, "right_index1_z": 0.5, "right_thumb1_x": 0.4}


def pin_root(sc) -> None:
    """Make the pelvis kinematic in every world (its pose is rewritten before every step)."""
    import newton

    flags = sc.model.body_flags.numpy()
    flags[np.arange(sc.W) * sc.B_local + sc.info.humanoid_bodies[0]] = int(newton.BodyFlags.KINEMATIC)
    sc.model.body_flags.assign(flags)
    sc.solver.notify_model_changed(newton.ModelFlags.BODY_PROPERTIES)


def hold_step(sc, goal):
    """One policy step with theta_hat = goal and the root held at its reset pose."""
    theta = sc.state()["joint_q"]
    a = torch.where(sc.is_hand, goal - theta, goal - sc.limit_centre) / sc.k_s
    sc.jq[:, sc.root_q:sc.root_q + 7] = sc.snap_q[:, sc.root_q:sc.root_q + 7]
    sc.jqd[:, :6] = 0.0
    sc.step(a)


@pytest.fixture(scope="module")
def humanoid(tmp_path_factory):
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid

    d = tmp_path_factory.mktemp("hold")
    cfg = load_config("smoke")
    assert cfg.humanoid.pd_gain_mode == "gravity"          # the default rule is the one tested
    model_file = write_synthetic_smplx(d / "SMPLX_NEUTRAL.npz", seed=0)
    summary = build_humanoid(model_file, cfg.humanoid, d / "humanoid")
    (d / "humanoid" / "summary.json").write_text(json.dumps(summary))
    return cfg, d, summary


def test_gain_rule_bounds_static_sag(humanoid):
    from fullbody_grasp.humanoid.gains import GRAVITY

    cfg, _, s = humanoid
    bodies = {b["name"]: b for b in s["bodies"]}
    kids = {}
    for b in s["bodies"]:
        kids.setdefault(b["parent"], []).append(b["name"])

    def subtree(n):
        out = [n]
        for k in kids.get(n, []):
            out += subtree(k)
        return out

    for h, g in s["gains"].items():
        name = h.rsplit("_", 1)[0]
        sub = [bodies[n] for n in subtree(name)]
        m = sum(b["mass"] for b in sub)
        c = sum(b["mass"] * (np.add(b["rest_pos_smplx"], b["com"])) for b in sub) / m
        torque = m * GRAVITY * np.linalg.norm(c - np.asarray(bodies[name]["rest_pos_smplx"]))
        assert torque / g["kp"] <= cfg.humanoid.pd_sag_rad * (1 + 1e-6), (h, torque, g["kp"])
    # the arm is no longer inertia-soft (NOTES.md: shoulder 8 N m/rad with the inertia rule)
    assert s["gains"]["right_shoulder_z"]["kp"] > 200.0


def test_pinned_humanoid_holds_reaching_pose(humanoid):
    from fullbody_grasp.sim import Scene

    cfg, d, summary = humanoid
    primitive_object(d / "objects" / "box", cfg, "box", size=(0.05, 0.05, 0.05), mass=0.2)
    sc = Scene(cfg, d / "humanoid", d / "objects" / "box", 2, "cpu")
    pin_root(sc)
    hinges = hinge_names(sc.dof_names)
    goal = torch.zeros(2, len(hinges))
    for k, v in REACH.items():
        lo, hi = summary["limits"][k]
        assert lo < v < hi, k
        goal[0, hinges.index(k)] = v
    far = torch.tensor([50.0, 0.0, 0.75, 0.0, 0.0, 0.0, 1.0])
    sc.reset(joint_q=goal, object_pose=torch.tensor([50.0, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0]), table_pose=far)
    w = sc.body_names.index("right_wrist")
    p0 = sc.state()["body_pos"][:, w].clone()
    tpose = p0[1]
    assert (p0[0] - tpose).norm() > 0.3                   # world 0 really reaches away from the T-pose
    drift = []
    for _ in range(HOLD_STEPS):
        hold_step(sc, goal)
        drift.append((sc.state()["body_pos"][:, w] - p0).norm(dim=1))
    drift = torch.stack(drift)
    print(f"wrist drift over 0.5 s: reach {drift[:, 0].max():.4f} m, T-pose {drift[:, 1].max():.4f} m")
    assert sc.nan_count == 0
    assert float(drift.max()) < 0.02, drift.max(0).values
