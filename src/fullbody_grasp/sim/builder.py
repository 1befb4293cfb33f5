"""Build one template world (humanoid + table + object) and replicate it over N worlds.

Template world layout (the same in every world, so per-world arrays reshape to ``(W, ...)``):

* the humanoid from an MJCF (``add_mjcf``): a free root (unactuated) and one 3-hinge D6 joint per
  body joint; every hinge gets a MuJoCo position actuator (``JointTargetMode.POSITION``) with the
  gains of the MJCF's own actuators when it has them, else ``cfg.humanoid.kp/kd_{body,hand}``.
  MuJoCo's position actuator is exactly the paper's PD law ``tau = kp (theta_hat - theta) - kd
  theta_dot``, integrated implicitly (stable with stiff gains at 120 Hz, NOTES.md);
* the table: a box on a body welded to the world (MuJoCo turns a fixed root into a *mocap* body,
  so its pose per world is ``model.joint_X_p[table_joint]``, set at reset; the paper's "floating
  box"); top face at ``cfg.sim.table_height`` by default;
* the object: a free body whose collision shapes are the convex hulls of ``prepare_objects``;
  mass and inertia come from ``info.json`` (volume x density of the decimated visual mesh), the
  hull shapes carry no density of their own.

Collision rules (paper supp. "Simulation environment"): humanoid-table pairs filtered (off);
the right-hand bodies share a negative collision group, so they skip each other (hand
self-collision off, HOI task) unless ``hand_self_collision`` (hand prior scene); parent-child
pairs are filtered by Newton; the rest of the body keeps MJCF self-collision settings.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files import read_json
from ..log import configure_warp, get_logger

log = get_logger("sim.builder")

# collision groups: positive groups collide with themselves and negatives; a negative group
# collides with everything except itself (Newton's test_group_pair)
_GROUP_DEFAULT = 1
_GROUP_HAND_NO_SELF = -2
_GROUP_BODY_NO_SELF = -3


def short_name(label: str) -> str:
    """Newton labels are MJCF paths ('model/worldbody/pelvis/right_wrist'); keep the last part."""
    return label.rsplit("/", 1)[-1]


@dataclass
class TemplateInfo:
    """Indices inside one world (local), filled while building the template."""
    mjcf: str = ""                                          # the MJCF the humanoid was built from (hand-only: the extract)
    humanoid_bodies: list = field(default_factory=list)     # local body indices
    body_names: list = field(default_factory=list)
    hand_bodies: list = field(default_factory=list)         # local indices (subset of humanoid_bodies)
    humanoid_joints: list = field(default_factory=list)     # local joint indices (root first)
    act_dof_names: list = field(default_factory=list)       # one per actuated DoF (hinge)
    act_is_hand: list = field(default_factory=list)
    floating: bool = True
    table_body: int = -1
    table_joint: int = -1
    object_body: int = -1
    object_joint: int = -1
    table_half_extents: tuple = (0.5, 0.5, 0.05)
    object_mass: float = 0.0
    object_masses: list = field(default_factory=list)       # per world (several objects: build_model)
    object_of_world: list = field(default_factory=list)     # per world: index into object_dirs
    object_dirs: list = field(default_factory=list)


def find_mjcf(humanoid_dir: Path, hand_only: bool = False) -> Path:
    """The humanoid MJCF inside ``humanoid_dir`` (or the file itself)."""
    humanoid_dir = Path(humanoid_dir)
    if humanoid_dir.is_file():
        return humanoid_dir
    if not humanoid_dir.exists():
        raise FileNotFoundError(f"humanoid folder {humanoid_dir} does not exist; run the build_humanoid stage "
                                "first (snakemake results/<profile>/humanoid/)")
    cands = sorted(p for p in humanoid_dir.glob("*.xml"))
    pref = [p for p in cands if p.stem in ("humanoid", "smplx_humanoid")]
    if pref:
        return pref[0]
    if len(cands) == 1:
        return cands[0]
    raise FileNotFoundError(f"{humanoid_dir}: expected one MJCF (*.xml, preferably humanoid.xml), found "
                            f"{[p.name for p in cands]}")


def _quat_mul(a, b):  # MuJoCo wxyz
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _quat_rot(q, v):
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def extract_hand_mjcf(mjcf: Path, hand_root: str, out: Path) -> Path:
    """Write an MJCF holding only the ``hand_root`` body subtree, attached to the world.

    The hand prior trains the detached hand "fixed in space" (paper Sec. 4.1): the wrist body
    keeps its 3 hinges but its parent becomes the world at the wrist's rest pose (ancestor
    ``pos``/``quat`` composed; MJCF bodies without ``euler``/``axisangle``, as ours are written).
    """
    tree = ET.parse(mjcf)
    root = tree.getroot()
    wb = root.find("worldbody")
    if wb is None:
        raise ValueError(f"{mjcf}: no <worldbody>")

    def search(elem, pos, quat):
        for b in elem.findall("body"):
            p = np.array([float(v) for v in b.get("pos", "0 0 0").split()])
            q = np.array([float(v) for v in b.get("quat", "1 0 0 0").split()])
            wpos = pos + _quat_rot(quat, p)
            wquat = _quat_mul(quat, q)
            if b.get("name") == hand_root:
                return b, wpos, wquat
            r = search(b, wpos, wquat)
            if r is not None:
                return r
        return None

    found = search(wb, np.zeros(3), np.array([1.0, 0, 0, 0]))
    if found is None:
        raise ValueError(f"{mjcf}: no body named '{hand_root}' (cfg.sim.hand_root_body)")
    body, wpos, wquat = found
    for child in list(wb):
        wb.remove(child)
    # a static anchor (the forearm, welded to the world) carries the wrist, so the wrist keeps
    # its 3 hinges: the hand prior actuates wrist + fingers (16 joints x 3 = the paper's 48 DoF)
    anchor = ET.SubElement(wb, "body", name=f"{hand_root}_anchor",
                           pos=" ".join(f"{v:.9g}" for v in wpos),
                           quat=" ".join(f"{v:.9g}" for v in wquat / np.linalg.norm(wquat)))
    body.set("pos", "0 0 0")
    body.attrib.pop("quat", None)
    anchor.append(body)
    names = {b.get("name") for b in body.iter("body")} | {j.get("name") for j in body.iter("joint")}
    for sec in ("actuator", "contact", "equality", "tendon", "sensor"):
        s = root.find(sec)
        if s is None:
            continue
        for c in list(s):
            refs = [c.get(k) for k in ("joint", "body1", "body2", "body", "joint1")]
            if any(r is not None and r not in names for r in refs):
                s.remove(c)
    # meshes referenced relative to the original file
    comp = root.find("compiler")
    mdir = (comp.get("meshdir") if comp is not None else None) or "."
    if comp is None:
        comp = ET.SubElement(root, "compiler")
    comp.set("meshdir", str((mjcf.parent / mdir).resolve()))
    out.parent.mkdir(parents=True, exist_ok=True)
    tree.write(out)
    return out


def _load_hulls(object_dir: Path):
    import trimesh

    info_p = object_dir / "info.json"
    if not info_p.exists():
        raise FileNotFoundError(f"{info_p} missing; run the prepare_objects stage first "
                                "(snakemake results/<profile>/objects/)")
    info = read_json(info_p)
    hulls = []
    for name in info["collision_hulls"]:
        m = trimesh.load(object_dir / name, process=False, force="mesh")
        hulls.append((np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int32).reshape(-1)))
    if not hulls:
        raise ValueError(f"{info_p}: no collision hulls listed")
    return info, hulls


def table_half_extents(cfg, object_dir: Path) -> tuple:
    """Table box half extents: ``objects/table.json`` (from the data's table mesh) or the config."""
    tj = Path(object_dir).parent / "table.json"
    if tj.exists():
        return tuple(float(v) / 2.0 for v in read_json(tj)["extents"])
    return tuple(float(v) / 2.0 for v in cfg.sim.table_size)


def solref_to_ke_kd(timeconst: float, dampratio: float) -> tuple[float, float]:
    """Newton's shape (ke, kd) that SolverMuJoCo turns into MuJoCo's solref (timeconst, dampratio)
    (``convert_solref``: timeconst = 2 / kd, dampratio = kd / 2 sqrt(1 / ke))."""
    if timeconst <= 0 or dampratio <= 0:   # (the direct form, both < 0, is handled by finger_contact_params)
        raise ValueError(f"sim.finger_solref = [{timeconst}, {dampratio}]: both must be > 0 (MuJoCo's "
                         "[timeconst, dampratio]; timeconst >= 2 physics steps)")
    kd = 2.0 / timeconst
    return (kd / (2.0 * dampratio)) ** 2, kd


def finger_contact_params(b, shapes: list, sc) -> None:
    """The hand's contact parameters (issue 24, docs/decisions.md "Finger contacts"): MuJoCo solref
    (``sim.finger_solref``, as Newton's shape ke/kd), solimp (``sim.finger_solimp``) and solmix
    (``sim.finger_solmix``: the weight of the finger's solref/solimp when mixed with the other
    geom's, MuJoCo's contact-parameter mixing) on every shape of the right hand."""
    import warp as wp

    ref = [float(v) for v in sc.finger_solref]
    raw = ref[0] < 0 and ref[1] < 0          # MuJoCo's direct form (-stiffness, -damping), passed as is
    ke, kd = (0.0, 0.0) if raw else solref_to_ke_kd(*ref)
    imp = [float(v) for v in sc.finger_solimp]
    if len(imp) != 5 or not (0 < imp[0] < 1 and 0 < imp[1] < 1 and imp[2] > 0):
        raise ValueError(f"sim.finger_solimp = {imp}: MuJoCo's [dmin, dmax, width, midpoint, power] with "
                         "0 < dmin, dmax < 1 and width > 0")

    def put(key, s, v):
        attr = b.custom_attributes.get(key)
        if attr is None:
            raise KeyError(f"{key}: SolverMuJoCo.register_custom_attributes(builder) must run first")
        if attr.values is None:
            attr.values = {}
        if isinstance(attr.values, list):
            attr.values.extend([attr.default] * max(0, s + 1 - len(attr.values)))
        attr.values[s] = v

    for s in shapes:
        if raw:
            from newton._src.solvers.mujoco.constants import SOLREF_MODE_RAW

            put("mujoco:solref", s, wp.vec2(*ref))
            put("mujoco:solref_mode", s, int(SOLREF_MODE_RAW))
        else:
            b.shape_material_ke[s], b.shape_material_kd[s] = ke, kd
        put("mujoco:geom_solimp", s, wp.types.vector(5, wp.float32)(*imp))
        put("mujoco:geom_solmix", s, float(sc.finger_solmix))


def build_template(cfg, humanoid_dir, object_dir, hand_only: bool = False, work_dir: Path | None = None):
    """Return ``(builder, TemplateInfo)`` of one world."""
    import newton
    import warp as wp

    configure_warp()

    b = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(b)
    info = TemplateInfo()
    mjcf = find_mjcf(Path(humanoid_dir))
    if hand_only:
        work_dir = Path(work_dir or Path(object_dir).parent / ".sim_cache")
        mjcf = extract_hand_mjcf(mjcf, cfg.sim.hand_root_body, work_dir / f"hand_only_{mjcf.stem}.xml")
    info.floating = not hand_only
    info.mjcf = str(mjcf)

    b0, j0, s0, d0 = b.body_count, b.joint_count, b.shape_count, b.joint_dof_count
    maxhv = int(cfg.sim.max_hull_vertices)
    if maxhv < 4:
        raise ValueError(f"sim.max_hull_vertices={maxhv}: a convex hull needs at least 4 vertices (configs/base.yaml, sim:)")
    b.add_mjcf(str(mjcf), floating=info.floating, enable_self_collisions=True, mesh_maxhullvert=maxhv)
    info.humanoid_bodies = list(range(b0, b.body_count))
    info.body_names = [short_name(b.body_label[i]) for i in info.humanoid_bodies]
    info.humanoid_joints = list(range(j0, b.joint_count))
    if cfg.sim.hand_root_body not in info.body_names:
        raise ValueError(f"{mjcf}: no body named '{cfg.sim.hand_root_body}' (cfg.sim.hand_root_body)")

    # hand bodies = subtree of the hand root body (parent links via joints)
    parent_of = {int(b.joint_child[j]): int(b.joint_parent[j]) for j in info.humanoid_joints}
    hand_root = info.humanoid_bodies[info.body_names.index(cfg.sim.hand_root_body)]

    def in_hand(body):
        while body >= 0:
            if body == hand_root:
                return True
            body = parent_of.get(body, -1)
        return False

    info.hand_bodies = [i for i in info.humanoid_bodies if in_hand(i)]

    # PD gains per actuated DoF
    from newton import JointTargetMode, JointType
    no_armature = []
    for j in info.humanoid_joints:
        if int(b.joint_type[j]) == int(JointType.FREE):
            continue
        dstart = b.joint_qd_start[j]
        ndof = sum(b.joint_dof_dim[j])
        hand = in_hand(int(b.joint_child[j]))
        jname = short_name(b.joint_label[j])
        for k in range(ndof):
            d = dstart + k
            if b.joint_target_ke[d] == 0.0:   # an MJCF without actuators (test rigs): fixed gains
                b.joint_target_ke[d] = cfg.humanoid.kp_hand if hand else cfg.humanoid.kp_body
                b.joint_target_kd[d] = cfg.humanoid.kd_hand if hand else cfg.humanoid.kd_body
                # ... and the humanoid's armature: gram-light phalanges under a position gain
                # without armature launch what they touch (docs/decisions.md, "Contact stability")
                b.joint_armature[d] = max(b.joint_armature[d],
                                          cfg.humanoid.armature_hand if hand else cfg.humanoid.armature_body)
            b.joint_target_mode[d] = int(JointTargetMode.POSITION)
            b.joint_armature[d] = max(b.joint_armature[d], cfg.sim.armature)
            if b.joint_target_ke[d] > 0.0 and b.joint_armature[d] <= 0.0:
                no_armature.append(f"{jname}:{k}")
            info.act_dof_names.append(f"{jname}:{k}")
            info.act_is_hand.append(hand)

    if no_armature:
        log.warning("%d DoF with a PD gain and no armature (%s, ...): light bodies under a position gain are "
                    "unstable at %d Hz; set armature in the MJCF, humanoid.armature_* or sim.armature",
                    len(no_armature), no_armature[0], cfg.sim.sim_hz)
    hand_shapes = [s for s in range(s0, b.shape_count) if b.shape_body[s] in set(info.hand_bodies)]
    humanoid_shapes = list(range(s0, b.shape_count))
    margin = float(cfg.sim.contact_margin)
    if margin < 0.0:
        raise ValueError(f"sim.contact_margin={margin}: must be >= 0 m (configs/base.yaml, sim:)")
    for s in humanoid_shapes:    # 0 = today (the MJCF's and newton's default); newton zeroes it under multiccd with boxes
        b.shape_margin[s] = max(float(b.shape_margin[s]), margin)
    if not (hand_only and cfg.sim.hand_prior_self_collision):
        for s in hand_shapes:
            if b.shape_collision_group[s] != 0:
                b.shape_collision_group[s] = _GROUP_HAND_NO_SELF

    finger_contact_params(b, hand_shapes, cfg.sim)

    if not cfg.sim.body_self_collision:     # body parts skip each other; hand vs body and vs object stay on
        hand_set = set(hand_shapes)
        for s in humanoid_shapes:
            if s not in hand_set and b.shape_collision_group[s] != 0:
                b.shape_collision_group[s] = _GROUP_BODY_NO_SELF

    # table: a box on a body welded to the world (mocap body in MuJoCo)
    hx, hy, hz = table_half_extents(cfg, Path(object_dir))
    info.table_half_extents = (hx, hy, hz)
    tcfg = newton.ModelBuilder.ShapeConfig(density=0.0, mu=cfg.sim.friction, collision_group=_GROUP_DEFAULT,
                                           margin=margin)
    info.table_body = b.add_link(xform=wp.transform((0.0, 0.0, 0.0), wp.quat_identity()), label="table")
    table_top = cfg.sim.table_height
    info.table_joint = b.add_joint_fixed(-1, info.table_body,
                                         parent_xform=wp.transform((0.0, 0.0, table_top - hz), wp.quat_identity()),
                                         label="table_weld")
    b.add_articulation([info.table_joint], label="table")
    table_shape = b.add_shape_box(info.table_body, hx=hx, hy=hy, hz=hz, cfg=tcfg, label="table_box")
    if not cfg.sim.humanoid_table_collision:
        for s in humanoid_shapes:
            b.add_shape_collision_filter_pair(s, table_shape)

    # object: free body, convex hulls, mass/inertia from info.json
    oinfo, hulls = _load_hulls(Path(object_dir))
    info.object_mass = float(oinfo["mass"])
    com = tuple(float(v) for v in oinfo["com"])
    inertia = wp.mat33(*np.asarray(oinfo["inertia"], np.float32).reshape(-1).tolist())
    info.object_body = b.add_link(xform=wp.transform((0.0, 0.0, table_top + 0.2), wp.quat_identity()),
                                  com=com, inertia=inertia, mass=info.object_mass, lock_inertia=True,
                                  label="object")
    info.object_joint = b.add_joint_free(info.object_body, label="object_free")
    b.add_articulation([info.object_joint], label="object")
    ocfg = newton.ModelBuilder.ShapeConfig(density=0.0, mu=cfg.sim.friction, collision_group=_GROUP_DEFAULT,
                                           margin=margin)
    for k, (v, f) in enumerate(hulls):
        b.add_shape_convex_hull(info.object_body, mesh=newton.Mesh(v, f, compute_inertia=False, maxhullvert=maxhv),
                                cfg=ocfg, label=f"object_hull_{k}")
    log.info("template world: %d humanoid bodies (%d hand), %d actuated DoF, object %.3f kg in %d hulls",
             len(info.humanoid_bodies), len(info.hand_bodies), len(info.act_dof_names), info.object_mass,
             len(hulls))
    return b, info


def object_blocks(n_objects: int, num_worlds: int) -> list:
    """Worlds per object when ``num_worlds`` worlds share ``n_objects`` objects: contiguous blocks,
    as equal as possible (the first ``num_worlds % n_objects`` objects get one world more)."""
    if n_objects < 1 or num_worlds < n_objects:
        raise ValueError(f"{num_worlds} worlds cannot hold {n_objects} objects (one object per world at least once): "
                         "raise the number of worlds (hoi.num_envs) or train on fewer objects")
    return [num_worlds // n_objects + (k < num_worlds % n_objects) for k in range(n_objects)]


def build_model(cfg, humanoid_dir, object_dir, num_worlds: int, device: str, hand_only: bool = False):
    """Finalize the replicated model on ``device``; returns ``(model, TemplateInfo, counts)``.

    ``object_dir`` is one object folder or a list of them: with several, the worlds are split into
    contiguous blocks (``object_blocks``), each block replicating the template world of its object
    (same humanoid, table and body/joint layout; only the object's hulls and mass differ, which
    SolverMuJoCo maps onto one shared topology with padded mesh slots). ``info.object_masses`` and
    ``info.object_of_world`` say which object each world holds."""
    import newton
    import warp as wp

    configure_warp()

    dirs = [object_dir] if isinstance(object_dir, (str, Path)) else list(object_dir)
    blocks = object_blocks(len(dirs), num_worlds)
    scene = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(scene)
    info, counts, masses = None, None, []
    for d, n in zip(dirs, blocks):
        tb, inf = build_template(cfg, humanoid_dir, d, hand_only)
        c = dict(bodies=tb.body_count, joints=tb.joint_count, coords=tb.joint_coord_count,
                 dofs=tb.joint_dof_count, articulations=tb.articulation_count)
        if counts is not None and c != counts:
            raise ValueError(f"object {d}: its template world differs from the first object's ({c} vs {counts})")
        if info is None:
            info, counts = inf, c
        masses.append(inf.object_mass)
        scene.replicate(tb, copy_count=n)
    info.object_masses = [m for m, n in zip(masses, blocks) for _ in range(n)]
    info.object_of_world = [k for k, n in enumerate(blocks) for _ in range(n)]
    info.object_dirs = [str(d) for d in dirs]
    gcfg = newton.ModelBuilder.ShapeConfig(mu=cfg.sim.friction)
    scene.add_ground_plane(cfg=gcfg)   # the floor (z = 0), shared by all worlds
    with wp.ScopedDevice(device):
        model = scene.finalize(device=device)
    return model, info, counts
