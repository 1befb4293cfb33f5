"""tasks/terms.py, the term table of every env, without a simulator: the one loop sums in the section's
order with the float operations of a hand-written sum, a block's keys are the function's arguments, the
per-episode sums close at dones, an observation group's layout is fixed and checked."""
import pytest
import torch

from fullbody_grasp.tasks.terms import EpisodeSums, ObsGroup, RewardTable, reward_term, unregister

ENV = "test_terms_env"


def r_a(u, alpha):
    return alpha * u


def r_b(u, v, beta):
    return torch.exp(-beta * (u - v).abs())


@pytest.fixture
def registered():
    reward_term(ENV, ("u",))(r_a)
    reward_term(ENV, ("u", "v"))(r_b)
    yield
    unregister(ENV, "r_a")
    unregister(ENV, "r_b")


def test_the_table_sums_in_the_sections_order_like_the_hand_written_sum(registered):
    g = torch.Generator().manual_seed(0)
    u, v = torch.randn(64, generator=g), torch.randn(64, generator=g)
    t = RewardTable(ENV, {"r_b": {"weight": 0.3, "beta": 1.7}, "r_a": {"weight": 2.5, "alpha": 0.1}}, "x.terms")
    total, raw, weighted = t.compute({"u": u, "v": v, "unused": None}, torch.zeros(64))
    assert t.names == ("r_b", "r_a")
    assert torch.equal(total, 0.3 * r_b(u, v, 1.7) + 2.5 * r_a(u, 0.1))       # bitwise
    assert torch.equal(weighted["r_a"], 2.5 * raw["r_a"])
    log = t.log("P/", raw, weighted)
    assert list(log) == ["P/r_b", "P/r_a", "P/weighted/r_b", "P/weighted/r_a"]
    empty = RewardTable(ENV, {}, "x.terms")
    z = torch.zeros(3)
    assert empty.compute({}, z)[0] is z


@pytest.mark.parametrize("blocks,match", [({"r_c": {"weight": 1.0}}, r"x\.terms\.r_c: no reward term 'r_c'.*r_a, r_b"),
                                          ({"r_a": {"alpha": 1.0}}, r"x\.terms\.r_a: the block has no 'weight'"),
                                          ({"r_a": {"weight": 1.0}}, r"x\.terms\.r_a: missing \['alpha'\]"),
                                          ({"r_a": {"weight": 1.0, "alpha": 1, "gamma": 2}}, r"unknown \['gamma'\]"),
                                          ({"r_a": {"weight": "1", "alpha": 1}}, r"x\.terms\.r_a\.weight = '1'")])
def test_a_bad_block_names_its_key(registered, blocks, match):
    with pytest.raises(ValueError, match=match):
        RewardTable(ENV, blocks, "x.terms")


def test_a_missing_input_lists_what_the_env_provides(registered):
    t = RewardTable(ENV, {"r_b": {"weight": 1.0, "beta": 1.0}}, "x.terms")
    with pytest.raises(KeyError, match="needs input 'v'.*provides: u"):
        t.compute({"u": torch.zeros(2)}, torch.zeros(2))


def test_inputs_must_be_arguments_of_the_function():
    with pytest.raises(TypeError, match="not arguments"):
        reward_term(ENV, ("w",))(r_a)


def test_episode_sums_close_at_dones():
    e = EpisodeSums(("a",), 3, "cpu")
    for k in range(4):
        e.add({"a": torch.tensor([1.0, 2.0, 3.0])})
        log = e.end(torch.tensor([k == 1, k == 3, False]), "P/")
    # world 0: episode of steps 0-1 (sum 2); world 1: steps 0-3 (sum 8); world 2: none finished (0)
    assert torch.equal(e.last[:, 0], torch.tensor([2.0, 8.0, 0.0])) and torch.equal(log["P/episode/a"], torch.tensor(10 / 3))
    assert torch.equal(e.running[:, 0], torch.tensor([2.0, 0.0, 12.0]))


def test_an_observation_group_fixes_its_layout():
    g = ObsGroup("policy", ("a", "b"))
    out = g.assemble({"a": torch.ones(2, 3), "b": torch.zeros(2, 2, 2)})
    assert out.shape == (2, 7) and g.layout() == {"a": slice(0, 3), "b": slice(3, 7)} and g.size == 7
    with pytest.raises(ValueError, match="piece 'b' has width 2, the layout fixed 4"):
        g.assemble({"a": torch.ones(2, 3), "b": torch.zeros(2, 2)})
    with pytest.raises(KeyError, match=r"\['b'\] not computed"):
        g.assemble({"a": torch.ones(2, 3)})
