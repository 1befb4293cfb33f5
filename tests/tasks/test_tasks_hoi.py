import math

import pytest
import torch

from fullbody_grasp.rl import style as S
from fullbody_grasp.tasks import hoi_terms as H
from fullbody_grasp.tasks.rotations import quat_from_axis_angle

torch.set_num_threads(1)


def test_r_x_hand_computed():
    x = torch.zeros(2, 3, 3)
    x_bar = torch.zeros(2, 3, 3)
    x_bar[1, 0, 0] = 0.004  # wrist 4 mm off in world 1: inside the 1 cm band
    x_bar[1, 2, 1] = 0.5    # a finger 0.5 m away: 0.49 m beyond the band
    r = H.r_x(x_bar, x, beta_x=0.01, w_all=0.5, alpha_all=1.25, alpha_wrist=1.5)
    # world 0 on target: full reward 0.5 + 1; world 1: Delta_all = 0.49, Delta_wrist = 0
    r1 = 0.5 * math.exp(-1.25 * 0.49) + 1.0
    assert torch.allclose(r, torch.tensor([1.5, r1]), atol=1e-6)
    # the printed form (SPEC d.8, as_printed): Delta in [-beta, 0]
    r = H.r_x(x_bar, x, 0.01, 0.5, 1.25, 1.5, as_printed=True)
    p0 = 0.5 * math.exp(1.25 * 0.03) + math.exp(1.5 * 0.01)
    p1 = 0.5 * math.exp(1.25 * 0.016) + math.exp(1.5 * 0.006)
    assert torch.allclose(r, torch.tensor([p0, p1]), atol=1e-6)


def test_r_theta_hand_computed():
    ident = torch.tensor([0.0, 0.0, 0.0, 1.0]).expand(1, 2, 4)
    q = torch.stack([quat_from_axis_angle(torch.tensor([1.0, 0.0, 0.0]), torch.tensor(0.08)),
                     torch.tensor([0.0, 0.0, 0.0, 1.0])]).unsqueeze(0)
    # mean angle 0.04 < beta 0.1 -> full reward
    assert abs(H.r_theta(ident, q, beta_theta=0.1, alpha=2.5).item() - 1.0) < 1e-6
    far = quat_from_axis_angle(torch.tensor([1.0, 0.0, 0.0]), torch.tensor(1.0)).expand(1, 2, 4)
    # mean angle 1.0 -> exp(-2.5 * 0.9)
    assert abs(H.r_theta(ident, far, 0.1, 2.5).item() - math.exp(-2.25)) < 1e-5
    # printed: 0.04 -> exp(2.5 * 0.06); 1.0 -> 1 (flat)
    assert abs(H.r_theta(ident, q, 0.1, 2.5, as_printed=True).item() - math.exp(0.15)) < 1e-4
    assert abs(H.r_theta(ident, far, 0.1, 2.5, as_printed=True).item() - 1.0) < 1e-6


