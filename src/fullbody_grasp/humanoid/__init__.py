"""The simulated SMPL-X humanoid (paper supp. "Simulation environment"); see ``build`` and ``mapping``."""
