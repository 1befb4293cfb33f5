"""Policy rollouts for evaluation: T-pose start, recording (cut at terminations), scoring through
``eval.policy_eval`` (the evaluate stage's core) with a stand-in policy on the CPU scene (metrics file with the right keys)."""
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from fullbody_grasp.config import load_config
from fullbody_grasp.eval import rollout as R

torch.set_num_threads(1)


def test_upright_heading_keeps_only_the_yaw():
    tilt = Rotation.from_euler("y", 0.3)   # a lean, after the y-up -> z-up turn and a 30 deg heading
    go = (Rotation.from_euler("z", np.pi / 6) * tilt * R.Y_UP_TO_Z_UP).as_rotvec()
    got = Rotation.from_rotvec(R.upright_heading(go))
    want = Rotation.from_euler("z", np.pi / 6) * R.Y_UP_TO_Z_UP
    assert (got.inv() * want).magnitude() < 1e-9   # the lean is gone, the heading stays
    up = got.apply([0.0, 1.0, 0.0])                # SMPL-X's up axis points up
    assert up == pytest.approx([0, 0, 1], abs=1e-9)


class _FakeScene:
    def __init__(self, W):
        self.W, self.nan_count, self.t = W, 0, 0
        self.overflow_t, self._accuracy_bits = torch.tensor([0, 1 << 3], dtype=torch.int32), 1   # world 1 overflowed

    def state(self):
        z = lambda *s: torch.full(s, float(self.t))  # noqa: E731
        s = {k: z(self.W, 3) for k in ("root_pos", "object_pos", "table_pos")}
        s.update({k: z(self.W, 4) for k in ("root_quat", "object_quat", "table_quat")})
        s.update(joint_q=z(self.W, 2), body_pos=z(self.W, 3, 3), body_quat=z(self.W, 3, 4),
                 contact_hand_object=torch.zeros(self.W, 2, 3), contact_object_table=torch.zeros(self.W, 3),
                 contact_object_floor=torch.zeros(self.W, 3))
        return s


class _FakeEnv:
    """World 1 terminates (and is auto-reset) at step 3."""
    def __init__(self):
        self.scene = _FakeScene(2)
        self.done_mask = torch.zeros(2, dtype=torch.bool)

    def reset_eval(self, starts):
        return None

    def step_eval(self, actions):
        self.scene.t += 1
        self.done_mask = torch.tensor([False, self.scene.t == 3])
        return None


def test_rollout_records_states_and_cuts_terminated_worlds():
    starts = [SimpleNamespace(n_steps=5), SimpleNamespace(n_steps=4)]
    rec = R.rollout(_FakeEnv(), lambda obs: None, starts)
    assert rec["root_pos"].shape == (2, 6, 3) and rec["body_pos"].shape == (2, 6, 3, 3)
    assert rec["root_pos"][0, :, 0].tolist() == [0, 1, 2, 3, 4, 5]      # the start state first
    assert rec["n_frames"].tolist() == [6, 3]                             # world 1: frames 0-2, then reset
    assert rec["contact_overflow"].tolist() == [False, True] and rec["support_contact"].shape == (2, 6)


def test_sim_success_from_contacts():
    """Held = hand contact and no table/floor contact, 15 consecutive steps (0.5 s at 30 Hz)."""
    T = 20
    hand = np.ones((2, T), bool)
    support = np.zeros((2, T), bool)
    support[0, :5] = True          # world 0: lifted off the table at step 5 -> 15 steps held
    support[1, :6] = True          # world 1: one step less
    rec = {"n_frames": np.array([T, T]), "hand_contact": hand, "support_contact": support}
    from fullbody_grasp.config import load_config

    ev = load_config("smoke").eval
    assert R.sim_success(rec, 0, ev, 30.0)[0] and not R.sim_success(rec, 1, ev, 30.0)[0]


def test_table_footprint_rotated():
    q = Rotation.from_euler("z", np.pi / 2).as_quat()
    t = R.table_footprint(np.array([1.0, 2.0, 0.75]), q, [0.6, 1.0, 0.05])
    assert (t["xmin"], t["xmax"], t["ymin"], t["ymax"], t["top"]) == pytest.approx((0.5, 1.5, 1.7, 2.3, 0.75))


# ---------------------------------------------------------------------------------------------- CPU scene
@pytest.fixture(scope="module")
def eval_root(tmp_path_factory):
    """results/<p>-like folder: synthetic body model, humanoid, a box object (+ dataset mesh), table."""
    import trimesh

    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid
    from fullbody_grasp.sim.testing import primitive_object

    cfg = load_config("smoke")
    root = tmp_path_factory.mktemp("res")
    model = write_synthetic_smplx(root / "body_model" / "smplx" / "SMPLX_NEUTRAL.npz", seed=0)
    summary = build_humanoid(model, cfg.humanoid, root / "humanoid")
    (root / "humanoid" / "summary.json").write_text(json.dumps(summary))
    primitive_object(root / "objects" / "box", cfg, "box", size=(0.06, 0.06, 0.06), mass=0.2)
    (root / "objects" / "table.json").write_text(json.dumps(
        {"extents": [0.6, 1.0, 0.05], "center": [0, 0, -0.025], "top_center_local": [0, 0, 0]}))
    mesh_dir = root / "dataset" / "tools" / "object_meshes" / "contact_meshes"
    mesh_dir.mkdir(parents=True)
    trimesh.creation.box(extents=(0.06, 0.06, 0.06)).export(mesh_dir / "box.ply")
    return cfg, root


