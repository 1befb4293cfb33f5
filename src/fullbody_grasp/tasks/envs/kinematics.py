"""Batched forward kinematics of the humanoid MJCF in torch (the motion library's reference poses).

Why our own FK: the discriminator compares features of simulated states with features of the
reference motion. Computing both from the *same* body frames (the MJCF's bodies, not SMPL-X's
joints) keeps demo and policy features identical by construction for an identical pose; a test
checks this FK against the simulator's body poses.

MJCF semantics used (MuJoCo): a body's frame is its parent's frame composed with the body's
``pos``/``quat`` (w, x, y, z in the file); the hinges of a body then rotate it in the order they
are listed, each about its ``axis`` (body frame) through its ``pos``. A ``freejoint`` body (the
root) takes the given root pose. Newton folds a body's hinges into one D6 joint whose
coordinates are named ``"<hinge1>_<hinge2>_<hinge3>:<k>"`` (``Scene.dof_names``); ``dof_names``
passed here pick and order the coordinates exactly like the scene's actions. Hinges the scene
does not actuate (e.g. the fixed wrist of the hand-only scene) stay at 0.

Quaternions are (x, y, z, w) like the rest of ``tasks``.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import torch

from ..rotations import quat_from_axis_angle, quat_mul, quat_rotate


def _vec(s: str | None, default: str) -> list[float]:
    return [float(v) for v in (s or default).split()]


@dataclass
class _Body:
    name: str
    parent: int                 # index into bodies, -1 = world
    pos: list                   # in the parent frame
    quat_xyzw: list
    hinges: list                # [(name, axis, pos)]
    free: bool


def parse_mjcf_tree(mjcf: Path) -> list[_Body]:
    """Bodies of the MJCF in depth-first order (parents before children)."""
    mjcf = Path(mjcf)
    if not mjcf.is_file():
        raise FileNotFoundError(f"{mjcf}: humanoid MJCF not found; run the build_humanoid stage")
    wb = ET.parse(mjcf).getroot().find("worldbody")
    if wb is None:
        raise ValueError(f"{mjcf}: no <worldbody>")
    out: list[_Body] = []

    def visit(elem, parent: int) -> None:
        for b in elem.findall("body"):
            if b.get("euler") or b.get("axisangle") or b.get("xyaxes") or b.get("zaxis"):
                raise ValueError(f"{mjcf}: body {b.get('name')} uses euler/axisangle/xyaxes/zaxis; "
                                 "the FK reads pos/quat only (write the MJCF with quat)")
            w, x, y, z = _vec(b.get("quat"), "1 0 0 0")
            hinges, free = [], b.find("freejoint") is not None
            for j in b.findall("joint"):
                jt = j.get("type", "hinge")
                if jt == "free":
                    free = True
                elif jt == "hinge":
                    hinges.append((j.get("name"), _vec(j.get("axis"), "0 0 1"), _vec(j.get("pos"), "0 0 0")))
                else:
                    raise ValueError(f"{mjcf}: joint {j.get('name')} of type {jt}; only hinge/free are supported")
            out.append(_Body(b.get("name"), parent, _vec(b.get("pos"), "0 0 0"), [x, y, z, w], hinges, free))
            visit(b, len(out) - 1)

    visit(wb, -1)
    if not out:
        raise ValueError(f"{mjcf}: no bodies")
    return out


class ChainFK:
    """Body world poses from (root pose, joint coordinates) for batches of frames.

    ``fk(root_pos (N,3), root_quat (N,4), joint_q (N,A)) -> (pos (N,B,3), quat (N,B,4))`` with
    bodies in ``body_names`` order and coordinates in ``dof_names`` order. For a fixed-root MJCF
    (hand-only) the root pose arguments are ignored (``root_pos`` may be None); ``ignore_root``
    keeps the root at its MJCF rest pose even when a pose is given (the hand prior's fixed hand).
    """

    def __init__(self, mjcf: Path, dof_names: list[str], body_names: list[str] | None = None,
                 device="cpu", ignore_root: bool = False):
        self.ignore_root = ignore_root
        self.bodies = parse_mjcf_tree(mjcf)
        names = [b.name for b in self.bodies]
        self.body_names = list(body_names) if body_names is not None else names
        missing = [n for n in self.body_names if n not in names]
        if missing:
            raise ValueError(f"{mjcf}: bodies {missing} requested but not in the MJCF")
        self.out_rows = torch.tensor([names.index(n) for n in self.body_names], device=device)
        self.floating = self.bodies[0].free
        # each hinge -> column of joint_q (or -1 = fixed at 0)
        col = {n: i for i, n in enumerate(dof_names)}
        self.hinge_cols: list[list[int]] = []
        used = set()
        for b in self.bodies:
            label = "_".join(h[0] for h in b.hinges)
            cols = [col.get(f"{label}:{k}", col.get(h[0], -1)) for k, h in enumerate(b.hinges)]
            used.update(c for c in cols if c >= 0)
            self.hinge_cols.append(cols)
        unused = [dof_names[i] for i in range(len(dof_names)) if i not in used]
        if unused:
            raise ValueError(f"{mjcf}: scene coordinates {unused[:4]}... have no hinge in the MJCF "
                             "(humanoid folder and scene out of sync?)")
        self.num_dofs = len(dof_names)
        f = dict(dtype=torch.float32, device=device)
        self.local_pos = torch.tensor([b.pos for b in self.bodies], **f)
        self.local_quat = torch.tensor([b.quat_xyzw for b in self.bodies], **f)
        self.local_quat = self.local_quat / self.local_quat.norm(dim=-1, keepdim=True)
        self.axes = [[torch.tensor(h[1], **f) for h in b.hinges] for b in self.bodies]
        self.jpos = [[torch.tensor(h[2], **f) for h in b.hinges] for b in self.bodies]

    def hinge_names(self, dof_names: list[str]) -> list[str]:
        """The MJCF hinge name behind each scene coordinate ``"<h1>_<h2>_<h3>:<k>"`` (or a bare hinge name)."""
        lookup = {}
        for b in self.bodies:
            label = "_".join(h[0] for h in b.hinges)
            for k, h in enumerate(b.hinges):
                lookup[f"{label}:{k}"] = h[0]
                lookup[h[0]] = h[0]
        missing = [d for d in dof_names if d not in lookup]
        if missing:
            raise ValueError(f"scene coordinates {missing[:4]} have no hinge in the MJCF")
        return [lookup[d] for d in dof_names]

    def parent_name(self, name: str) -> str | None:
        """Name of a body's parent body (None for the root)."""
        b = self.bodies[[x.name for x in self.bodies].index(name)]
        return self.bodies[b.parent].name if b.parent >= 0 else None

    def to(self, device) -> "ChainFK":
        self.out_rows = self.out_rows.to(device)
        self.local_pos, self.local_quat = self.local_pos.to(device), self.local_quat.to(device)
        self.axes = [[a.to(device) for a in ax] for ax in self.axes]
        self.jpos = [[p.to(device) for p in jp] for jp in self.jpos]
        return self

    def fk(self, root_pos: torch.Tensor | None, root_quat: torch.Tensor | None,
           joint_q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        n = joint_q.shape[0]
        if joint_q.shape[-1] != self.num_dofs:
            raise ValueError(f"ChainFK: joint_q has {joint_q.shape[-1]} coordinates, expected {self.num_dofs}")
        pos: list[torch.Tensor] = []
        quat: list[torch.Tensor] = []
        for i, b in enumerate(self.bodies):
            lp = self.local_pos[i].expand(n, 3)
            lq = self.local_quat[i].expand(n, 4)
            if b.parent < 0:
                if b.free and root_pos is not None and not self.ignore_root:
                    p, q = root_pos, root_quat / root_quat.norm(dim=-1, keepdim=True)
                else:
                    p, q = lp, lq
            else:
                pp, pq = pos[b.parent], quat[b.parent]
                p, q = pp + quat_rotate(pq, lp), quat_mul(pq, lq)
            for k, c in enumerate(self.hinge_cols[i]):
                if c < 0:
                    continue
                r = quat_from_axis_angle(self.axes[i][k].expand(n, 3), joint_q[:, c])
                jp = self.jpos[i][k].expand(n, 3)
                # rotation about an axis through the joint position jp (body frame)
                p = p + quat_rotate(q, jp - quat_rotate(r, jp))
                q = quat_mul(q, r)
            pos.append(p)
            quat.append(q)
        P = torch.stack(pos, 1)[:, self.out_rows]
        Q = torch.stack(quat, 1)[:, self.out_rows]
        return P, Q


def fingertip_offsets(mjcf: Path, tip_bodies: list[str]) -> torch.Tensor:
    """(T, 3) fingertip points in the frames of the distal bodies ``tip_bodies`` (the simulator has
    no fingertip bodies; the paper's x_all includes the fingertips, issue 24): the support point of
    the body's collision geom along the bone direction (the body's offset from its parent joint),
    i.e. the end of the distal phalanx. Capsule/sphere: the far end point plus the radius; cylinder:
    the far rim; box: the far corner. The same offsets give the reference's tips (``hoi_refs``, by
    FK) and the simulated ones (``HOIEnv``), so the two are comparable by construction."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    mjcf = Path(mjcf)
    root = ET.parse(mjcf).getroot()
    bodies = {b.get("name"): b for b in root.iter("body")}
    out = []
    for name in tip_bodies:
        b = bodies.get(name)
        if b is None:
            raise ValueError(f"{mjcf}: no body '{name}' (prior_env.hand_tip_bodies)")
        d = np.asarray(_vec(b.get("pos"), "0 0 0"), float)
        if np.linalg.norm(d) < 1e-9:
            raise ValueError(f"{mjcf}: body '{name}' sits on its parent's joint; no bone direction for its tip")
        d /= np.linalg.norm(d)
        g = b.find("geom")
        if g is None:
            out.append(np.zeros(3))
            continue
        kind = g.get("type", "sphere")
        size = np.asarray(_vec(g.get("size"), "0"), float)
        if kind in ("capsule", "cylinder") and g.get("fromto"):
            ft = np.asarray(_vec(g.get("fromto"), ""), float)
            a, e = ft[:3], ft[3:]
            end = e if e @ d >= a @ d else a
            u = (e - a) / max(np.linalg.norm(e - a), 1e-12)
            if kind == "capsule":
                p = end + size[0] * d
            else:
                perp = d - (d @ u) * u
                n = np.linalg.norm(perp)
                p = end + (size[0] * perp / n if n > 1e-9 else 0.0)
        elif kind == "sphere":
            p = np.asarray(_vec(g.get("pos"), "0 0 0"), float) + size[0] * d
        elif kind == "box":
            c = np.asarray(_vec(g.get("pos"), "0 0 0"), float)
            w, x, y, z = _vec(g.get("quat"), "1 0 0 0")
            R = Rotation.from_quat([x, y, z, w]).as_matrix()
            p = c + sum(size[i] * np.sign(R[:, i] @ d) * R[:, i] for i in range(3))
        else:
            raise ValueError(f"{mjcf}: body '{name}' geom type '{kind}' (or capsule without fromto) has no "
                             "fingertip rule; use a capsule/cylinder (fromto), sphere or box")
        out.append(p)
    return torch.tensor(np.stack(out), dtype=torch.float32)


def points_in_frames(pos: torch.Tensor, quat: torch.Tensor, local: torch.Tensor) -> torch.Tensor:
    """World points (..., T, 3) of body-frame points ``local`` (T, 3) on bodies (..., T, 3/4)."""
    return pos + quat_rotate(quat, local.expand_as(pos))
