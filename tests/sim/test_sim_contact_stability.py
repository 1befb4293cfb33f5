"""Fingers pressing an object with full PD effort create no energy (issue 18, contact instability).

Cause found: hinges of gram-light phalanges (2-10 g, joint-space inertia ~1e-6 kg m^2) under a
position gain with no armature: h sqrt(kp / I) at 120 Hz is ~40 for kp = 20, far beyond the
explicit stability bound of the position term; on contact the finger overshoots into the object
and the solver pushes it out with the excess, which launched a 0.5 kg box at 86 m/s on the stick
rig of tests/tasks/test_hoi_env.py (MJCF without actuators: fixed gains, sim.armature 0). Fix: every
actuated DoF gets the humanoid's armature (``humanoid.armature_hand/body``; the built humanoid's
MJCF already carries it). Contact settings (cone, impratio, solver iterations) are unchanged.

Two rigs, root pinned, a free box resting on the table (the humanoid does not collide with the
table), fingers driven to their upper limits (full effort) for 1 s: the stick rig (fixed gains;
box overlapping the fingers by 4 mm as in the HOI test; every finger hinge) and the built SMPL-X
humanoid (every flexion hinge; box 1.5 cm below the fingers, the shoulder driven a further 0.3 rad
down so the arm presses the hand into it). A second world runs the same commands with the box far
away. No energy may come from the contact: the pressing hand is never faster than the free one
(+10 %), the box is not thrown (< 0.5 m/s, < 3 cm) and everything is at rest in the last third;
the hand must have touched the box (so the test cannot pass by missing it). A control run of the
stick rig with armature 0 must launch the box (the bug).
"""
import dataclasses
import json

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.testing import primitive_object

from test_humanoid_hold import REACH, hinge_names, pin_root

torch.set_num_threads(1)
BOX = 0.1
STEPS = 30                    # policy steps, 1 s
FINGERS = ("index", "middle", "ring", "pinky", "thumb")


def _is_finger(h):
    return any(f in h for f in FINGERS)


def _closing(sc, hinges, flexion_only):
    """(A,) bool: the DoF driven to their upper limit (finger hinges, not the wrist; with
    ``flexion_only`` just the flexion hinges: z closes the right fingers, x turns the thumb in)."""
    def closes(h):
        body, axis = h.rsplit("_", 1)
        digit = body.removeprefix("right_").rstrip("0123456789")
        if digit not in FINGERS:
            return False
        return not flexion_only or axis == ("x" if digit == "thumb" else "z")
    return torch.tensor([closes(h) for h in hinges])


def _press(sc, start, goal, close, overlap=0.004):
    """Two worlds with the same commands: world 0 with the box under the fingers (top ``overlap``
    above the lowest finger body origin minus 8 mm, the table under it), world 1 with box and
    table 50 m away (the free motion). Reset to ``start``; PD targets ``goal``, the ``close``
    DoF at their upper limits. Returns speeds (m/s) of both worlds, box displacement, contact."""
    assert sc.W == 2
    start = start.expand(2, -1).clone()
    sc.reset(joint_q=start)
    st = sc.state()
    fing = [i for i, n in enumerate(sc.body_names) if _is_finger(n)]
    fp = st["body_pos"][0, fing]
    centre = fp.mean(0).clone()
    centre[2] = fp[:, 2].min() - 0.008 + overlap - BOX / 2
    q0 = torch.tensor([0.0, 0.0, 0.0, 1.0])
    far = torch.tensor([50.0, 0.0, 0.0])
    obj = torch.stack([torch.cat([centre, q0]), torch.cat([centre + far, q0])])
    table = torch.stack([torch.cat([centre - torch.tensor([0.0, 0.0, BOX / 2]), q0]),
                         torch.cat([centre - torch.tensor([0.0, 0.0, BOX / 2]) + far, q0])])
    sc.reset(joint_q=start, object_pose=obj, table_pose=table)
    hand = [i for i, n in enumerate(sc.body_names) if _is_finger(n) or n == "right_wrist"]
    p0 = sc.state()["object_pos"].clone()
    v_obj, v_hand, touched = [], [], 0.0
    for _ in range(STEPS):
        theta = sc.state()["joint_q"]
        full = goal.expand(sc.W, -1).clone()
        full[:, close] = sc.limit_upper[close]          # fingers: close all the way
        a = torch.where(sc.is_hand, full - theta, full - sc.limit_centre) / sc.k_s
        sc.jq[:, sc.root_q:sc.root_q + 7] = sc.snap_q[:, sc.root_q:sc.root_q + 7]
        sc.jqd[:, :6] = 0.0
        sc.step(a)
        s = sc.state()
        v_obj.append(float(s["object_lin_vel"][0].norm()))
        v_hand.append(s["body_lin_vel"][:, hand].norm(dim=2).amax(1))
        touched = max(touched, float(s["contact_hand_object"][0].norm(dim=1).sum()))
    v_hand = torch.stack(v_hand)
    moved = float((sc.state()["object_pos"][0] - p0[0]).norm())
    return dict(v_obj=max(v_obj), v_obj_end=max(v_obj[-10:]), v_hand=float(v_hand[:, 0].max()),
                v_hand_free=float(v_hand[:, 1].max()), v_hand_end=float(v_hand[-10:, 0].max()),
                moved=moved, touched=touched, nan=int(sc.nan_count))


