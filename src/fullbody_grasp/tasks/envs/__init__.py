"""Skill-prior task environments (paper Sec. 4.1) on the batched Newton scene, as rsl-rl VecEnvs.

    env = build_prior_env("hand" | "body" | "fullbody", cfg, humanoid_dir, object_dir,
                          preprocessed_dir, device, num_envs)

Modules: ``kinematics`` (MJCF forward kinematics in torch), ``motion_lib`` (reference segments,
reference-state initialisation, demo pairs), ``observations`` (body poses -> phi / phi^D),
``base`` (the shared VecEnv step), ``hand_prior_env``, ``body_prior_env``, ``fullbody_prior_env``.
"""
from .factory import ENV_CLASSES, build_prior_env, env_from_segments

__all__ = ["ENV_CLASSES", "build_prior_env", "env_from_segments"]
