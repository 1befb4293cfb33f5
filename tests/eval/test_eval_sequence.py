"""SMPL-X parameters -> EvalSequence -> metrics, on the synthetic SMPL-X-format model."""
import dataclasses

import numpy as np
import pytest

from fullbody_grasp.config import load_config

EV = dataclasses.replace(load_config("smoke", None).eval, geometry_backend="numpy")


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    import torch

    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx

    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("bm")
    write_synthetic_smplx(d, seed=0)
    return create_body_model(d, batch_size=1)


@pytest.mark.slow
def test_smplx_clip_floating_5mm_and_baseline_round_trip(model, tmp_path):
    import trimesh

    from fullbody_grasp.eval.baselines import BaselineClip, read_baseline_clip, write_baseline_clip
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.eval.sequence import RIGHT_WRIST, eval_sequence, smplx_forward, summarise

    T = 8
    params = {"transl": np.zeros((T, 3)), "body_pose": np.zeros((T, 63))}
    v0, j0 = smplx_forward(model, params)
    assert v0.shape == (T, 10475, 3) and j0.shape[0] == T
    lift = -v0[:, :, 2].min() + 0.005                       # lowest vertex 5 mm above the floor
    params["transl"][:, 2] = lift
    params["transl"][:, 0] = 0.02 * np.arange(T)             # and the whole body slides 2 cm/frame
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype(np.int64), EV.hand_joint_ids)
    box = trimesh.creation.box(extents=[0.05] * 3)
    clip = BaselineClip("c0", "cube", 30.0, dict(params, right_hand_pose=np.zeros((T, 45)),
                                                 left_hand_pose=np.zeros((T, 45)), global_orient=np.zeros((T, 3))),
                        "neutral", np.tile([3.0, 0, 0.5], (T, 1)), np.zeros((T, 3)))
    write_baseline_clip(tmp_path / "c0.npz", clip)
    clip = read_baseline_clip(tmp_path / "c0.npz")
    seq = eval_sequence("c0", model, clip.params, hand, "cube", box.vertices, box.faces, clip.object_transl,
                        clip.object_global_orient, clip.fps, phases=("approaching",))
    assert seq.wrist == pytest.approx(smplx_forward(model, clip.params)[1][:, RIGHT_WRIST])
    phases, po, scored = summarise([seq], EV)
    ap = phases["approaching"]
    assert ap["gd"] == pytest.approx(5.0, abs=1e-3)         # mm
    assert ap["fs"] == pytest.approx(100.0)                  # %
    assert ap["iv"] == 0.0 and ap["id"] == 0.0 and ap["cr"] == 0.0   # object 3 m away
    assert phases["manipulation"]["n_sequences"] == 0 and phases["manipulation"]["gd"] is None


def test_policy_step():
    from fullbody_grasp.eval.ground_truth import policy_step

    assert policy_step(120.0, 30) == 4 and policy_step(30.0, 30) == 1
    with pytest.raises(ValueError, match="not a multiple"):
        policy_step(100.0, 30)


@pytest.mark.slow
def test_ground_truth_sequence_subsamples_to_policy_rate(model, tmp_path):
    import trimesh

    from fullbody_grasp.eval.ground_truth import POSE_KEYS, ground_truth_sequence, load_object_mesh
    from fullbody_grasp.eval.hand import hand_mesh_from_weights

    class FakeClip:
        """The fields of data.preprocess_io.Clip that the ground-truth path reads."""
        def __init__(self, T, fps):
            self.name, self.object_name, self.fps = "s1/cube_lift@0", "cube", fps
            for k in POSE_KEYS:
                setattr(self, k, np.zeros((T, 63 if k == "body_pose" else 45 if "hand" in k else 3)))
            self.object_transl, self.object_global_orient = np.tile([2.0, 0, 1], (T, 1)), np.zeros((T, 3))

        def at_policy_rate(self, step):
            c = FakeClip(0, self.fps / step)
            for k in POSE_KEYS + ("object_transl", "object_global_orient"):
                setattr(c, k, getattr(self, k)[::step])
            return c

    mesh_dir = tmp_path / "dataset" / "tools/object_meshes/contact_meshes"
    mesh_dir.mkdir(parents=True)
    trimesh.creation.box(extents=[0.05] * 3).export(mesh_dir / "cube.ply")
    ov, of = load_object_mesh(tmp_path / "dataset", "cube")
    with pytest.raises(FileNotFoundError, match="prepare_dataset"):
        load_object_mesh(tmp_path / "dataset", "mug")
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype(np.int64), EV.hand_joint_ids)
    seq = ground_truth_sequence(FakeClip(16, 120.0), model, hand, ov, of, 30)
    assert seq.fps == 30.0 and seq.body_vertices.shape[0] == 4 and seq.targets is None
