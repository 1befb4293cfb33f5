"""Rendered videos and exports (issue 15): an exported .npz reproduces the rollout's SMPL-X
vertices through plain smplx (< 1 mm); a rendered MP4 has one frame per policy step and shows
contacts in red; a rerun recording holds one body mesh per frame and the contact forces."""
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation



@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    import torch

    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx

    torch.set_num_threads(1)
    d = tmp_path_factory.mktemp("bm")
    write_synthetic_smplx(d, seed=0)
    return d


def _params(T: int, rng) -> dict:
    """A plausible SMPL-X parameter sequence (float64, hands absolute): bent fingers, moving root."""
    t = np.linspace(0, 1, T)[:, None]
    return {"transl": np.array([0.1, -0.2, 0.95]) + 0.3 * t * np.array([1.0, 0.5, 0.1]),
            "global_orient": np.tile(Rotation.from_euler("xz", [90, 30], degrees=True).as_rotvec(), (T, 1)),
            "body_pose": 0.3 * rng.standard_normal((1, 63)) * t,
            "left_hand_pose": 0.2 * rng.standard_normal((T, 45)),
            "right_hand_pose": 0.6 * np.abs(rng.standard_normal((1, 45))) * (0.3 + t)}


class _Clip:   # what eval.policy_eval.rollout_arrays reads of a test clip
    def __init__(self, name, T):
        self.name, self.object_name = name, "box"
        self.transl = np.zeros((T, 3))
        self.target_frames = np.array([2, 4])
        self.wrist_target_pos = np.zeros((2, 3))


def _rollouts_npz(path: Path, params: list, H: int = 3, B: int = 5) -> Path:
    """A rollouts.npz written by the evaluate stage's own array builder (clips of unequal length)."""
    from fullbody_grasp.eval.policy_eval import rollout_arrays

    T = max(p["transl"].shape[0] for p in params)
    n = len(params)
    rng = np.random.default_rng(1)
    rec = {"n_frames": np.array([p["transl"].shape[0] for p in params]),
           "object_pos": rng.standard_normal((n, T, 3)).astype(np.float32),
           "object_quat": np.tile(np.array([0, 0, 0, 1], np.float32), (n, T, 1)),
           "table_pos": np.zeros((n, T, 3), np.float32), "table_quat": np.tile(np.array([0, 0, 0, 1], np.float32), (n, T, 1)),
           "body_pos": rng.standard_normal((n, T, B, 3)).astype(np.float32), "hand_contact": np.zeros((n, T), bool),
           "hand_object_force": rng.standard_normal((n, T, H, 3)).astype(np.float32)}
    clips = [_Clip(f"s1/box_lift@{i}", p["transl"].shape[0]) for i, p in enumerate(params)]
    joints = [np.zeros((p["transl"].shape[0], 55, 3), np.float32) for p in params]
    scored = [{"manipulation": {"success": i == 0}} for i in range(n)]
    arrays = rollout_arrays(clips, joints, {"box": (list(range(n)), rec)}, scored, params)
    arrays["hand_body_names"] = np.array([f"hand{k}" for k in range(H)])
    arrays["body_names"] = np.array([f"b{k}" for k in range(B - H)] + [f"hand{k}" for k in range(H)])
    np.savez_compressed(path, profile="smoke", data_source="synthetic", method="ours", variant="full",
                        split="goal_test", **arrays)
    return path


