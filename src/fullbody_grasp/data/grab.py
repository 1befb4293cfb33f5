"""GRAB sequence files: read them into a typed ``GrabSequence``, write one in GRAB's exact layout.

The on-disk layout (GRAB, Taheri et al. 2020; ``docs/data_format.md`` section "dataset")::

    <grab_root>/grab/sN/{object}_{intent}[_k].npz
    <grab_root>/tools/subject_meshes/{male,female}/sN.ply        subject template (vtemp)
    <grab_root>/tools/subject_meshes/{male,female}/sN_betas.npy  (1, 10)
    <grab_root>/tools/subject_meshes/{male,female}/sN_{l,r}hand.ply
    <grab_root>/tools/object_meshes/contact_meshes/{object}.ply
    <grab_root>/tools/object_meshes/contact_meshes/table.ply

Every key of a sequence ``.npz`` is a 0-d object array (``npz[k].item()``): ``gender``,
``sbj_id``, ``obj_name``, ``motion_intent``, ``framerate``, ``n_frames``, ``n_comps`` and the
dicts ``body``, ``lhand``, ``rhand``, ``object``, ``table``, ``contact``. Mesh entries hold paths
relative to ``grab_root``. World frame: z up, floor at z = 0.

Object and table poses (SPEC decision 9; this is the one place the convention is converted).
GRAB's files follow GRAB's object model (``tools/objectmodel.py``: ``v_template @ R + transl``
with row vectors), so a file's ``object.params.global_orient`` R_f places a vertex at
``v @ R_f + t`` = ``R_f^T v + t`` (column vectors). ``GrabSequence`` holds the column-vector
rotation R = R_f^T (axis-angle ``-global_orient``), so everything downstream (preprocessing, the
simulator, the metrics) uses ``R v + t``. ``object_orient_from_file`` (the reader) and
``object_orient_to_file`` (the writer, also used for the synthetic stand-in) convert; the table
follows the same convention.

Hand poses. GRAB stores each hand as ``n_comps`` (24) PCA coefficients of the SMPL-X/MANO hand
space, and ``body.params.fullpose`` (T, 165) with the hand *mean* already added. ``GrabSequence``
holds full 45-D axis-angle hand poses *with the mean included* (absolute joint rotations), i.e.
the values to feed an SMPL-X model built with ``use_pca=False, flat_hand_mean=True``. They are
taken from ``fullpose`` when present, else converted from the PCA coefficients with the model's
``hands_components{l,r}`` and ``hands_mean{l,r}`` (smplx: ``pose = pca @ components[:n] + mean``).

Dtypes are cast on load: float32 for motion and meshes, int64 for faces, int32 for contacts.
Contact labels: 0 = no contact, k > 0 = contact with SMPL-X joint k - 1.
"""
from __future__ import annotations

import os
import pickle
import re
import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Optional

import numpy as np

# GRAB's subject genders (GRAB paper / NOTES.md "GRAB sequence files")
GRAB_GENDERS = {"s1": "male", "s2": "male", "s3": "female", "s4": "female", "s5": "female",
                "s6": "female", "s7": "female", "s8": "male", "s9": "male", "s10": "male"}
N_SMPLX_VERTS = 10475
# fullpose (T, 165) slices, SMPL-X joint order
FULLPOSE_SLICES = {"global_orient": (0, 3), "body_pose": (3, 66), "jaw_pose": (66, 69),
                   "leye_pose": (69, 72), "reye_pose": (72, 75), "left_hand_pose": (75, 120),
                   "right_hand_pose": (120, 165)}
TOP_KEYS = ("gender", "sbj_id", "obj_name", "motion_intent", "framerate", "n_frames", "body",
            "object", "table", "contact")
