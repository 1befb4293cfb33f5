"""Headless shaded renders of SMPL-X body, object and table (pyvista/VTK, EGL offscreen, CPU).

A ``MeshClip`` is one motion at the policy rate: SMPL-X vertices per frame, the body vertices in
contact with the object per frame (highlighted red), the object mesh (its own frame) with a pose
per frame, and the table box. ``render_frames`` draws one or more clips as rows of a frame, each
row two views: a fixed camera that frames the right hand and the object over the whole clip, and
a close-up that follows the right hand (both from the body's right-front side, above). Frames are
RGB arrays; ``write_mp4`` (ffmpeg from ``imageio-ffmpeg``, H.264, one frame per policy step),
``write_gif`` (Pillow, downscaled, every ``stride``-th frame) and ``write_png`` store them.

The renderer was chosen by measurement (docs/decisions.md "Rendered videos"): VTK's EGL window
uses Mesa's llvmpipe on a machine without display or GPU; no X server is needed.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

# VTK's default window on Linux is X; ask for EGL (Mesa llvmpipe without a display) up front.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

SKIN, CONTACT, OBJECT, TABLE, FLOOR, BACKGROUND = "#d8b59a", "#e3241b", "#3f8f5a", "#8c6d46", "#d9d9d9", "#f4f4f4"
FOV_DEG = 30.0
MULTI_SAMPLES = 1                # no MSAA: pyvista's default 8x doubles the cost on llvmpipe (FXAA: more still)
OBJECT_OPACITY = 0.6             # contacts behind the object show through
# contact vertices lie on the palm side of the fingers, facing the object, so the fingers and the object
# hide them from any camera outside the grasp: the skin within CONTACT_HALO_M of a contact vertex is drawn
# red too (the label says so), so that a grasp with 134 contact vertices shows red
CONTACT_HALO_M = 0.015


@dataclass
class MeshClip:
    label: str                    # row title (what is drawn: rollout or ground truth, clip, profile, data)
    vertices: np.ndarray          # (T, V, 3) SMPL-X vertices, world, metres
    faces: np.ndarray             # (F, 3)
    contact: np.ndarray           # (T, V) bool: body vertex in contact with the object
    hand_ids: np.ndarray          # (H,) right-hand vertex ids (camera framing)
    object_vertices: np.ndarray   # (N, 3) object frame
    object_faces: np.ndarray      # (M, 3)
    object_pos: np.ndarray        # (T, 3)
    object_quat: np.ndarray       # (T, 4) x y z w
    table_pos: Optional[np.ndarray] = None     # (3,) table top centre
    table_quat: Optional[np.ndarray] = None    # (4,) x y z w
    table_extents: Optional[np.ndarray] = None  # (3,) box size
    fps: float = 30.0

    @property
    def n_frames(self) -> int:
        return int(self.vertices.shape[0])


def vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (smooth shading of a deforming mesh)."""
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    idx = np.asarray(f).ravel()
    n = np.stack([np.bincount(idx, np.repeat(fn[:, a], 3), minlength=len(v)) for a in range(3)], axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def _pose_matrix(pos, quat) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(np.asarray(quat, float)).as_matrix()
    m[:3, 3] = np.asarray(pos, float)
    return m


def _poly(pv, v: np.ndarray, f: np.ndarray):
    faces = np.hstack([np.full((len(f), 1), 3, np.int64), np.asarray(f, np.int64)]).ravel()
    return pv.PolyData(np.asarray(v, np.float32).copy(), faces)


def _camera_dirs(clip: MeshClip) -> np.ndarray:
    """Unit view direction (focal point -> camera): the body's right-front side, from above.
    Forward = horizontal direction from the body's centre to the object at frame 0."""
    centre = clip.vertices[0].mean(0)
    fwd = clip.object_pos[0] - centre
    fwd[2] = 0.0
    if np.linalg.norm(fwd) < 1e-6:
        fwd = np.array([1.0, 0.0, 0.0])
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    d = 0.85 * right + 0.45 * fwd + 0.55 * np.array([0.0, 0.0, 1.0])
    return d / np.linalg.norm(d)


def _object_world(clip: MeshClip, stride: int = 1) -> np.ndarray:
    R = Rotation.from_quat(clip.object_quat[::stride].astype(float))
    return np.concatenate([r.apply(clip.object_vertices) + p for r, p in zip(R, clip.object_pos[::stride])])


def overview_camera(clip: MeshClip, margin: float = 1.25, min_radius: float = 0.3) -> tuple:
    """(position, focal point, up) of the fixed camera that frames hand and object over the clip."""
    stride = max(1, clip.n_frames // 20)
    pts = np.concatenate([clip.vertices[::stride][:, clip.hand_ids].reshape(-1, 3), _object_world(clip, stride)])
    lo, hi = pts.min(0), pts.max(0)
    c = 0.5 * (lo + hi)
    r = max(min_radius, 0.5 * float(np.linalg.norm(hi - lo)))
    dist = margin * r / np.tan(np.radians(FOV_DEG / 2))
    return c + dist * _camera_dirs(clip), c, (0.0, 0.0, 1.0)


def hand_track(clip: MeshClip, sigma_frames: float = 3.0) -> np.ndarray:
    """(T, 3) focal points of the close-up: the hand's centroid, Gaussian-smoothed over time."""
    from scipy.ndimage import gaussian_filter1d

    c = clip.vertices[:, clip.hand_ids].mean(1)
    return gaussian_filter1d(c, sigma_frames, axis=0, mode="nearest") if len(c) > 1 else c


def contact_shading(v: np.ndarray, contact: np.ndarray, halo_m: float = CONTACT_HALO_M) -> np.ndarray:
    """(V,) float32: 1 where a vertex is in contact or within ``halo_m`` of one (drawn red), else 0."""
    contact = np.asarray(contact, bool)
    out = contact.astype(np.float32)
    if contact.any() and halo_m > 0:
        from scipy.spatial import cKDTree

        d, _ = cKDTree(np.asarray(v, float)[contact]).query(np.asarray(v, float), distance_upper_bound=halo_m)
        out[np.isfinite(d)] = 1.0
    return out


class _Row:
    """The actors of one clip in its two views."""

    def __init__(self, pv, pl, row: int, clip: MeshClip, closeup_m: float):
        self.clip = clip
        self.body = _poly(pv, clip.vertices[0], clip.faces)
        self.body.point_data["contact"] = clip.contact[0].astype(np.float32)
        self.body.point_data["Normals"] = vertex_normals(clip.vertices[0].astype(float), clip.faces).astype(np.float32)
        self.body.point_data.active_normals_name = "Normals"
        obj = _poly(pv, clip.object_vertices, clip.object_faces)
        self.objects, self.texts = [], []
        self.view_dir = _camera_dirs(clip)
        self.track = hand_track(clip)
        self.closeup_m = closeup_m
        self.fixed = overview_camera(clip)
        table = None
        if clip.table_pos is not None:
            e = np.asarray(clip.table_extents, float)
            table = pv.Cube(center=(0.0, 0.0, -0.5 * e[2]), x_length=e[0], y_length=e[1], z_length=e[2])
            table.transform(_pose_matrix(clip.table_pos, clip.table_quat), inplace=True)
        c = self.fixed[1]
        floor = pv.Plane(center=(c[0], c[1], 0.0), direction=(0, 0, 1), i_size=6.0, j_size=6.0)
        for col in range(2):
            pl.subplot(row, col)
            pl.set_background(BACKGROUND)
            pl.add_mesh(self.body, scalars="contact", cmap=[SKIN, CONTACT], clim=(0.0, 1.0), show_scalar_bar=False,
                        smooth_shading=False, specular=0.2, diffuse=0.9, ambient=0.15)
            self.objects.append(pl.add_mesh(obj, color=OBJECT, specular=0.3, opacity=OBJECT_OPACITY, smooth_shading=False))  # contacts show through
            if table is not None:
                pl.add_mesh(table, color=TABLE)
            pl.add_mesh(floor, color=FLOOR, ambient=0.3)
            # a plain text actor at a fixed place in the view (corner annotations went missing in subplots)
            self.texts.append(pl.add_text(" ", position=(0.01, 0.83 if col == 0 else 0.93), viewport=True, font_size=5,
                                          color="black"))
            pl.camera.view_angle = FOV_DEG
        self.row = row

    def update(self, pl, i: int) -> None:
        c = self.clip
        i = min(i, c.n_frames - 1)
        v = c.vertices[i].astype(np.float32)
        self.body.points[:] = v
        self.body.point_data["contact"][:] = contact_shading(v, c.contact[i])
        self.body.point_data["Normals"][:] = vertex_normals(v.astype(float), c.faces)
        pd = self.body.GetPointData()          # in-place edits: tell VTK the arrays changed
        for name in ("contact", "Normals"):
            pd.GetArray(name).Modified()
        self.body.GetPoints().Modified()
        self.body.Modified()
        m = _pose_matrix(c.object_pos[i], c.object_quat[i])
        for a in self.objects:
            a.user_matrix = m
        t = f"{i / c.fps:5.2f} s"
        n_contact = int(c.contact[i].sum())
        self.texts[0].SetInput(f"{c.label}\n{t}, frame {i}; contact (red, +{100 * CONTACT_HALO_M:.1f} cm): "
                               f"{n_contact} vertices")
        self.texts[1].SetInput("right hand, close-up")
        pl.subplot(self.row, 0)
        pl.camera_position = [tuple(self.fixed[0]), tuple(self.fixed[1]), self.fixed[2]]
        pl.subplot(self.row, 1)
        f = self.track[i]
        pl.camera_position = [tuple(f + self.closeup_m * self.view_dir), tuple(f), (0.0, 0.0, 1.0)]


APT_FIX = ("apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 (Debian/Ubuntu: Mesa's EGL and "
           "its CPU renderer llvmpipe; .ci/run installs them when missing)")


def check_offscreen() -> None:
    """Fail early, naming the fix, where VTK's EGL window cannot work (no libEGL / Mesa driver)."""
    import ctypes
    import glob

    try:
        ctypes.CDLL("libEGL.so.1")
    except OSError as e:
        raise RuntimeError(f"headless rendering needs libEGL.so.1 ({e}); {APT_FIX}") from e
    vendors = glob.glob("/usr/share/glvnd/egl_vendor.d/*mesa*.json") + glob.glob("/etc/glvnd/egl_vendor.d/*.json")
    if not vendors and not os.environ.get("__EGL_VENDOR_LIBRARY_FILENAMES"):
        raise RuntimeError(f"no EGL vendor library (Mesa) registered under /usr/share/glvnd/egl_vendor.d; {APT_FIX}")


def render_frames(clips: list, size: tuple = (384, 288), closeup_m: float = 0.45):
    """Yield RGB frames (H*rows, 2W, 3) uint8: one row per clip (overview | hand close-up); the
    longest clip sets the length, shorter ones hold their last frame."""
    check_offscreen()
    import pyvista as pv

    if not clips:
        raise ValueError("render_frames: no clips")
    w, h = int(size[0]), int(size[1])
    pl = pv.Plotter(off_screen=True, shape=(len(clips), 2), window_size=(2 * w, h * len(clips)), border=False,
                    lighting="light_kit")
    pl.render_window.SetMultiSamples(MULTI_SAMPLES)
    try:
        rows = [_Row(pv, pl, r, c, closeup_m) for r, c in enumerate(clips)]
        T = max(c.n_frames for c in clips)
        for r in rows:
            r.update(pl, 0)
        pl.show(auto_close=False)        # pyvista renders nothing before the first show()
        for i in range(T):
            for r in rows:
                r.update(pl, i)
            pl.render()          # screenshot() alone returns the last rendered image
            yield np.asarray(pl.screenshot(return_img=True))[..., :3].copy()
    finally:
        pl.close()


def write_mp4(frames, path: Path, fps: float, crf: int = 28) -> int:
    """H.264 MP4 (yuv420p, plays in browsers); returns the number of frames written."""
    import imageio_ffmpeg

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n, writer = 0, None
    for fr in frames:
        if writer is None:
            hgt, wid = fr.shape[:2]
            writer = imageio_ffmpeg.write_frames(str(path), (wid, hgt), fps=float(fps), codec="libx264",
                                                 pix_fmt_out="yuv420p", quality=None, bitrate=None,
                                                 output_params=["-crf", str(int(crf)), "-preset", "medium",
                                                                "-movflags", "+faststart"],
                                                 macro_block_size=8, ffmpeg_log_level="error")
            writer.send(None)
        writer.send(np.ascontiguousarray(fr))
        n += 1
    if writer is None:
        raise ValueError(f"{path}: no frames to write")
    writer.close()
    return n


def count_mp4_frames(path: Path) -> int:
    """Frames in a video file, decoded by ffmpeg (for tests and checks)."""
    import imageio_ffmpeg

    return int(imageio_ffmpeg.count_frames_and_secs(str(path))[0])


def side_by_side(frame: np.ndarray, rows: int, view: tuple) -> np.ndarray:
    """The first view (the fixed hand-and-object camera) of each of ``rows`` rows, left to right: the
    policy rollout beside its ground truth. ``view`` = (height, width) of one view."""
    h, w = int(view[0]), int(view[1])
    return np.concatenate([frame[r * h:(r + 1) * h, :w] for r in range(rows)], axis=1)


def write_gif(frames: list, path: Path, fps: float, stride: int, scale: float, region: Optional[tuple] = None,
              colors: int = 48, rows_side_by_side: int = 0) -> Path:
    """An animated GIF: every ``stride``-th frame, cropped to ``region`` = (height, width) from the
    top left (e.g. the first row's fixed view) or, with ``rows_side_by_side`` = n, the fixed views of
    the n rows beside each other (``side_by_side``; ``region`` = one view), scaled by ``scale``, in
    real time; one palette for all frames (median cut over a few frames, no dithering: smaller files)."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sel = frames[::max(1, int(stride))]
    if not sel:
        raise ValueError(f"{path}: no frames")
    small = []
    for fr in sel:
        if rows_side_by_side and region is not None:
            fr = side_by_side(fr, rows_side_by_side, region)
        elif region is not None:
            fr = fr[:region[0], :region[1]]
        im = Image.fromarray(np.ascontiguousarray(fr))
        if scale != 1.0:
            im = im.resize((max(1, int(im.width * scale)), max(1, int(im.height * scale))), Image.LANCZOS)
        small.append(im)
    step = max(1, len(small) // 6)
    mosaic = Image.fromarray(np.concatenate([np.asarray(im) for im in small[::step]], axis=0))
    pal = mosaic.quantize(colors=int(colors), method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    ims = [im.quantize(palette=pal, dither=Image.Dither.NONE) for im in small]
    ims[0].save(path, save_all=True, append_images=ims[1:], duration=int(round(1000 * stride / fps)), loop=0)
    return path


def write_png(frame: np.ndarray, path: Path) -> Path:
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(frame).save(path, optimize=True)
    return path


def still_frame(*clips: MeshClip) -> int:
    """The frame shown as the still of a video of these rows: the one with the most contact
    vertices over all rows (the grasp), else the middle of the first row."""
    T = max(c.n_frames for c in clips)
    n = np.zeros(T)
    for c in clips:
        k = c.contact.sum(1)
        n[:len(k)] += k
        n[len(k):] += k[-1]          # a shorter row holds its last frame
    return int(np.argmax(n)) if n.max() > 0 else clips[0].n_frames // 2