def test_exported_npz_reproduces_rollout_vertices_through_smplx(model_dir, tmp_path):
    import torch

    from fullbody_grasp.bodymodel.model import model_file
    from fullbody_grasp.report import export

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    params = [_params(9, rng), _params(6, rng)]
    npz = _rollouts_npz(tmp_path / "rollouts.npz", params)
    motions = export.rollout_motions(npz, 30.0)
    assert [m.n_frames for m in motions] == [9, 6]
    model = export.body_model(model_dir)
    box = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * 0.05, np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]))
    for m, p in zip(motions, params):
        ref = export.vertices(model, p)                      # the rollout's vertices (float64 params, our model)
        out = export.write_smplx_npz(m, tmp_path / f"{export.safe_name(m.name)}.npz", *box, [1.0, 0.6, 0.04])
        verts, _ = export.load_smplx_npz(out, model_file(model_dir))   # plain smplx, the documented recipe
        err = np.linalg.norm(verts - ref, axis=-1).max()
        assert verts.shape == ref.shape and err < 1e-3, f"{m.name}: max vertex error {err * 1e3:.3f} mm"
        d = np.load(out)
        assert np.allclose(d["object_transl"], m.object_pos, atol=1e-6)
        assert np.allclose(d["hand_object_force"], m.hand_object_force)
        # GRAB's convention (row vectors, v @ R + t) gives the same object vertices
        R_grab = Rotation.from_rotvec(d["object_global_orient_grab"][3]).as_matrix()
        R_ours = Rotation.from_rotvec(d["object_global_orient"][3]).as_matrix()
        assert np.allclose(box[0] @ R_grab, (R_ours @ box[0].T).T, atol=1e-6)
    # the flag matters: loaded as smplx's default (hand mean added), the right hand moves by > 1 mm
    import smplx
    d = np.load(out)
    m2 = smplx.create(str(model_file(model_dir)), model_type="smplx", use_pca=False, flat_hand_mean=False,
                      batch_size=int(d["n_frames"]))
    v2 = m2(**{k: torch.from_numpy(d[k]) for k in export.POSE_KEYS}).vertices.detach().numpy()
    assert np.linalg.norm(v2 - verts, axis=-1).max() > 1e-3


def _mesh_clip(model_dir, T: int, contact_from: int):
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.report import export
    from fullbody_grasp.report.render import MeshClip

    model = export.body_model(model_dir)
    p = _params(T, np.random.default_rng(2))
    v = export.vertices(model, p)
    faces = model.faces.astype(np.int64)
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), faces, [21] + list(range(40, 55))).vertex_ids
    contact = np.zeros(v.shape[:2], bool)
    contact[contact_from:, hand] = True
    wrist = v[:, hand].mean(1)
    import trimesh

    box = trimesh.creation.box((0.08, 0.08, 0.08))
    return MeshClip("test clip", v, faces, contact, hand, np.asarray(box.vertices), np.asarray(box.faces),
                    wrist + np.array([0.0, 0.0, -0.08]), np.tile([0.0, 0.0, 0.0, 1.0], (T, 1)),
                    np.array([wrist[0, 0], wrist[0, 1], 0.7]), np.array([0.0, 0.0, 0.0, 1.0]), np.array([1.0, 0.6, 0.04]))


def _red_pixels(frame: np.ndarray) -> int:
    f = frame.astype(int)
    return int(((f[..., 0] > 170) & (f[..., 1] < 90) & (f[..., 2] < 90)).sum())


def test_rendered_video_has_one_frame_per_policy_step_and_red_contacts(model_dir, tmp_path):
    from PIL import Image

    from fullbody_grasp.report import render

    T = 7
    clip = _mesh_clip(model_dir, T, contact_from=4)
    frames = list(render.render_frames([clip], (192, 144)))
    assert len(frames) == T and frames[0].shape == (144, 2 * 192, 3)
    assert _red_pixels(frames[0]) == 0, "red pixels without any contact"
    assert _red_pixels(frames[5]) > 50, "contact vertices are not drawn red"
    assert not np.array_equal(frames[1], frames[6]), "frames do not change with the motion"
    n = render.write_mp4(frames, tmp_path / "c.mp4", 30.0)
    assert n == T and render.count_mp4_frames(tmp_path / "c.mp4") == T
    render.write_gif(frames, tmp_path / "c.gif", 30.0, stride=3, scale=0.5, region=(144, 192))
    g = Image.open(tmp_path / "c.gif")
    assert g.n_frames == 3 and g.size == (96, 72)
    assert render.still_frame(clip) == 4


def test_contacts_hidden_behind_the_fingers_still_show_red(model_dir, tmp_path):
    """The apple clip: 134 contact vertices on the palm side, no red pixel. Contacts only on the hand's side
    facing away from the fixed camera stay invisible unless their surrounding skin is drawn red too."""
    from fullbody_grasp.report import render

    T = 2
    clip = _mesh_clip(model_dir, T, contact_from=0)
    n = render.vertex_normals(clip.vertices[0].astype(float), clip.faces)
    away = np.zeros(clip.contact.shape[1], bool)
    away[clip.hand_ids] = (n[clip.hand_ids] @ render._camera_dirs(clip)) < -0.6   # faces away from the camera
    assert away.sum() > 20
    clip.contact[:] = away
    frame = next(iter(render.render_frames([clip], (192, 144))))
    assert _red_pixels(frame[:, :192]) > 30, "contacts on the hidden side of the hand draw no red in the fixed view"
    shade = render.contact_shading(clip.vertices[0], away)
    assert shade[away].min() == 1.0 and 1.0 < shade.sum() and shade.sum() < 3 * len(clip.hand_ids)   # a halo, not the body


