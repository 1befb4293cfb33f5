"""The built humanoid's right hand, closed by PD around a cylinder, holds it against gravity.

Issue 4: the hand-only scene of the hand prior (the wrist's subtree on a forearm anchor welded to
the world at its rest pose, ``Scene(..., hand_only=True)``), a cylinder made by
``objects.prepare_object`` (mass = volume x ``sim.object_density``) laid across the palm, the
finger flexion hinges driven by PD to a closed pose inside the humanoid's joint limits while the
object is pinned (0.5 s), then the object is freed and 2 s (240 physics steps at 120 Hz = 60
policy steps) are simulated under gravity. Two worlds of one scene: fingers closed (must hold the
object, in contact) and fingers open (control: it must fall), so the test can fail.

Everything is built in ``tmp_path`` from the synthetic SMPL-X model (no ``results/`` needed);
the humanoid has no pose statistics, so its limits are ``humanoid.default_limits_deg``.
The cylinder's placement comes from the hand MJCF: the palm normal is the palm box's thin axis,
signed towards where the fingertips move when the flexion hinges close.
"""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.grasp_rig import FINGERS, HOLD_STEPS, cylinder_hold

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def grasp(tmp_path_factory):
    out = cylinder_hold(load_config("smoke"), tmp_path_factory.mktemp("grasp"), hold_steps=180)   # 6 s
    assert int((out["closed_goal"] > 0).sum()) == 3 * (len(FINGERS) + 1)
    return out


def test_closed_hand_holds_cylinder_2s(grasp):
    disp = (grasp["traj"][:HOLD_STEPS, 0] - grasp["p0"][0]).norm(dim=1)
    drop = grasp["p0"][0, 2] - grasp["traj"][HOLD_STEPS - 1, 0, 2]
    print(f"closed hand: max displacement {disp.max():.4f} m, final drop {drop:.4f} m")
    assert grasp["nan"] == 0
    assert disp.max() < 0.03, disp.max()
    # still in the hand: several hand bodies touch it, and the hand carries its weight
    f = grasp["f_hand"][0]
    assert int((f.norm(dim=1) > 1e-3).sum()) >= 3, f
    weight = grasp["mass"] * grasp["g"]
    assert abs(abs(float(f[:, 2].sum())) - weight) < 0.5 * weight, (f[:, 2].sum(), weight)
    # the fingers really closed on it (stopped by the object short of the goal, but flexed)
    q, goal = grasp["closed_q"], grasp["closed_goal"]
    flex = goal > 0
    assert (q[flex] > 0.2 * goal[flex]).all()


def test_held_cylinder_creeps_less_than_5mm_in_6s(grasp):
    """Issue 24: the in-hand creep does not go on: the held cylinder's displacement from its
    release pose stays under 5 mm over 6 s (the creep rate, mm/s after the first second, is the
    rig's metric, ``sim.grasp_rig.creep_stats``). Measured with the defaults: 3.6 mm at 6 s, 0.12 mm/s
    (6.3 mm with the earlier finger solimp and no effort limit, 15.5 mm before issue 24;
    docs/decisions.md "Finger effort limit")."""
    c = grasp["creep"]
    print("creep:", c)
    assert c["duration_s"] == pytest.approx(6.0, abs=0.05)
    assert c["disp_6s_m"] < 0.005, c


def test_open_hand_drops_cylinder(grasp):
    drop = grasp["p0"][1, 2] - grasp["traj"][-1, 1, 2]
    print(f"open hand: drop {drop:.4f} m")
    assert drop > 0.10, drop
