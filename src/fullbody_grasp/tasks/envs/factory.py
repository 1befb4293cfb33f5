"""Wire a prior environment from the pipeline's outputs: humanoid, an object folder, preprocessed clips.

The priors need no object, but the scene always holds one (parked and pinned, see ``base``); any
prepared object folder will do. Reference motions come from the *train* split only.
"""
from __future__ import annotations

from pathlib import Path

from ...log import get_logger
from .body_prior_env import BodyPriorEnv, FullbodyPriorEnv
from .hand_prior_env import HandPriorEnv
from .kinematics import ChainFK
from .motion_lib import MotionLib, segments_from_clips, sim_segments
from ...data.preprocess_io import load_clips
from ...humanoid.mapping import PoseMapping
from ...sim import Scene
from ...sim.builder import find_mjcf

log = get_logger("tasks.envs")
ENV_CLASSES = {"hand": HandPriorEnv, "body": BodyPriorEnv, "fullbody": FullbodyPriorEnv}


def _kind(kind: str):
    if kind not in ENV_CLASSES:
        raise ValueError(f"unknown prior '{kind}'; one of {', '.join(ENV_CLASSES)}")
    return ENV_CLASSES[kind]


def env_from_segments(kind: str, cfg, scene, mjcf: Path, segments, seed: int = 0):
    """An env over an existing ``scene`` with reference ``segments`` (``motion_lib.Segment``, joint
    angles in ``scene.dof_names`` order)."""
    cls = _kind(kind)
    if scene.hand_only:   # the scene's own extract (anchor + hand), not the full humanoid file
        mjcf = scene.mjcf
    fk = ChainFK(mjcf, scene.dof_names, scene.body_names, ignore_root=scene.hand_only)
    motion = MotionLib(segments, fk, 1.0 / cfg.sim.policy_hz, scene.device, seed, cfg.prior_env.min_segment_frames)
    return cls(cfg, scene, motion, fk.parent_name)


def build_prior_env(kind: str, cfg, humanoid_dir: Path, object_dir: Path, preprocessed_dir: Path, device: str,
                    num_envs: int, split: str = "train"):
    """Scene + motion library from the ``split`` clips (training: train; the skill evaluation's
    held-out references: a test split) + env (see module docstring)."""
    cls = _kind(kind)
    clips = load_clips(preprocessed_dir, split)
    if not clips:
        raise ValueError(f"{preprocessed_dir}/{split}.npz holds no clips; rerun the preprocess stage")
    ratio = clips[0].fps / cfg.sim.policy_hz
    step = int(round(ratio))
    if abs(ratio - step) > 1e-6 or step < 1:
        raise ValueError(f"clips at {clips[0].fps} Hz are not a multiple of policy_hz={cfg.sim.policy_hz}")
    segs = segments_from_clips(clips, step, min_frames=cfg.prior_env.min_segment_frames)
    mapping = PoseMapping.from_summary(Path(humanoid_dir))
    scene = Scene(cfg, humanoid_dir, object_dir, num_envs, device, hand_only=cls is HandPriorEnv)
    mjcf = scene.mjcf if scene.hand_only else find_mjcf(Path(humanoid_dir))
    fk = ChainFK(mjcf, scene.dof_names, scene.body_names, ignore_root=scene.hand_only)
    sim_segs = sim_segments(segs, mapping, fk.hinge_names(scene.dof_names))
    log.info("%s prior: %d clips -> %d reference segments, %d frames at %d Hz", kind, len(clips), len(segs),
             sum(len(s.joint_q) for s in sim_segs), cfg.sim.policy_hz)
    return env_from_segments(kind, cfg, scene, mjcf, sim_segs, seed=cfg.run.seed)