def test_gif_shows_rollout_beside_ground_truth(tmp_path):
    from PIL import Image

    from fullbody_grasp.report import render

    h, w = 288, 384
    frames = []
    for i in range(6):
        f = np.zeros((2 * h, 2 * w, 3), np.uint8)
        f[:h, :w] = (200, 0, 0)       # row 1 (rollout), fixed view
        f[h:, :w] = (0, 0, 200)       # row 2 (ground truth), fixed view
        frames.append(f)
    g = render.write_gif(frames, tmp_path / "c.gif", 30.0, stride=3, scale=1.0, region=(h, w), rows_side_by_side=2)
    im = Image.open(g).convert("RGB")
    assert im.size == (2 * w, h) and im.size[0] >= 640
    assert im.getpixel((10, 10))[0] > 150 and im.getpixel((w + 10, 10))[2] > 150   # rollout | ground truth


def test_rerun_recording_holds_a_body_mesh_per_frame_and_contact_forces(model_dir, tmp_path):
    import rerun.chunk

    from fullbody_grasp.report import export

    T = 5
    clip = _mesh_clip(model_dir, T, contact_from=2)
    H = 3
    m = export.Motion("s1/box_lift@0", "policy rollout", {}, 30.0, "box", clip.object_pos, clip.object_quat,
                      clip.table_pos, clip.table_quat, {"profile": "smoke"},
                      np.ones((T, H, 3), np.float32), np.zeros((T, H, 3), np.float32), ["a", "b", "c"])
    path = export.write_rrd(m, clip, tmp_path / "c.rrd")
    rows: dict = {}
    for ch in rerun.chunk.RrdReader(path).stream():
        rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
    assert rows["/world/body"] == T + 1            # static mesh + one vertex update per frame
    assert rows["/world/object"] == T and rows["/world/contact_forces"] == T
    assert all(rows[f"/plots/hand_object_force/{n}"] == T for n in "abc")


def test_report_gallery_puts_each_still_in_its_clip_row(tmp_path):
    import json

    from fullbody_grasp.report.gallery import gallery_section

    rep, ev = tmp_path / "reports" / "smoke", tmp_path / "results" / "smoke" / "eval"
    (rep / "renders" / "goal_test").mkdir(parents=True)
    (ev / "full" / "goal_test").mkdir(parents=True)
    clips = [{"clip": f"s1/mug_lift@{i}", "object": "mug", "frames": 12, "fps": 30, "success": i == 1,
              "files": [f"s1_mug_lift_{i}.mp4", f"s1_mug_lift_{i}.gif", f"s1_mug_lift_{i}.png"],
              "exports": [f"results/smoke/exports/full/goal_test/s1_mug_lift_{i}.npz"]} for i in range(2)]
    (rep / "renders" / "goal_test" / "index.json").write_text(json.dumps(
        {"profile": "smoke", "data_source": "synthetic", "clips": clips}))
    (ev / "full" / "goal_test" / "per_clip.json").write_text(json.dumps(
        [{"name": "s1/mug_lift@1", "manipulation.success": True, "approaching.gd": 0.0042}]))
    text = gallery_section(rep, ev, ["goal_test", "s10_test"], tmp_path)
    rows = [ln for ln in text.splitlines() if ln.startswith("| ![")]
    assert len(rows) == 2 and "s10_test" not in text
    assert "(renders/goal_test/s1_mug_lift_0.png)" in rows[0] and "`s1/mug_lift@0`" in rows[0]
    assert "(renders/goal_test/s1_mug_lift_1.png)" in rows[1] and "| yes |" in rows[1] and "| 4.2 |" in rows[1]
    assert "[MP4](renders/goal_test/s1_mug_lift_1.mp4)" in rows[1]
    assert "(../../results/smoke/exports/full/goal_test/s1_mug_lift_1.npz)" in rows[1]
    assert gallery_section(rep, ev, ["s10_test"], tmp_path) == ""


def test_fbg_show_has_help(capsys):
    from fullbody_grasp.cli import main

    with pytest.raises(SystemExit) as e:
        main(["show", "--help"])
    assert e.value.code == 0 and "--ground-truth" in capsys.readouterr().out