BODY_PARAM_KEYS = ("transl", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose")
SUBJECT_MESH_DIR = "tools/subject_meshes"
OBJECT_MESH_DIR = "tools/object_meshes/contact_meshes"


@dataclass
class GrabSequence:
    """One GRAB sequence with everything the pipeline uses (T frames, N object vertices)."""
    subject: str                      # 'sN'
    gender: str                       # 'male' | 'female' (GRAB's label)
    object_name: str
    intent: str                       # GRAB motion intent: lift, pass, offhand, use, inspect, ...
    framerate: float                  # Hz (120 in GRAB)
    transl: np.ndarray                # (T, 3) root translation
    global_orient: np.ndarray         # (T, 3) axis-angle, includes GRAB's y-up -> z-up rotation
    body_pose: np.ndarray             # (T, 63) joints 1-21
    jaw_pose: np.ndarray              # (T, 3)
    leye_pose: np.ndarray             # (T, 3)
    reye_pose: np.ndarray             # (T, 3)
    left_hand_pose: np.ndarray        # (T, 45) absolute axis-angle (hand mean included)
    right_hand_pose: np.ndarray       # (T, 45) absolute axis-angle (hand mean included)
    expression: np.ndarray            # (T, 10)
    vtemp: np.ndarray                 # (10475, 3) subject template (GRAB's body.vtemp)
    object_transl: np.ndarray         # (T, 3)
    object_global_orient: np.ndarray  # (T, 3) axis-angle of R, world = R v + t (the file stores R^T, see above)
    object_vertices: np.ndarray       # (N, 3) object mesh in its own frame
    object_faces: np.ndarray          # (F, 3)
    table_transl: np.ndarray          # (T, 3)
    table_global_orient: np.ndarray   # (T, 3)
    table_vertices: np.ndarray        # (M, 3)
    table_faces: np.ndarray           # (G, 3)
    contact_body: np.ndarray          # (T, 10475) int32, 0 = none, k = SMPL-X joint k-1
    contact_object: np.ndarray        # (T, N) int32, label of the body joint touching the vertex
    betas: Optional[np.ndarray] = None       # (10,) from sN_betas.npy when present
    name: str = ""                           # file stem, e.g. 'mug_lift' or 'mug_lift_1'
    path: Optional[Path] = None              # the .npz this was read from
    n_comps: int = 24                        # GRAB's PCA hand components
    left_hand_pca: Optional[np.ndarray] = None   # (T, n_comps) as stored, when read from disk
    right_hand_pca: Optional[np.ndarray] = None
    vtemp_faces: Optional[np.ndarray] = None     # (20908, 3) faces of the template .ply
    extras: dict = field(default_factory=dict)   # 'lhand'/'rhand': GRAB's MANO dicts (unused downstream)

    @property
    def n_frames(self) -> int:
        return int(self.transl.shape[0])

    @property
    def fullpose(self) -> np.ndarray:
        """(T, 165): global_orient, body, jaw, leye, reye, left hand, right hand (absolute)."""
        return np.concatenate([self.global_orient, self.body_pose, self.jaw_pose, self.leye_pose,
                               self.reye_pose, self.left_hand_pose, self.right_hand_pose], axis=1)

    def smplx_params(self) -> dict:
        """Per-frame keyword arrays for an SMPL-X model made with ``use_pca=False,
        flat_hand_mean=True`` and ``v_template=vtemp`` (betas zero)."""
        return {"transl": self.transl, "global_orient": self.global_orient, "body_pose": self.body_pose,
                "jaw_pose": self.jaw_pose, "leye_pose": self.leye_pose, "reye_pose": self.reye_pose,
                "left_hand_pose": self.left_hand_pose, "right_hand_pose": self.right_hand_pose,
                "expression": self.expression}

    def object_vertices_world(self, frames=slice(None)) -> np.ndarray:
        """Object vertices in the world, ``R v + t`` per frame (= GRAB's ``v @ R_f + t``): (T', N, 3)."""
        return rigid_transform(self.object_vertices, self.object_global_orient[frames], self.object_transl[frames])

    def table_vertices_world(self, frames=slice(None)) -> np.ndarray:
        return rigid_transform(self.table_vertices, self.table_global_orient[frames], self.table_transl[frames])


def object_orient_from_file(aa_file: np.ndarray) -> np.ndarray:
    """GRAB file ``global_orient`` (row vectors: world = v @ R_f + t) -> axis-angle of the
    column-vector rotation R = R_f^T (world = R v + t). Axis-angle of R^T is minus that of R."""
    return (-np.asarray(aa_file)).astype(np.asarray(aa_file).dtype)


def object_orient_to_file(aa: np.ndarray) -> np.ndarray:
    """Inverse of ``object_orient_from_file`` (the writer)."""
    return object_orient_from_file(aa)


def rigid_transform(verts: np.ndarray, aa: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Apply per-frame axis-angle rotations ``aa`` (T, 3) and translations ``t`` (T, 3) to
    ``verts`` (N, 3): returns (T, N, 3) = v @ R_t^T + t_t."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_rotvec(np.asarray(aa, dtype=np.float64).reshape(-1, 3)).as_matrix()
    out = np.einsum("tij,nj->tni", R, np.asarray(verts, dtype=np.float64)) + np.asarray(t, np.float64)[:, None]
    return out.astype(np.float32)


# --------------------------------------------------------------------------- hand PCA
def resolve_model_file(model_path, gender: str = "neutral") -> Path:
    """``model_path`` is an SMPL-X .npz or a folder holding ``smplx/SMPLX_{GENDER}.npz`` (or
    ``SMPLX_{GENDER}.npz``); falls back to the neutral file when the gendered one is absent."""
    p = Path(model_path)
    if p.is_file():
        return p
    for g in dict.fromkeys([gender.upper(), "NEUTRAL"]):
        for cand in (p / "smplx" / f"SMPLX_{g}.npz", p / f"SMPLX_{g}.npz"):
            if cand.is_file():
                return cand
    raise FileNotFoundError(f"no SMPL-X model file under '{p}' (looked for smplx/SMPLX_{gender.upper()}.npz "
                            f"and SMPLX_NEUTRAL.npz); run the prepare_body_model stage or set data.smplx_model_dir")


def load_hand_pca(model_path) -> dict:
    """The model's hand PCA: ``components_l/r`` (45, 45) (rows = components), ``mean_l/r`` (45,)."""
    f = resolve_model_file(model_path)
    with np.load(f, allow_pickle=True) as m:
        try:
            return {"components_l": np.asarray(m["hands_componentsl"], np.float64),
                    "components_r": np.asarray(m["hands_componentsr"], np.float64),
                    "mean_l": np.asarray(m["hands_meanl"], np.float64).reshape(45),
                    "mean_r": np.asarray(m["hands_meanr"], np.float64).reshape(45)}
        except KeyError as e:
            raise ValueError(f"{f}: SMPL-X model file lacks {e}; it is not a valid SMPL-X .npz "
                             f"(re-download it or rerun prepare_body_model)") from None


def pca_to_axis_angle(pca: np.ndarray, components: np.ndarray, mean: np.ndarray) -> np.ndarray:
    """smplx's PCA hand: ``pose = pca @ components[:n] + mean`` (n = pca.shape[1])."""
    n = pca.shape[1]
    return (np.asarray(pca, np.float64) @ components[:n] + mean).astype(np.float32)


def axis_angle_to_pca(pose: np.ndarray, components: np.ndarray, mean: np.ndarray, n: int) -> np.ndarray:
    """Least-squares inverse of ``pca_to_axis_angle`` (exact for n = 45, a projection for n < 45)."""
    A = components[:n]                                     # (n, 45)
    coef, *_ = np.linalg.lstsq(A.T, (np.asarray(pose, np.float64) - mean).T, rcond=None)
    return coef.T.astype(np.float32)


# --------------------------------------------------------------------------- reading
def _fix(f) -> str:
    return (f"the file '{f}' is not a complete GRAB sequence; re-extract it from GRAB's zip, or "
            f"regenerate the synthetic dataset (stage prepare_dataset)")


def _get(d: dict, key: str, f, where: str):
    if not isinstance(d, dict) or key not in d:
        raise ValueError(f"{f}: missing key '{where}{key}'; {_fix(f)}")
    return d[key]


def _arr(d, key, f, where, shape_tail, T, dtype=np.float32):
    a = np.asarray(_get(d, key, f, where), dtype=dtype)
    if a.ndim != 1 + len(shape_tail) or (T is not None and a.shape[0] != T) or \
            tuple(a.shape[1:]) != tuple(shape_tail):
        want = (T if T is not None else "T",) + tuple(shape_tail)
        raise ValueError(f"{f}: '{where}{key}' has shape {a.shape}, expected {want}; {_fix(f)}")
    return a


def _load_mesh(grab_root: Path, rel, f, what: str):
    import trimesh

    p = grab_root / str(rel)
    if not p.is_file():
        raise FileNotFoundError(f"{f}: {what} mesh '{p}' (from key value '{rel}') does not exist; grab_root "
                                f"must hold GRAB's tools/ folder next to grab/ (set data.grab_root to "
                                f"the folder that holds both)")
    try:
        m = trimesh.load(p, process=False, force="mesh")
    except Exception as e:  # trimesh raises many types on a broken file
        raise ValueError(f"{p}: cannot read the {what} mesh ({e}); re-extract GRAB's tools/ folder") from None
    return np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int64)


def read_npz_dict(npz_path) -> dict:
    """Load a GRAB-style .npz into a plain dict (0-d object arrays unwrapped), with clear errors."""
    f = Path(npz_path)
    if not f.is_file():
        raise FileNotFoundError(f"GRAB sequence '{f}' does not exist; check data.grab_root (it must hold "
                                f"grab/sN/*.npz) or rerun prepare_dataset")
    try:
        with np.load(f, allow_pickle=True) as z:
            return {k: (z[k].item() if z[k].shape == () else z[k]) for k in z.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, pickle.UnpicklingError) as e:
        raise ValueError(f"{f}: corrupt or truncated .npz ({type(e).__name__}: {e}); {_fix(f)}") from None


def read_sequence(npz_path, grab_root, model_path=None) -> GrabSequence:
    """Read one GRAB sequence and the meshes it names (paths relative to ``grab_root``).

    ``model_path`` (SMPL-X file or folder) is needed only when the file has no ``fullpose`` and
    the PCA hand coefficients must be converted to axis-angle.
    """
    f = Path(npz_path)
    grab_root = Path(grab_root)
    d = read_npz_dict(f)
    for k in TOP_KEYS:
        _get(d, k, f, "")
    T = int(d["n_frames"])
    if T <= 0:
        raise ValueError(f"{f}: n_frames = {T}; a sequence needs at least one frame (delete the file "
                         f"or regenerate the dataset)")
    body = d["body"]
    bp = _get(body, "params", f, "body.")
    p = {k: _arr(bp, k, f, "body.params.", (3,) if k != "body_pose" else (63,), T) for k in BODY_PARAM_KEYS}
    expression = (_arr(bp, "expression", f, "body.params.", (np.asarray(bp["expression"]).shape[-1],), T)
                  if "expression" in bp else np.zeros((T, 10), np.float32))
    n_comps = int(d.get("n_comps", 24))
    pca_l = _arr(bp, "left_hand_pose", f, "body.params.", (n_comps,), T)
    pca_r = _arr(bp, "right_hand_pose", f, "body.params.", (n_comps,), T)
    if "fullpose" in bp:
        fp = _arr(bp, "fullpose", f, "body.params.", (165,), T)
        lh, rh = fp[:, 75:120].copy(), fp[:, 120:165].copy()
    elif n_comps == 45 and model_path is None:
        raise ValueError(f"{f}: no body.params.fullpose; pass model_path to convert the PCA hand poses")
    else:
        if model_path is None:
            raise ValueError(f"{f}: no body.params.fullpose, so the {n_comps}-D PCA hand poses need the "
                             f"SMPL-X model's hand components: pass model_path (data.smplx_model_dir)")
        pca = load_hand_pca(model_path)
        lh = pca_to_axis_angle(pca_l, pca["components_l"], pca["mean_l"])
        rh = pca_to_axis_angle(pca_r, pca["components_r"], pca["mean_r"])

    vt_v, vt_f = _load_mesh(grab_root, _get(body, "vtemp", f, "body."), f, "subject template")
    if vt_v.shape != (N_SMPLX_VERTS, 3):
        raise ValueError(f"{f}: subject template has {vt_v.shape[0]} vertices, SMPL-X needs {N_SMPLX_VERTS}")
    obj = d["object"]
    op = _get(obj, "params", f, "object.")
    ov, of = _load_mesh(grab_root, _get(obj, "object_mesh", f, "object."), f, "object")
    tab = d["table"]
    tp = _get(tab, "params", f, "table.")
    tv, tf = _load_mesh(grab_root, _get(tab, "table_mesh", f, "table."), f, "table")
    con = d["contact"]
    cb = _arr(con, "body", f, "contact.", (N_SMPLX_VERTS,), T, np.int32)
    co = _arr(con, "object", f, "contact.", (ov.shape[0],), T, np.int32)

    sbj = str(d["sbj_id"])
    gender = str(d["gender"])
    betas_file = grab_root / SUBJECT_MESH_DIR / gender / f"{sbj}_betas.npy"
    betas = np.load(betas_file).astype(np.float32).reshape(-1) if betas_file.is_file() else None
    return GrabSequence(
        subject=sbj, gender=gender, object_name=str(d["obj_name"]), intent=str(d["motion_intent"]),
        framerate=float(d["framerate"]), transl=p["transl"], global_orient=p["global_orient"],
        body_pose=p["body_pose"], jaw_pose=p["jaw_pose"], leye_pose=p["leye_pose"], reye_pose=p["reye_pose"],
        left_hand_pose=lh, right_hand_pose=rh, expression=expression, vtemp=vt_v,
        object_transl=_arr(op, "transl", f, "object.params.", (3,), T),
        object_global_orient=object_orient_from_file(_arr(op, "global_orient", f, "object.params.", (3,), T)),
        object_vertices=ov, object_faces=of,
        table_transl=_arr(tp, "transl", f, "table.params.", (3,), T),
        table_global_orient=object_orient_from_file(_arr(tp, "global_orient", f, "table.params.", (3,), T)),
        table_vertices=tv, table_faces=tf, contact_body=cb, contact_object=co, betas=betas,
        name=f.stem, path=f, n_comps=n_comps, left_hand_pca=pca_l, right_hand_pca=pca_r, vtemp_faces=vt_f,
        extras={k: d[k] for k in ("lhand", "rhand") if k in d})


def validate_sequence(seq: GrabSequence, require_contact: bool = True) -> None:
    """Checks beyond shapes: finite values, and (by default) at least one hand-object contact."""
    where = seq.path or f"{seq.subject}/{seq.name}"
    for fl in fields(seq):
        v = getattr(seq, fl.name)
        if isinstance(v, np.ndarray) and v.dtype.kind == "f" and not np.isfinite(v).all():
            raise ValueError(f"{where}: '{fl.name}' holds NaN/inf; the sequence is unusable (remove it)")
    if require_contact and not (seq.contact_object > 0).any():
        raise ValueError(f"{where}: no hand-object contact in any frame (contact.object is all zero); "
                         f"the preprocessing needs a grasp: remove the sequence or regenerate it")


def list_sequences(grab_root) -> list[Path]:
    """All ``grab_root/grab/sN/*.npz``, sorted by subject number then name."""
    root = Path(grab_root)
    if not (root / "grab").is_dir():
        raise FileNotFoundError(f"'{root / 'grab'}' does not exist; data.grab_root must be the folder that "
                                f"holds GRAB's grab/ (sequences) and tools/ (meshes)")

    def key(p: Path):
        m = re.fullmatch(r"s(\d+)", p.parent.name)
        return (int(m.group(1)) if m else 1 << 30, p.parent.name, p.name)

    return sorted((p for p in (root / "grab").glob("s*/*.npz")), key=key)


# --------------------------------------------------------------------------- writing
def _obj(v) -> np.ndarray:
    a = np.empty((), dtype=object)
    a[()] = v
    return a


def _write_ply(path: Path, verts, faces) -> None:
    import trimesh

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.ply")     # atomic: parallel writers share meshes
    trimesh.Trimesh(np.asarray(verts, np.float64), np.asarray(faces, np.int64), process=False).export(tmp)
    os.replace(tmp, path)


def write_sequence(seq: GrabSequence, grab_root, model_path=None, hand_faces=None) -> Path:
    """Write ``seq`` in GRAB's layout under ``grab_root``; returns the .npz path.

    The PCA hand coefficients (``n_comps``) are ``seq.left/right_hand_pca`` when set, else the
    least-squares projection of the 45-D poses onto the model's components (``model_path``
    needed); ``fullpose`` is written exactly, so ``read_sequence`` round-trips the 45-D poses.
    ``lhand``/``rhand`` hold MANO-style params: ``global_orient``/``transl`` from
    ``seq.extras['lhand'|'rhand']['params']`` when given (the generator puts the SMPL-X wrist's
    world rotation and position there), else zeros; the subject's hand templates are written only when ``hand_faces`` gives the
    (vertex ids, faces) of each hand region: ``{'l': (ids, faces), 'r': (ids, faces)}``.
    """
    root = Path(grab_root)
    T = seq.n_frames
    if T <= 0:
        raise ValueError(f"sequence {seq.subject}/{seq.name}: zero frames, nothing to write")
    if seq.left_hand_pca is not None and seq.right_hand_pca is not None:
        pca_l, pca_r = seq.left_hand_pca, seq.right_hand_pca
    else:
        if model_path is None:
            raise ValueError("write_sequence needs model_path (the SMPL-X file) to store GRAB's PCA hand poses")
        pca = load_hand_pca(model_path)
        pca_l = axis_angle_to_pca(seq.left_hand_pose, pca["components_l"], pca["mean_l"], seq.n_comps)
        pca_r = axis_angle_to_pca(seq.right_hand_pose, pca["components_r"], pca["mean_r"], seq.n_comps)
    sdir = f"{SUBJECT_MESH_DIR}/{seq.gender}"
    vtemp_rel = f"{sdir}/{seq.subject}.ply"
    obj_rel = f"{OBJECT_MESH_DIR}/{seq.object_name}.ply"
    table_rel = f"{OBJECT_MESH_DIR}/table.ply"
    if seq.vtemp_faces is None:
        raise ValueError(f"sequence {seq.subject}/{seq.name}: vtemp_faces is None; set it to the SMPL-X faces "
                         f"(model file key 'f') so the template .ply is a mesh")
    _write_ply(root / vtemp_rel, seq.vtemp, seq.vtemp_faces)
    if seq.betas is not None:
        tmp = root / sdir / f".{seq.subject}_betas.{os.getpid()}.tmp.npy"
        np.save(tmp, np.asarray(seq.betas, np.float32).reshape(1, -1))
        os.replace(tmp, root / sdir / f"{seq.subject}_betas.npy")
    _write_ply(root / obj_rel, seq.object_vertices, seq.object_faces)
    _write_ply(root / table_rel, seq.table_vertices, seq.table_faces)
    hands = {}
    for side, pc, pose in (("l", pca_l, seq.left_hand_pose), ("r", pca_r, seq.right_hand_pose)):
        given = (seq.extras.get(f"{side}hand") or {}).get("params", {})
        h = {"params": {"global_orient": np.asarray(given.get("global_orient", np.zeros((T, 3))), np.float32),
                        "hand_pose": np.asarray(pc, np.float32),
                        "transl": np.asarray(given.get("transl", np.zeros((T, 3))), np.float32),
                        "fullpose": np.asarray(pose, np.float32)}}
        if hand_faces is not None and side in hand_faces:
            ids, hf = hand_faces[side]
            rel = f"{sdir}/{seq.subject}_{side}hand.ply"
            _write_ply(root / rel, seq.vtemp[ids], hf)
            h["vtemp"] = rel
        hands[f"{side}hand"] = h
    f32 = lambda a: np.asarray(a, np.float32)  # noqa: E731
    body = {"params": {"transl": f32(seq.transl), "global_orient": f32(seq.global_orient),
                       "body_pose": f32(seq.body_pose), "jaw_pose": f32(seq.jaw_pose),
                       "leye_pose": f32(seq.leye_pose), "reye_pose": f32(seq.reye_pose),
                       "left_hand_pose": f32(pca_l), "right_hand_pose": f32(pca_r),
                       "expression": f32(seq.expression), "fullpose": f32(seq.fullpose)},
            "vtemp": vtemp_rel}
    out = root / "grab" / seq.subject / f"{seq.name or f'{seq.object_name}_{seq.intent}'}.npz"
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        out, gender=_obj(seq.gender), sbj_id=_obj(seq.subject), obj_name=_obj(seq.object_name),
        motion_intent=_obj(seq.intent), framerate=_obj(float(seq.framerate)), n_frames=_obj(int(T)),
        n_comps=_obj(int(seq.n_comps)), body=_obj(body), lhand=_obj(hands["lhand"]), rhand=_obj(hands["rhand"]),
        object=_obj({"params": {"transl": f32(seq.object_transl),
                                                 "global_orient": f32(object_orient_to_file(seq.object_global_orient))},
                                      "object_mesh": obj_rel}),
        table=_obj({"params": {"transl": f32(seq.table_transl),
                               "global_orient": f32(object_orient_to_file(seq.table_global_orient))},
                    "table_mesh": table_rel}),
        contact=_obj({"body": np.asarray(seq.contact_body, np.int32),
                      "object": np.asarray(seq.contact_object, np.int32)}))
    return out
