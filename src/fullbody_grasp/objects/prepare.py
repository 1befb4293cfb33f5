"""Object meshes for simulation (paper supp. "Simulation environment").

GRAB's meshes are dense; the paper decimates them "to reduce the computational complexity of
collision detection", takes the mass from "the mesh volume and a constant density", and
collides the object "using its mesh". Here:

1. ``decimate``: quadric edge-collapse (fast-simplification) to ``cfg.objects.target_faces``,
   then merge duplicate vertices; the face count and watertightness are checked and recorded.
2. ``mass_properties``: volume, centre of mass and inertia (about the COM, in the mesh frame) of
   the decimated mesh at ``cfg.sim.object_density``; when the mesh is not watertight the volume
   of its convex hull is used instead (and said so), since a signed volume of an open mesh is
   meaningless.
3. ``convex_decompose``: CoACD on the decimated mesh (MuJoCo collides convex shapes only); each
   hull is re-hulled and capped at ``max_hull_vertices``. Results are cached per object under
   a key of the mesh bytes and the CoACD settings, since CoACD costs 0.2 s to minutes.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from ..log import get_logger

log = get_logger("objects")


def load_mesh(path: Path):
    import trimesh

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"object mesh {path} missing; run prepare_dataset first")
    m = trimesh.load(path, process=False, force="mesh")
    if len(m.faces) == 0:
        raise ValueError(f"{path}: mesh has no faces")
    return m


def decimate(mesh, target_faces: int):
    """Quadric decimation to about ``target_faces``; returns (mesh, report dict)."""
    import trimesh

    n0 = len(mesh.faces)
    if n0 > target_faces:
        import fast_simplification

        v, f = fast_simplification.simplify(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces),
                                            target_reduction=1.0 - target_faces / n0)
        out = trimesh.Trimesh(v, f, process=True)
    else:
        out = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    out.remove_unreferenced_vertices()
    rep = {"faces_in": int(n0), "faces_out": int(len(out.faces)), "watertight_in": bool(mesh.is_watertight),
           "watertight_out": bool(out.is_watertight)}
    if mesh.is_watertight and not out.is_watertight:
        log.warning("decimation opened a watertight mesh (%d -> %d faces)", n0, len(out.faces))
    return out, rep


def mass_properties(mesh, density: float) -> dict:
    """Volume, mass, COM and inertia (about the COM) of a mesh at constant density."""
    src = mesh if mesh.is_watertight and mesh.volume > 0 else mesh.convex_hull
    vol = float(src.volume)
    if not vol > 0:
        raise ValueError("object mesh has no positive volume (even its convex hull)")
    mp = src.mass_properties   # unit density
    inertia = np.asarray(mp["inertia"], np.float64) * density
    return {"volume_m3": vol, "mass": vol * density, "density": float(density),
            "com": [float(c) for c in mp["center_mass"]], "inertia": inertia.tolist(),
            "mass_from": "mesh" if src is mesh else "convex_hull"}


def _cache_key(mesh, settings: dict) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
    h.update(json.dumps(settings, sort_keys=True).encode())
    return h.hexdigest()[:20]


def coacd_settings(ocfg) -> dict:
    return {"threshold": ocfg.coacd_threshold, "max_convex_hull": ocfg.coacd_max_convex_hull,
            "preprocess_resolution": ocfg.coacd_preprocess_resolution, "resolution": ocfg.coacd_resolution,
            "mcts_iterations": ocfg.coacd_mcts_iterations, "seed": ocfg.seed}


def convex_decompose(mesh, ocfg, cache_dir: Path | None = None) -> list:
    """CoACD hulls of ``mesh`` as a list of trimesh convex meshes (cached in ``cache_dir``)."""
    import trimesh

    settings = coacd_settings(ocfg)
    key = _cache_key(mesh, {**settings, "max_hull_vertices": ocfg.max_hull_vertices})
    cfile = Path(cache_dir) / f"{key}.npz" if cache_dir else None
    if cfile is not None and cfile.exists():
        d = np.load(cfile)
        n = int(d["n"])
        return [trimesh.Trimesh(d[f"v{i}"], d[f"f{i}"], process=False) for i in range(n)]
    if mesh.is_convex:       # a convex mesh is its own decomposition
        return [mesh.convex_hull]
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64)),
                            **settings)
    hulls = []
    for v, f in parts:
        h = trimesh.Trimesh(v, f, process=True).convex_hull
        if len(h.vertices) > ocfg.max_hull_vertices:
            h = _cap_vertices(h, ocfg.max_hull_vertices)
        if h.volume > 0:
            hulls.append(h)
    if not hulls:   # degenerate decomposition: fall back to one hull
        hulls = [mesh.convex_hull]
    if cfile is not None:
        cfile.parent.mkdir(parents=True, exist_ok=True)
        arrs = {"n": np.array(len(hulls))}
        for i, h in enumerate(hulls):
            arrs[f"v{i}"], arrs[f"f{i}"] = np.asarray(h.vertices), np.asarray(h.faces)
        np.savez(cfile, **arrs)
    return hulls


def _cap_vertices(hull, k: int):
    """Keep ``k`` hull vertices by farthest-point sampling (deterministic), re-hull them."""
    import trimesh

    v = np.asarray(hull.vertices)
    sel = [int(np.argmax(np.linalg.norm(v - v.mean(0), axis=1)))]
    d = np.linalg.norm(v - v[sel[0]], axis=1)
    while len(sel) < k:
        i = int(np.argmax(d))
        sel.append(i)
        d = np.minimum(d, np.linalg.norm(v - v[i], axis=1))
    return trimesh.convex.convex_hull(v[sel])


def prepare_object(src: Path, out_dir: Path, cfg, cache_dir: Path | None = None) -> dict:
    """Decimate, weigh and decompose one object; writes ``out_dir/{visual.ply, hull_*.ply, info.json}``."""
    mesh = load_mesh(src)
    dec, rep = decimate(mesh, cfg.objects.target_faces)
    mp = mass_properties(dec, cfg.sim.object_density)
    hulls = convex_decompose(dec, cfg.objects, cache_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dec.export(out_dir / "visual.ply")
    names = []
    for i, h in enumerate(hulls):
        names.append(f"hull_{i:03d}.ply")
        h.export(out_dir / names[-1])
    ext = dec.bounds[1] - dec.bounds[0]
    info = {"name": Path(src).stem, "source_mesh": str(src), **mp, "extents": ext.tolist(),
            "bounds": dec.bounds.tolist(), "visual_mesh": "visual.ply", "collision_hulls": names,
            "n_hulls": len(names), "hull_volume_m3": float(sum(h.volume for h in hulls)),
            "decimation": rep, "coacd": coacd_settings(cfg.objects)}
    (out_dir / "info.json").write_text(json.dumps(info, indent=2) + "\n")
    log.info("%s: %d -> %d faces, %.3f kg, %d hulls", info["name"], rep["faces_in"], rep["faces_out"],
             mp["mass"], len(names))
    return info


def table_box(src: Path) -> dict:
    """The table as a box: the axis-aligned extents of the data's table mesh (paper: "a floating box")."""
    m = load_mesh(src)
    b = m.bounds
    c = (b[0] + b[1]) / 2
    return {"source_mesh": str(src), "extents": (b[1] - b[0]).tolist(), "center": c.tolist(),
            "top_center_local": [float(c[0]), float(c[1]), float(b[1][2])]}
