"""The full-body prior environment of the no-decoupling ablation (Tab. 3, row "none"): one ASE
prior over body and hand DoF together; see ``body_prior_env.FullbodyPriorEnv``."""
from .body_prior_env import FullbodyPriorEnv

__all__ = ["FullbodyPriorEnv"]