def _clip(name, x, T=10):
    go = (Rotation.from_euler("z", 0.2) * R.Y_UP_TO_Z_UP).as_rotvec()
    tf = np.array([4, 6, 8])
    return SimpleNamespace(
        name=name, object_name="box", fps=30.0, ref_best=0,
        transl=np.tile([x, 0.0, 0.0], (T, 1)), global_orient=np.tile(go, (T, 1)),
        object_transl=np.tile([x + 0.6, 0.0, 0.78], (T, 1)), object_global_orient=np.zeros((T, 3)),
        table_transl=np.tile([x + 0.6, 0.0, 0.75], (T, 1)), table_global_orient=np.zeros((T, 3)),
        target_frames=tf, wrist_target_pos=np.tile([x + 0.5, -0.2, 1.0], (len(tf), 1)))


def test_tpose_start_stands_on_the_floor(eval_root):
    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.eval.sequence import smplx_forward
    from fullbody_grasp.humanoid.mapping import PoseMapping

    cfg, root = eval_root
    model = create_body_model(root / "body_model", batch_size=1)
    mapping = PoseMapping.from_summary(root / "humanoid")
    st = R.tpose_start(_clip("a", 0.3), model, mapping, [0, 0, 0])
    assert st.n_steps == 9 and st.table_pose[:3] == pytest.approx([0.9, 0.0, 0.75])
    p = mapping.qpos_to_smplx(np.concatenate([st.root_pose, np.zeros(mapping.n_hinges)])[None], quat_order="xyzw")
    v, _ = smplx_forward(model, p)
    assert v[0, :, 2].min() == pytest.approx(0.0, abs=1e-5)          # lowest vertex on the floor
    assert p["body_pose"] == pytest.approx(np.zeros((1, 63)), abs=1e-9)  # T-pose


def test_evaluate_stand_in_policy_writes_complete_metrics(eval_root):
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.score import METRIC_KEYS
    from fullbody_grasp.log import get_logger

    cfg, root = eval_root
    from fullbody_grasp.eval.policy_eval import evaluate_clips

    clips = [_clip("s/box_a@0", 0.0), _clip("s/box_b@0", 2.0, T=8)]
    res = evaluate_clips(cfg, root, clips, "tpose", "goal_test", get_logger("test"))
    doc = results.metrics_doc("tpose_hold", "goal_test", "smoke", "synthetic", res["phases"], variant="full",
                              phases_unsmoothed=res["phases_unsmoothed"], per_object=res["per_object"])
    results.validate(doc, "test")
    for group in ("phases", "phases_unsmoothed"):
        assert set(doc[group]) == {"approaching", "manipulation"}
        assert set(doc[group]["approaching"]) == set(METRIC_KEYS) | {"n_sequences", "n_touched"}
    a = doc["phases"]["approaching"]
    assert a["n_sequences"] == 2 and a["success"] == 0.0          # the object is never picked up
    assert a["gd"] is not None and a["gd_sim"] is not None and a["fs"] is not None
    assert doc["phases"]["manipulation"]["n_sequences"] == 0       # the hand never touches the box
    assert doc["phases"]["manipulation"]["ttr"] == 0.0             # ... so all 6 targets failed
    assert doc["phases"]["manipulation"]["success"] == 0.0         # ... and both rollouts failed
    assert doc["per_object"]["box"]["success"] == 0.0
    assert set(doc["per_object"]) == {"box"}
    ro = res["rollouts"]
    assert ro["joints"].shape == (2, 10, 55, 3) and ro["n_frames"].tolist() == [10, 8]
    assert ro["targets"].shape == (2, 3, 3) and not ro["success"].any()


def test_in_hand_creep_is_the_slip_in_the_wrist_frame():
    """Creep (issue 24): an object sliding 2 mm/s in the wrist's frame while wrist and object swing
    together through the world reads 2 mm/s; a rigidly carried object reads 0; a hold under 1 s
    reads None."""
    T, fps = 60, 30.0
    t = np.arange(T) / fps
    ang = 0.8 * t                                          # the wrist turns and travels
    Rw = Rotation.from_euler("z", ang[:, None])
    wrist = np.stack([0.3 * t, 0.1 * np.sin(t), np.full(T, 1.0)], 1)
    local = np.stack([0.05 + 0.002 * t, np.zeros(T), np.zeros(T)], 1)
    rec = {"body_quat": Rw.as_quat()[None, :, None].astype(np.float32),
           "body_pos": wrist[None, :, None].astype(np.float32),
           "object_pos": (wrist + Rw.apply(local))[None].astype(np.float32)}
    held = np.ones(T, bool)
    assert R.in_hand_creep(rec, 0, held, 0, fps) == pytest.approx(2.0, abs=0.05)
    rec0 = dict(rec, object_pos=(wrist + Rw.apply(np.tile(local[:1], (T, 1))))[None].astype(np.float32))
    assert abs(R.in_hand_creep(rec0, 0, held, 0, fps)) < 0.02
    short = np.zeros(T, bool)
    short[10:35] = True
    assert R.in_hand_creep(rec, 0, short, 0, fps) is None
