"""ASE (Peng et al. 2022) on rsl-rl-lib's PPO, the toy env it is tested on, and the hierarchical
hand-object policy over frozen priors (paper Sec. 4).

Import ``fullbody_grasp.rl.ase`` etc. directly; importing rsl_rl needs GIT_PYTHON_REFRESH=quiet
on machines without a git binary, which this package sets if unset.
"""
import os

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
