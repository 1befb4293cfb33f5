"""Terminations of the hand-object task (the NaN guard and the time-out are the step skeleton's,
``base.TaskEnv``): a fall (root below ``prior_env.fall_height_m``) and, for a free object, the object
dropped ``hoi.drop_height_m`` below its start."""
from __future__ import annotations

import torch


def terminations(root_z: torch.Tensor, object_z: torch.Tensor, object_start_z: torch.Tensor, *, fall_height: float,
                 drop_height: float, pinned: bool) -> dict:
    """{'fell': (W,) bool, 'dropped': (W,) bool}; their union ends the episode."""
    fell = root_z < fall_height
    dropped = (object_z < object_start_z - drop_height) & (not pinned)
    return {"fell": fell, "dropped": dropped}
