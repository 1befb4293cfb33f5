"""Batched Newton simulation of the humanoid, the table and the object (see ``scene.py``).

    from fullbody_grasp.sim import Scene
    scene = Scene(cfg, humanoid_dir, object_dir, num_worlds, device="cpu", hand_only=False)
"""
from .scene import Scene

__all__ = ["Scene"]
