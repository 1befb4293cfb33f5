"""Scene tests on the warp CPU device with a stand-in hand MJCF (the SMPL-X humanoid is tested in
test_sim_humanoid.py). One scene of 4 worlds is built once per module (kernel compile: ~40 s the
first time, cached in ~/.cache/warp afterwards)."""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim import pd
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object

torch.set_num_threads(1)
W = 4


def test_theta_hat_hand_current_body_centre():
    theta = torch.tensor([[0.3, -0.2]])
    centre = torch.tensor([0.1, 0.5])
    is_hand = torch.tensor([True, False])
    k_s = torch.tensor([0.5, 1.0])
    a = torch.tensor([[1.0, -1.0]])
    # hand: 0.3 + 0.5*1 = 0.8 ; body: 0.5 + 1*(-1) = -0.5
    assert torch.allclose(pd.theta_hat(theta, centre, is_hand, k_s, a), torch.tensor([[0.8, -0.5]]))


def test_pd_torque_hand_computed():
    tau = pd.pd_torque(torch.tensor([1.0]), torch.tensor([0.25]), torch.tensor([2.0]),
                       torch.tensor([100.0]), torch.tensor([10.0]))
    assert torch.allclose(tau, torch.tensor([100 * 0.75 - 20.0]))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    from fullbody_grasp.sim import Scene

    d = tmp_path_factory.mktemp("scene")
    cfg = load_config("smoke")
    hand_mjcf(d / "humanoid" / "humanoid.xml", root_z=0.3)
    primitive_object(d / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    return Scene(cfg, d / "humanoid", d / "objects" / "box", W, "cpu")


def _box_on_table(scene, mask=None):
    top = scene.cfg.sim.table_height
    pose = torch.tensor([0.0, 0.0, top + 0.05 + 1e-3, 0.0, 0.0, 0.0, 1.0])
    scene.reset(mask=mask, object_pose=pose)


def test_layout(scene):
    assert scene.num_actions == 3 * (1 + 3 * 3)          # wrist + 3 fingers x 3 joints, 3 hinges each
    assert scene.hand_body_names[0] == "right_wrist" and len(scene.hand_body_names) == 10
    assert "pelvis" in scene.body_names and "pelvis" not in scene.hand_body_names
    s = scene.state()
    assert s["joint_q"].shape == (W, scene.num_actions)
    assert s["contact_hand_object"].shape == (W, 10, 3)


def test_box_rests_on_table_reads_weight(scene):
    _box_on_table(scene)
    zero = torch.zeros(W, scene.num_actions)
    for _ in range(15):
        scene.step(zero)
    s = scene.state()
    f = s["contact_object_table"]
    assert torch.allclose(f[:, 2], torch.full((W,), 9.81), atol=0.1), f
    assert f[:, :2].abs().max() < 0.05
    assert torch.allclose(s["table_pos"][:, 2], torch.full((W,), scene.cfg.sim.table_height))
    assert (s["object_pos"][:, 2] - scene.cfg.sim.table_height - 0.05).abs().max() < 5e-3


def test_masked_reset_touches_only_masked_worlds(scene):
    _box_on_table(scene)
    zero = torch.zeros(W, scene.num_actions)
    for _ in range(3):
        scene.step(zero)
    before = {k: v.clone() for k, v in scene.state().items()}
    mask = torch.tensor([False, True, False, True])
    new_obj = torch.tensor([[0.2, 0.1, 1.2, 0, 0, 0, 1.0], [-0.2, 0.0, 1.3, 0, 0, 0, 1.0]])
    scene.reset(mask=mask, object_pose=new_obj, joint_q=torch.full((2, scene.num_actions), 0.1))
    after = scene.state()
    for k in ("object_pos", "joint_q", "root_pos", "body_pos"):
        assert torch.equal(after[k][~mask], before[k][~mask]), k
    assert torch.allclose(after["object_pos"][mask], new_obj[:, :3])
    assert torch.allclose(after["joint_q"][mask], torch.full((2, scene.num_actions), 0.1))


def test_per_world_reset_without_sync_matches_masked_rows_and_survives_inference_mode(scene):
    """W-row inputs take Scene.reset's torch.where path (no nonzero): only masked worlds change; a
    step under torch.inference_mode (as rsl-rl's rollout) does not break a later reset outside it."""
    _box_on_table(scene)
    with torch.inference_mode():
        for _ in range(2):
            scene.step(torch.zeros(W, scene.num_actions))
    before = {k: v.clone() for k, v in scene.state().items()}
    mask = torch.tensor([True, False, False, True])
    obj = torch.tensor([[0.2, 0.1, 1.2, 0, 0, 0, 1.0]]).repeat(W, 1)
    q = torch.full((W, scene.num_actions), 0.05)
    scene.reset(mask=mask, object_pose=obj, joint_q=q)        # W rows: the sync-free path
    after = scene.state()
    for k in ("object_pos", "joint_q", "root_pos", "body_pos"):
        assert torch.equal(after[k][~mask], before[k][~mask]), k
    assert torch.allclose(after["object_pos"][mask], obj[mask, :3])
    assert torch.allclose(after["joint_q"][mask], q[mask])
    assert not after["reset_by_guard"].any()


def _run(scene, n, nan_world=None):
    _box_on_table(scene)
    torch.manual_seed(0)
    acts = [0.3 * torch.randn(W, scene.num_actions) for _ in range(n)]
    n0 = scene.nan_count
    for i, a in enumerate(acts):
        if nan_world is not None and i == 2:
            scene.jq[nan_world, scene.act_q[:3]] = float("nan")
        scene.step(a)
    return {k: v.clone() for k, v in scene.state().items()}, scene.nan_count - n0


def test_nan_world_reset_and_counted_others_bitwise_untouched(scene):
    ref, n_ref = _run(scene, 6)
    got, n_nan = _run(scene, 6, nan_world=1)
    assert n_ref == 0 and n_nan == 1
    keep = torch.tensor([True, False, True, True])
    for k, v in ref.items():
        if k == "reset_by_guard":
            continue
        assert torch.isfinite(got[k]).all(), k
        assert torch.equal(got[k][keep], v[keep]), k


def test_nan_guard_saves_an_incident_that_replays(scene, tmp_path):
    """A planted NaN: the guard resets world 2, writes one small npz of that world's pre-step state and actions
    (sim/nan_guard.py), and stepping a scene put back into that state with those actions resets it again."""
    import numpy as np

    from fullbody_grasp.sim.nan_guard import replay_incident

    scene.incident_dir = tmp_path / "nan"
    try:
        _run(scene, 4, nan_world=2)
    finally:
        scene.incident_dir = None
    files = sorted((tmp_path / "nan").glob("nan_step*.npz"))
    assert len(files) == 1 and files[0].stat().st_size < 20_000
    d = np.load(files[0])
    assert d["world"].tolist() == [2] and d["reason"].tolist() == ["nonfinite"]
    assert np.isnan(d["pre_joint_q"][0]).sum() == 3 and np.isfinite(d["snap_q"]).all()
    assert d["actions"].shape == (1, scene.num_actions) and not np.isfinite(d["post_joint_q"]).all()
    _box_on_table(scene)
    out = replay_incident(scene, files[0])
    assert out["worlds"] == [2] and out["reproduced"] and not np.isfinite(out["joint_q"]).all()
    assert torch.isfinite(scene.state()["joint_q"]).all()      # the guard restored it again
    with pytest.raises(ValueError, match="objects"):
        np.savez(tmp_path / "other.npz", **{**dict(d), "object_names": np.array(["mug"])})
        replay_incident(scene, tmp_path / "other.npz")


def test_pinned_object_does_not_move_under_push(scene):
    import warp as wp

    _box_on_table(scene)
    zero = torch.zeros(W, scene.num_actions)
    for _ in range(3):
        scene.step(zero)
    p0 = scene.state()["object_pos"].clone()
    scene.set_object_pinned(True)
    push = torch.zeros(W, scene.B_local, 6)
    push[:, scene.info.object_body, 0] = 50.0           # 50 N sideways on a 1 kg box
    try:
        for _ in range(10):
            for st in (scene.state_0, scene.state_1):
                wp.to_torch(st.body_f).view(W, scene.B_local, 6).copy_(push)
            scene.step(zero)
        p1 = scene.state()["object_pos"].clone()
    finally:
        for st in (scene.state_0, scene.state_1):
            wp.to_torch(st.body_f).zero_()
        scene.set_object_pinned(False)
    assert (p1 - p0).abs().max() < 1e-3, p1 - p0
    # free again: the same push now moves it
    for _ in range(5):
        for st in (scene.state_0, scene.state_1):
            wp.to_torch(st.body_f).view(W, scene.B_local, 6).copy_(push)
        scene.step(zero)
    for st in (scene.state_0, scene.state_1):
        wp.to_torch(st.body_f).zero_()
    assert (scene.state()["object_pos"][:, 0] - p0[:, 0]).min() > 0.01