def _check(r):
    """No energy from the contact: the pressing hand is no faster than the same command in free
    air, the box is not thrown, and everything comes to rest (no pumping)."""
    assert r["nan"] == 0 and r["touched"] > 0.1, r                  # it did press on the box
    assert r["v_hand"] <= 1.1 * r["v_hand_free"] + 0.1, r
    assert r["v_obj"] < 0.5 and r["moved"] < 0.03, r
    assert r["v_hand_end"] < 0.1 and r["v_obj_end"] < 0.05, r


def _stick_scene(tmp_path, cfg):
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.tasks.envs.testing import stick_humanoid_mjcf

    primitive_object(tmp_path / "objects" / "box", cfg, "box", size=(BOX,) * 3, mass=0.5)
    stick = stick_humanoid_mjcf(tmp_path / "stick" / "humanoid.xml")
    sc = Scene(cfg, stick.parent, tmp_path / "objects" / "box", 2, "cpu")
    pin_root(sc)
    return sc


def test_stick_rig_press_creates_no_energy(tmp_path):
    cfg = load_config("smoke")
    sc = _stick_scene(tmp_path, cfg)
    q = sc.state()["joint_q"][:1].clone()
    r = _press(sc, q, q, _closing(sc, hinge_names(sc.dof_names), flexion_only=False))
    print("stick rig, armature from humanoid config:", r)
    _check(r)


def test_stick_rig_without_armature_launches_the_box(tmp_path):
    """Control: the cause reproduced (armature 0) must launch the box."""
    cfg = load_config("smoke")
    cfg.humanoid = dataclasses.replace(cfg.humanoid, armature_hand=0.0, armature_body=0.0)
    sc = _stick_scene(tmp_path, cfg)
    q = sc.state()["joint_q"][:1].clone()
    r = _press(sc, q, q, _closing(sc, hinge_names(sc.dof_names), flexion_only=False))
    print("stick rig, armature 0:", r)
    assert r["v_obj"] > 5.0 or r["nan"] > 0, r
    with pytest.raises(AssertionError):
        _check(r)


def test_humanoid_hand_press_creates_no_energy(tmp_path):
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid
    from fullbody_grasp.sim import Scene

    cfg = load_config("smoke")
    model_file = write_synthetic_smplx(tmp_path / "SMPLX_NEUTRAL.npz", seed=0)
    summary = build_humanoid(model_file, cfg.humanoid, tmp_path / "humanoid")
    (tmp_path / "humanoid" / "summary.json").write_text(json.dumps(summary))
    primitive_object(tmp_path / "objects" / "box", cfg, "box", size=(BOX,) * 3, mass=0.5)
    sc = Scene(cfg, tmp_path / "humanoid", tmp_path / "objects" / "box", 2, "cpu")
    pin_root(sc)
    hinges = hinge_names(sc.dof_names)
    goal = torch.zeros(1, len(hinges))
    for k, v in REACH.items():
        goal[0, hinges.index(k)] = v
    press = goal.clone()
    press[0, hinges.index("right_shoulder_z")] += 0.3           # push the hand down into the box
    press.clamp_(max=torch.tensor([summary["limits"][h][1] for h in hinges]))
    r = _press(sc, goal, press, _closing(sc, hinges, flexion_only=True), overlap=-0.015)          # no initial overlap: the arm brings the hand down
    print("SMPL-X humanoid:", r)
    _check(r)


def test_full_effort_closure_starting_in_contact_does_not_shove(tmp_path):
    """Issue 24, in the contact-start geometry: the built humanoid's hand-only scene, straight
    fingers resting on the top face of a free 0.1 kg box on the table (0 mm gap, no overlap: checked),
    beyond the thumb (which hangs 3 cm lower). Full-effort closure (flexion hinges driven to their
    upper limits) for 1 s with the configured finger contact parameters
    (``sim.finger_solref/solimp/solmix``) and finger effort limit (``humanoid.finger_effort_limit``).
    Targets: the box is moved at < 0.2 m/s and the fingers sink at most 3 mm into it (capsule
    geometry in the box frame, every policy step). Measured with the defaults: 0.038 m/s, 2.0 mm
    (without the effort limit: 0.25 m/s, 23 mm on impact, 9 mm at rest; docs/decisions.md
    "Finger effort limit")."""
    from fullbody_grasp.sim.grasp_rig import press_in_contact

    r = press_in_contact(load_config("smoke"), tmp_path)
    print("contact-start press:", {k: v for k, v in r.items() if not torch.is_tensor(v) and not isinstance(v, list)})
    assert r["nan"] == 0 and r["touched"] and r["sink_start"] == 0.0, r
    assert r["v_end"] < 0.05, r            # at rest by the end
    assert r["v_peak"] < 0.2, r["v_peak"]
    assert r["sink"] <= 0.003, r["sink"]
