"""Frozen test priors of a known structure for the HOI tests (tests/tasks/test_hoi_env.py,
tests/tasks/test_hoi_learning.py): a one-hidden-layer body prior whose action is ``hold`` plus
``A z_b`` (relu(z) - relu(-z) = z, so the hidden layer passes the latent through), a hand prior that
outputs 0 (the fingers keep their pose), and discriminators, flat (D = 0.5 for every motion) when
``flat_style``, else at their random initialisation."""
import torch


def shoulder_latents(base, latent: int, gain: float, side: float, seed: int, hinge: str, side_per_k: bool):
    """A (body DoF, latent): latent 0 drives the right shoulder's ``hinge`` (":0", ":2": its x / z
    hinge) by ``gain`` rad per unit (the action is normalised by k_s); latents 1.. move every right
    shoulder hinge by up to ``side x gain`` (in normalised action units, or rad when ``side_per_k``)."""
    sc = base.scene
    g = torch.Generator().manual_seed(seed)
    body_dofs = base.action_cols[: int((~sc.is_hand).sum())]
    names = [sc.dof_names[i] for i in body_dofs.tolist()]
    A = torch.zeros(len(names), latent)
    for r, n in enumerate(names):
        if n.startswith("right_shoulder"):
            k = float(sc.k_s[body_dofs[r]])
            A[r, 1:] = side * gain * (2 * torch.rand(latent - 1, generator=g) - 1) / (k if side_per_k else 1.0)
            if n.endswith(hinge):
                A[r, 0] = gain / k
    return A


def wired_priors(base, A: torch.Tensor, hold: torch.Tensor, latent: int, flat_style: bool):
    """(body, hand, disc_b, disc_h) for the HOI env ``base``; ``A``: (body DoF, latent) action per
    unit latent; ``hold``: (num_actions,) the constant action (normalised) the body prior adds."""
    from fullbody_grasp.rl.hierarchical import FrozenDiscriminator, FrozenPrior

    sc = base.scene
    ob, oh = base.obs_prior_body.shape[-1] + 6, base.obs_prior_hand.shape[-1]
    body_dofs = base.action_cols[: int((~sc.is_hand).sum())]
    hand_dofs = base.action_cols[body_dofs.numel():]
    body = FrozenPrior(ob, latent, body_dofs.numel(), [2 * latent], "relu", False)
    eye = torch.eye(latent)
    with torch.no_grad():
        for p in body.parameters():
            p.zero_()
        body.actor.mlp[0].weight[:, ob:] = torch.cat([eye, -eye])
        body.actor.mlp[2].weight.copy_(torch.cat([A, -A], 1))
        body.actor.mlp[2].bias.copy_(hold[body_dofs])
    hand = FrozenPrior(oh, latent, hand_dofs.numel(), [2], "relu", False)
    with torch.no_grad():
        for p in hand.parameters():
            p.zero_()
    db = FrozenDiscriminator(base.disc_b_dim, [16], latent, 6, False)
    dh = FrozenDiscriminator(base.disc_h_dim, [16], latent, 0, False)
    if flat_style:
        with torch.no_grad():
            for p in list(db.parameters()) + list(dh.parameters()):
                p.zero_()
    return body, hand, db, dh
