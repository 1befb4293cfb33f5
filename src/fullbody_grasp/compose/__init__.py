"""Compositions above ``tasks`` and ``rl``: the hand-object env (``tasks``) driven through the frozen
priors (``rl``): ``hierarchical_hoi`` (``HOIHierarchicalEnv``, ``build_hoi_env``, ``load_frozen_prior``
and the prior ``env.json`` contract). Nothing in ``tasks`` or ``rl`` imports this package."""