def test_contact_mask_hand_computed_and_no_targets():
    c_bar = torch.tensor([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    c = torch.tensor([[1.0, 0.0, 1.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    c_prev = torch.tensor([[1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    cm = H.c_mask(c_bar, c, c_prev)
    assert torch.allclose(cm, torch.tensor([0.5 + 1.0, 0.0]))  # no target contacts -> 0
    r = H.r_c_mask(c_bar, c, c_prev, alpha=1.6)
    assert torch.allclose(r, torch.tensor([1 - math.exp(-1.6 * 1.5), 0.0]))
    assert torch.equal(H.g_c(c_bar, c)[0], torch.tensor([1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))


def test_contact_force_hand_computed():
    c_bar = torch.tensor([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    f = torch.tensor([[2.0, 0.0, 9.0], [5.0, 5.0, 5.0]])
    c = H.contacts(f, threshold=0.0)
    m = torch.tensor([0.2, 0.2])  # beta_c m = 3 N cap
    r = H.r_c_force(f, c_bar, c, m, beta_c=15.0, alpha=0.25)
    # world 0: joint 0 achieved with 2 N -> exp(0.5); joint 1 not touching; joint 2 not a target
    assert torch.allclose(r, torch.tensor([math.exp(0.5) / 2.0, 0.0]), atol=1e-6)
    f_big = torch.tensor([[50.0, 50.0, 0.0]])
    r = H.r_c_force(f_big, c_bar[:1], H.contacts(f_big, 0.0), m[:1], 15.0, 0.25)
    assert abs(r.item() - math.exp(0.25 * 3.0)) < 1e-5  # capped at beta_c m_o


def test_no_table_contact():
    fh = torch.tensor([3.0, 3.0, 0.0, 0.0])
    ftab = torch.tensor([0.0, 1.0, 0.0, 1.0])
    assert torch.equal(H.r_c_tab(fh, ftab, 0.0), torch.tensor([1.0, 0.0, 0.0, 0.0]))


def test_r_c_sum():
    c_bar = torch.tensor([[1.0, 0.0]])
    f = torch.tensor([[1.0, 0.0]])
    c = H.contacts(f, 0.0)
    r = H.r_c(c_bar, c, c, f, torch.tensor([1.0]), torch.tensor([0.0]), alpha_mask=1.6, beta_c=15.0,
              alpha_force=0.25, force_threshold=0.0)
    assert abs(r.item() - ((1 - math.exp(-3.2)) + math.exp(0.25) + 1.0)) < 1e-5


def test_targets_reached_and_next_sampled():
    traj = torch.tensor([[[0.0, 0.0, 1.0], [0.0, 0.5, 1.0], [0.0, 1.0, 1.0]]]).expand(2, 3, 3)
    idx = torch.tensor([0, 2])
    tgt = H.current_targets(traj, idx)
    wrist = torch.tensor([[0.0, 0.05, 1.0], [0.0, 1.0, 1.0]])
    L = lambda *v: torch.tensor(v)  # noqa: E731
    run = L(True, True)
    step = lambda i, ok, since, tg: H.target_schedule_step(  # noqa: E731
        i, ok, since, run, (tg - wrist).norm(dim=-1), L(5, 5), run, L(3, 3), 0.12, 6)
    new, ok, since, _ = step(idx, L(0, 2), L(5, 5), tgt)
    assert torch.equal(new, torch.tensor([1, 3])) and torch.equal(ok, L(1, 3))  # world 0 -> next; world 1 finished
    assert torch.equal(since, L(6, 6))
    assert torch.equal(H.current_targets(traj, new), traj[0, [1, 2]])
    # next target is 0.45 m away: not reached; the finished world stays finished (no double counting)
    new2, ok2, _, _ = step(new, ok, since, H.current_targets(traj, new))
    assert torch.equal(new2, torch.tensor([1, 3])) and torch.equal(ok2, L(1, 3))
    # r_xi counts successes: on target at both, beta 0.01
    z = torch.zeros(1, 3)
    r = H.r_xi(z, z, z, z, torch.tensor([4.0]), beta_b=0.01, beta_h=0.01, alpha_b=1.25, alpha_h=3.0, alpha_s=0.008)
    assert abs(r.item() - (2.0 + 0.032)) < 1e-6
    r = H.r_xi(z, z, z, z, torch.tensor([4.0]), beta_b=0.01, beta_h=0.01, alpha_b=1.25, alpha_h=3.0, alpha_s=0.008,
               as_printed=True)
    assert abs(r.item() - (math.exp(0.0125) + math.exp(0.03) + 0.032)) < 1e-6


def test_r_reg_hand_computed():
    dt = 0.5
    hist = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]]])  # accel (3-2*1+0)/0.25 = 4
    v = torch.tensor([[0.0, 0.3, 0.4]])
    r = H.r_reg(v, hist, dt, order=2)
    assert abs(r.item() - (math.exp(-0.5) + math.exp(-4.0))) < 1e-6
    assert abs(H.finite_difference(hist, dt, 1)[0, 0].item() - 4.0) < 1e-6


def test_eta_six_states():
    d = torch.tensor([0.8, 0.3, 0.1, 0.05, 0.05, 0.05])
    contact = torch.tensor([0, 0, 0, 1, 1, 1])
    table = torch.tensor([1, 1, 1, 1, 0, 0])
    rise = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.01, 0.05])
    e = H.eta(d, contact, table, rise, far=0.5, near=0.2, rise=0.03, n_states=6)
    assert torch.allclose(e, torch.tensor([0.0, 0.2, 0.4, 0.6, 0.8, 1.0]))


def test_style_and_total():
    logits = torch.tensor([0.0, 100.0])
    s = S.style_reward(logits, eps=1e-4)
    assert torch.allclose(s, torch.tensor([math.log(2.0), -math.log(1e-4)]))
    rs = S.r_S(logits, torch.zeros(2), 1e-4)
    assert torch.allclose(rs, s + math.log(2.0))
    assert torch.allclose(H.r_HO(torch.ones(2), rs, 0.9, 0.1), 0.9 + 0.1 * rs)
    assert torch.allclose(H.r_T(*(torch.ones(1),) * 5), torch.tensor([5.0]))


def test_goal_features():
    q = quat_from_axis_angle(torch.tensor([[[0.0, 0.0, 1.0]]]), torch.tensor([[0.5]]))
    assert torch.allclose(H.g_theta(q, q), torch.tensor([[[1.0, 0, 0, 0, 1.0, 0]]]), atol=1e-6)
    a, b = torch.ones(2, 3), torch.zeros(2, 3)
    assert torch.equal(H.g_xi(a, b, b, a), torch.cat([a, -a], -1))
    assert torch.equal(H.g_x(a, b), a)


def test_task_reward_terms_sum_with_config():
    from fullbody_grasp.config import load_config
    from fullbody_grasp.tasks.hoi_reward_table import HOIRewardInputs, task_reward_terms

    cfg = load_config("smoke").hoi.reward
    n, j = 2, 4
    g = torch.Generator().manual_seed(0)
    q = torch.nn.functional.normalize(torch.randn(n, j, 4, generator=g), dim=-1)
    inp = HOIRewardInputs(
        x_bar=torch.zeros(n, j, 3), x=torch.rand(n, j, 3, generator=g) * 0.02, q_bar=q, q=q,
        c_bar=torch.tensor([[1.0, 1.0, 0, 0], [0, 0, 0, 0]]), f_h=torch.tensor([[1.0, 0, 0, 0], [0, 0, 0, 0]]),
        c_prev=torch.zeros(n, j), m_o=torch.tensor([0.2, 0.2]), f_tab=torch.zeros(n),
        t_b_target=torch.zeros(n, 3), t_b=torch.zeros(n, 3), t_h_target=torch.zeros(n, 3), t_h=torch.zeros(n, 3),
        n_success=torch.tensor([0.0, 2.0]), v_o=torch.zeros(n, 3), t_h_history=torch.zeros(n, 3, 3))
    t = task_reward_terms(inp, cfg, dt=1 / 30)
    assert torch.allclose(t["r_T"], t["r_x"] + t["r_theta"] + t["r_c"] + t["r_xi"] + t["r_reg"])
    assert torch.allclose(t["r_theta"], torch.full((n,), 1.0), atol=1e-4)  # identical rotations: full reward (SPEC d.8)
    assert t["r_c_tab"].tolist() == [1.0, 0.0]   # world 1: no hand force
    assert torch.allclose(t["r_reg"], torch.full((n,), 2.0))
    assert abs(t["r_xi"][1] - t["r_xi"][0] - 2 * 0.008) < 1e-6


def test_weighted_term_table_drops_a_term_by_weight_zero():
    """r_T is the weighted sum of every term of the table; weight 0 (the config) drops a term, and
    ``weighted/<term>`` is what entered the sum. Weights come from configs/base.yaml (all 1.0)."""
    import dataclasses

    from fullbody_grasp.config import load_config
    from fullbody_grasp.tasks.hoi_reward_table import TERMS, HOIRewardInputs, task_reward_terms, weights_of

    cfg = load_config("smoke").hoi.reward
    assert weights_of(cfg) == {t: 1.0 for t in TERMS} and TERMS == tuple(cfg.terms)
    n, j = 3, 4
    g = torch.Generator().manual_seed(1)
    q = torch.nn.functional.normalize(torch.randn(n, j, 4, generator=g), dim=-1)
    inp = HOIRewardInputs(
        x_bar=torch.zeros(n, j, 3), x=torch.rand(n, j, 3, generator=g) * 0.1, q_bar=q,
        q=torch.nn.functional.normalize(q + 0.3 * torch.randn(n, j, 4, generator=g), dim=-1),
        c_bar=torch.ones(n, j), f_h=torch.rand(n, j, generator=g), c_prev=torch.zeros(n, j), m_o=torch.full((n,), 0.3),
        f_tab=torch.zeros(n), t_b_target=torch.rand(n, 3, generator=g), t_b=torch.zeros(n, 3),
        t_h_target=torch.rand(n, 3, generator=g), t_h=torch.zeros(n, 3), n_success=torch.ones(n), v_o=torch.rand(n, 3),
        t_h_history=torch.rand(n, 3, 3, generator=g))
    full = task_reward_terms(inp, cfg, 1 / 30)
    assert torch.allclose(full["r_T"], sum(full[t] for t in TERMS))
    w = {**cfg.terms, "r_x": {**cfg.terms["r_x"], "weight": 0.0}, "r_xi": {**cfg.terms["r_xi"], "weight": 2.0}}
    part = task_reward_terms(inp, dataclasses.replace(cfg, terms=w), 1 / 30)
    assert torch.all(full["r_x"] > 0) and torch.equal(part["weighted/r_x"], torch.zeros(n))
    assert torch.allclose(part["r_T"], full["r_T"] - full["r_x"] + full["r_xi"])
    assert torch.allclose(part["r_T"], sum(part[f"weighted/{t}"] for t in TERMS))
    # from the command line, one term at a time; a typo names the valid keys
    assert load_config("smoke", overrides=["hoi.reward.terms.r_reg.weight=0"]).hoi.reward.terms["r_reg"]["weight"] == 0.0
    bad = load_config("smoke", overrides=["hoi.reward.terms.r_thetaa.weight=0"]).hoi.reward
    with pytest.raises(ValueError, match="r_thetaa.*r_theta"):       # a typo names the registered terms
        weights_of(bad)
    with pytest.raises(ValueError, match="unknown.*'alpha_al'.*alpha_all"):
        weights_of(load_config("smoke", overrides=["hoi.reward.terms.r_x.alpha_al=1"]).hoi.reward)


def test_point_box_distance_and_phi_ho():
    box_q = quat_from_axis_angle(torch.tensor([[0.0, 0.0, 1.0]]), torch.tensor([math.pi / 2]))
    half = torch.tensor([[1.0, 0.5, 0.1]])
    # box rotated 90 deg: its long (x) axis lies along world y; point 0.7 m along world x is 0.2 m outside
    d = H.point_box_distance(torch.tensor([[0.7, 0.0, 0.0]]), torch.zeros(1, 3), box_q, half)
    assert abs(d.item() - 0.2) < 1e-5
    above = H.point_box_distance(torch.tensor([[0.0, 0.9, 0.4]]), torch.zeros(1, 3), box_q, half)
    assert abs(above.item() - 0.3) < 1e-5  # inside the footprint, 0.3 m above the top
    ident = torch.tensor([[0.0, 0.0, 0.0, 1.0]])
    T = H.object_pose_features(torch.tensor([[1.0, 2.0, 0.8]]), ident, torch.zeros(1, 3), torch.zeros(1, 3),
                               torch.tensor([[1.0, 0.0, 0.0]]), box_q)
    # root at (1,0,0) facing +y: the object 2 m ahead is at +x of the heading frame
    assert torch.allclose(T[0, :3], torch.tensor([2.0, 0.0, 0.8]), atol=1e-5)
    phi = H.phi_ho(T, torch.zeros(1, 16, 3), torch.zeros(1, 16, 6), torch.zeros(1, 32), torch.zeros(1, 6),
                   torch.zeros(1, 18), torch.ones(1), torch.full((1,), 0.4))
    assert phi.shape == (1, 15 + 48 + 96 + 32 + 6 + 18 + 2) and phi[0, -1] == 0.4
