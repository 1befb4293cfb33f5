"""fullbody_grasp: a reproduction of Braun et al., 'Physically Plausible Full-Body Hand-Object
Interaction Synthesis' (3DV 2024) on Newton (physics) and rsl-rl (PPO).

Modules, in the one direction data flows: config, bodymodel, data -> humanoid, objects -> sim ->
tasks -> rl -> eval -> report. ``stages/`` (outside the package) wires them into the DAG.
"""
__version__ = "0.1.0"

from .determinism import pin_numerics as _pin_numerics

_pin_numerics()    # before numpy/torch load: the same kernels on every x86_64 machine (determinism.py)
