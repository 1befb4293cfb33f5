"""Issue 22: a wall-clock budget stops training at an iteration boundary; save -> compact -> resume
continues the run (weights within fp16 tolerance, the iteration counter goes on, training goes on)."""

import json

import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.rl.compact import (MAX_FILE_BYTES, export_compact, import_frozen, import_resume,
                                       read_meta)
from fullbody_grasp.rl.toy_env import CircleToyEnv
from fullbody_grasp.rl.train import latest_checkpoint, train_ase

torch.set_num_threads(1)

# actor/critic layers of 128 units: matrices above the fp16 threshold (4096 elements) and small
# tensors (normaliser statistics, biases) below it, so both paths are exercised
TOY = dict(num_envs=16, actor_hidden_dims=[128, 64], critic_hidden_dims=[128, 64], disc_hidden=[64, 64], latent_dim=4,
           learning_rate=3e-3, init_std=0.1, num_mini_batches=2, num_learning_epochs=2, gamma=0.95,
           gradient_penalty=0.1, demo_buffer_size=2000, replay_buffer_size=2000, save_interval=100)


def toy_prior(**kw):
    return cfg_replace(load_config("smoke").hand_prior, **{**TOY, **kw})


def _toy_training(tmp_path, total, after=None):
    """A stand-in for ``pipeline.training.run_prior_training``: a toy ASE run in the stage's work folder under
    ``tmp_path/results/smoke`` up to ``total["it"]`` iterations, leaving the progress file the stage writes;
    ``after(work)`` runs last (e.g. kernels the call compiled)."""
    import time as _time

    from fullbody_grasp.pipeline import training

    def fake(name, kind, argv):
        work = tmp_path / "results" / "smoke" / "priors" / f".{kind}.work"
        t0 = _time.time()
        torch.manual_seed(0)
        start = training.start_iteration(work)
        r = train_ase(CircleToyEnv(num_envs=16, seed=0), toy_prior(max_iterations=total["it"], save_interval=1), work)
        training.write_progress(work, r, start, total["it"], 16 * 24, t0, t0)
        if after is not None:
            after(work)

    return fake


def test_budget_stops_at_an_iteration_boundary_and_resumes(tmp_path):
    torch.manual_seed(0)
    p = toy_prior(max_iterations=10_000)
    r = train_ase(CircleToyEnv(num_envs=16, seed=0), p, tmp_path, budget_s=1.5)
    assert r.stopped_by_budget
    it = r.current_learning_iteration
    assert 0 <= it < 9_999
    ck = latest_checkpoint(tmp_path)
    assert ck.name == f"model_{it}.pt" and torch.load(ck, weights_only=False)["iter"] == it
    assert len(r.iter_log) == it + 1 and [row["it"] for row in r.iter_log] == list(range(it + 1))
    # no iteration was started that could not end in the budget: the last one ended inside it
    assert r.iter_log[-1]["t_end"] - r.iter_log[0]["t_end"] < 1.5
    r2 = train_ase(CircleToyEnv(num_envs=16, seed=1), p, tmp_path, budget_s=0.5)
    assert r2.iter_log[0]["it"] == it + 1


def test_save_compact_resume_round_trip(tmp_path):
    torch.manual_seed(0)
    p = toy_prior(max_iterations=4, save_interval=2)
    work = tmp_path / "work"
    r1 = train_ase(CircleToyEnv(num_envs=16, seed=0), p, work)
    full = latest_checkpoint(work)
    assert full.name == "model_3.pt"
    cfg = {"hand_prior": {"max_iterations": 4}, "run": {"seed": 0}}
    meta = export_compact(full, tmp_path / "store" / "hand", "resume",
                          {"config": cfg, "env": {"kind": "toy"}, "cumulative": {"env_steps": 123}})
    assert meta["iteration"] == 3 and meta["mode"] == "resume"
    files = sorted(f.name for f in (tmp_path / "store" / "hand").iterdir())
    assert files == ["actor.pt", "critic.pt", "disc.pt", "meta.json"]
    assert all(f.stat().st_size <= MAX_FILE_BYTES for f in (tmp_path / "store" / "hand").iterdir())
    actor = torch.load(tmp_path / "store" / "hand" / "actor.pt", weights_only=True)
    assert any(v.dtype == torch.float16 for v in actor.values())        # the big matrices
    assert any(v.dtype == torch.float32 for v in actor.values())        # normaliser statistics kept
    # compact is much smaller than the full checkpoint (no optimiser moments, half precision)
    compact_bytes = sum(meta["files"].values())
    assert compact_bytes < 0.3 * full.stat().st_size, (compact_bytes, full.stat().st_size)

    # import into a fresh work folder (another machine) and resume
    work2 = tmp_path / "work2"
    cfg_now = {"hand_prior": {"max_iterations": 7}, "run": {"seed": 0}}
    model, changed = import_resume(tmp_path / "store" / "hand", work2, cfg_now)
    assert model.name == "model_3.pt" and changed == ["hand_prior.max_iterations"]
    assert json.loads((work2 / "env.json").read_text()) == {"kind": "toy"}
    saved = torch.load(full, weights_only=False)
    r2 = train_ase(CircleToyEnv(num_envs=16, seed=1), cfg_replace(p, max_iterations=4), work2)   # already done: loads only
    for key, net in (("actor_state_dict", r2.alg._raw_actor), ("critic_state_dict", r2.alg._raw_critic),
                     ("disc_state_dict", r2.alg.disc)):
        for k, v in saved[key].items():
            got = net.state_dict()[k]
            assert got.dtype == v.dtype
            assert torch.allclose(got, v, rtol=1e-3, atol=1e-4), (key, k)   # fp16: ~5e-4 relative
    assert r2.current_learning_iteration == 3
    # the Adam moments were dropped: a fresh optimiser (warm restart), documented in meta
    assert "optimizer_state_dict" in meta["dropped"] and not r2.alg.optimizer.state
    r3 = train_ase(CircleToyEnv(num_envs=16, seed=1), cfg_replace(p, max_iterations=7), work2)
    assert [row["it"] for row in r3.iter_log] == [4, 5, 6]
    assert latest_checkpoint(work2).name == "model_6.pt"
    # training went on: the weights moved away from the imported ones
    moved = max(float((r3.alg._raw_actor.state_dict()[k] - v).abs().max())
                for k, v in saved["actor_state_dict"].items() if v.is_floating_point() and v.numel() > 100)
    assert moved > 1e-4
    assert all(r["mean_reward"] is None or r["mean_reward"] == r["mean_reward"] for r in r3.iter_log)   # no NaN


def test_frozen_export_keeps_actor_and_discriminator(tmp_path):
    torch.manual_seed(0)
    p = toy_prior(max_iterations=2, save_interval=1)
    train_ase(CircleToyEnv(num_envs=16, seed=0), p, tmp_path / "work")
    full = latest_checkpoint(tmp_path / "work")
    export_compact(full, tmp_path / "hand", "frozen", {"env": {"kind": "hand"}, "config": {"a": 1}})
    assert sorted(f.name for f in (tmp_path / "hand").iterdir()) == ["actor.pt", "disc.pt", "meta.json"]
    with pytest.raises(ValueError, match="cannot resume"):
        import_resume(tmp_path / "hand", tmp_path / "w")
    model = import_frozen(tmp_path / "hand", tmp_path / "prior")
    ck = torch.load(model, weights_only=False)
    assert set(ck) >= {"actor_state_dict", "disc_state_dict", "iter"} and "critic_state_dict" not in ck
    assert (tmp_path / "prior" / "env.json").is_file() and (tmp_path / "prior" / "config.yaml").is_file()
    assert read_meta(tmp_path / "hand")["mode"] == "frozen"


def _fake_call(tmp_path, it0, n, env_steps, name="hand"):
    """A GPU call's returned folder as campaign.train writes it (checkpoint from a toy run)."""
    from fullbody_grasp.pipeline.stage import write_json

    torch.manual_seed(0)
    work = tmp_path / f"w{it0}"
    train_ase(CircleToyEnv(num_envs=16, seed=0), toy_prior(max_iterations=1, save_interval=1), work)
    out = tmp_path / f"out{it0}"
    export_compact(latest_checkpoint(work), out / "ckpt" / name, "resume", {"env": {"kind": name}})
    curve = [[it0 + i, 0.1 * i, 0.5, 0.2, 0.6, 0.4, 30.0, 1.0] for i in range(n)]
    write_json(out / f"row_{name}.json", {
        "date": "2026-12-20 17:00 UTC", "card": "NVIDIA H100 80GB HBM3", "stage": name, "store_name": name,
        "iteration_start": it0, "iteration_end": it0 + n - 1, "iterations_call": n, "iterations_cumulative": it0 + n,
        "env_steps_cumulative": env_steps, "env_steps_per_s": 20000.0,
        "first": {"mean_reward": curve[0][1], "style_reward": 0.5 - 0.01 * it0, "encoder_reward": 0.2},
        "last": {"mean_reward": curve[-1][1], "style_reward": 0.25, "encoder_reward": 0.3 + 0.01 * it0},
        "skill": {"hand_closure_rate": 0.25, "hand_closure_rate_open_hand": 0.0, "hand_disc_gap": 0.3,
                  # rows measured before the grasp probe's ceiling existed have no such key
                  **({"hand_closure_rate_reference_pose": 0.08} if it0 else {})},
        "curve_keys": ["it", "mean_reward", "style_reward", "encoder_reward", "disc_acc_demo", "disc_acc_policy",
                       "mean_episode_length", "value"], "curve": curve,
        "kernels": {"compiled_this_call": 3, "cached_before": 100}, "data_note": "smoke data"})
    return out


def test_ledger_record_and_report(tmp_path):
    from fullbody_grasp.pipeline.campaign import main, read_ledger

    store, rep = tmp_path / "store", tmp_path / "report"
    a = _fake_call(tmp_path, 0, 5, 1000)
    main(["record", "--from", str(a), "--store", str(store), "--report-dir", str(rep), "--device-s", "400",
          "--cold-start-s", "95", "--cold-start-how", "lease held_s before the call + in-call seconds"])
    b = _fake_call(tmp_path, 5, 4, 1800)
    main(["record", "--from", str(b), "--store", str(store), "--report-dir", str(rep), "--device-s", "300"])
    rows = read_ledger(store)["rows"]
    assert [r["iteration_start"] for r in rows] == [0, 5] and rows[0]["cold_start_s"] == 95.0
    # the store holds one checkpoint per stage, overwritten by the newer call
    assert sorted(p.name for p in store.iterdir()) == ["hand", "ledger.json"]
    assert read_meta(store / "hand")["mode"] == "resume"
    md = (rep / "report.md").read_text()
    assert md.count("| hand |") == 2 and "closure 0.25" in md and "1,800" in md and "| 95 |" in md
    row1, row2 = md.split("\n| 1 |")[1].split("\n")[0], md.split("\n| 2 |")[1].split("\n")[0]
    assert "(open hand 0.00), D gap 0.30" in row1 and "(open hand 0.00, reference pose 0.08), D gap 0.30" in row2
    # a prior's row shows its ASE rewards over the call (the hand prior has no task reward)
    assert "style 0.50 -> 0.25, encoder 0.20 -> 0.30 |" in md and "style 0.45 -> 0.25, encoder 0.20 -> 0.35 |" in md
    assert "task" not in md.split("| 1 |")[1].split("\n")[0]
    assert (rep / "ledger.png").stat().st_size > 1000
    main(["freeze", "--name", "hand", "--store", str(store)])
    assert read_meta(store / "hand")["mode"] == "frozen" and not (store / "hand" / "critic.pt").exists()
    assert read_meta(store / "hand")["env"] == {"kind": "hand"}
    with pytest.raises(FileNotFoundError, match="row_"):
        main(["record", "--from", str(tmp_path / "nothing"), "--store", str(store), "--report-dir", str(rep)])


def test_record_merges_the_kernels_each_call_compiled(tmp_path):
    """A call returns only what it compiled (a warm call: nothing); the store keeps the union."""
    import io
    import tarfile

    from fullbody_grasp.pipeline.campaign import GPU_CACHE, main, read_ledger

    def arc(folder, files):
        with tarfile.open(folder / "warpcache.tar.xz", "w:xz") as t:
            for n, b in files.items():
                i = tarfile.TarInfo(n)
                i.size = len(b)
                t.addfile(i, io.BytesIO(b))

    store, rep = tmp_path / "store", tmp_path / "report"
    a = _fake_call(tmp_path, 0, 5, 1000)
    arc(a, {"./1.19.0/m_a/m_a.sm90.cubin": b"A1", "./1.19.0/m_b/m_b.sm90.cubin": b"B1"})
    main(["record", "--from", str(a), "--store", str(store), "--report-dir", str(rep)])
    b = _fake_call(tmp_path, 5, 4, 1800)
    arc(b, {})                                                  # compiled nothing
    main(["record", "--from", str(b), "--store", str(store), "--report-dir", str(rep)])
    c = _fake_call(tmp_path, 9, 4, 1800)
    arc(c, {"./1.19.0/m_b/m_b.sm90.cubin": b"B2", "./1.19.0/m_c/m_c.sm90.cubin": b"C"})
    main(["record", "--from", str(c), "--store", str(store), "--report-dir", str(rep)])
    with tarfile.open(store / GPU_CACHE) as t:
        got = {m.name: t.extractfile(m).read() for m in t.getmembers()}
    assert got == {"1.19.0/m_a/m_a.sm90.cubin": b"A1", "1.19.0/m_b/m_b.sm90.cubin": b"B2",
                   "1.19.0/m_c/m_c.sm90.cubin": b"C"}
    rows = read_ledger(store)["rows"]
    assert [r["kernels"]["archive"]["returned"] for r in rows] == [2, 0, 2]
    assert [r["kernels"]["archive"]["stored"] for r in rows] == [2, 2, 3]


def test_a_call_ended_during_the_skill_evaluation_still_returns_what_it_trained(tmp_path, monkeypatch):
    """campaign.train writes the compact checkpoint, the row (skill "pending") and the kernels the call
    compiled to --out before it evaluates the skill: the device's time limit may end a call there, and
    what is under $OUT still comes back. The training and the evaluation are stand-ins (a toy run; an
    evaluation interrupted like a killed call); the export, the row, the kernel pack and the record are
    campaign's own."""
    import os
    import shutil
    import tarfile
    import time as _time

    from fullbody_grasp.pipeline import campaign, stage, training

    monkeypatch.setattr(stage, "REPO_ROOT", tmp_path)          # results/smoke under tmp_path
    cache = tmp_path / "kcache"
    old = cache / "1.19.0" / "wp_old_abc" / "wp_old_abc.sm90.cubin"
    old.parent.mkdir(parents=True)
    old.write_bytes(b"from an earlier period")
    marker = tmp_path / "t0"
    marker.touch()
    os.utime(old, (_time.time() - 60, _time.time() - 60))
    monkeypatch.setattr(campaign, "warp_cache_dir", lambda: cache)
    monkeypatch.setenv("FBG_KERNELS_SINCE", str(marker))

    total = {"it": 2}

    def compiled(work):
        new = cache / "1.19.0" / "wp_new_def" / "wp_new_def.sm90.cubin"   # compiled by this call
        new.parent.mkdir(parents=True, exist_ok=True)
        new.write_bytes(b"compiled now")
        (new.parent / "wp_new_def.cu").write_text("// source: not packed")

    fake_training = _toy_training(tmp_path, total, after=compiled)

    def killed(*a, **k):
        raise KeyboardInterrupt("the call's time limit")

    monkeypatch.setattr(training, "run_prior_training", fake_training)
    monkeypatch.setattr(campaign, "_skill", killed)
    out, store, rep = tmp_path / "out", tmp_path / "store", tmp_path / "report"
    args = ["train", "--stage", "hand", "--profile", "smoke", "--budget-s", "60", "--out", str(out),
            "--store", str(store)]
    with pytest.raises(KeyboardInterrupt):
        campaign.main(args)
    row = json.loads((out / "row_hand.json").read_text())
    assert row["skill_status"] == "pending" and row["skill"] == {} and row["iterations_call"] == 2
    assert read_meta(out / "ckpt" / "hand")["iteration"] == 1
    with tarfile.open(out / "warpcache.tar.xz") as t:
        assert [m.name for m in t.getmembers()] == ["1.19.0/wp_new_def/wp_new_def.sm90.cubin"]
    campaign.main(["record", "--from", str(out), "--store", str(store), "--report-dir", str(rep), "--device-s", "600"])
    assert "not measured (pending)" in (rep / "report.md").read_text()
    assert (store / "warpcache_gpu.tar.xz").is_file() and read_meta(store / "hand")["iteration"] == 1

    # the next call resumes from the store; its evaluation finishes: the row says measured
    monkeypatch.setattr(campaign, "_skill", lambda *a, **k: {"hand_closure_rate": 0.5})
    total["it"] = 4
    out2 = tmp_path / "out2"
    shutil.rmtree(tmp_path / "results" / "smoke" / "priors")       # a fresh machine
    campaign.main(args[:-4] + ["--out", str(out2), "--store", str(store)])
    row2 = json.loads((out2 / "row_hand.json").read_text())
    assert row2["skill_status"] == "measured" and row2["skill"] == {"hand_closure_rate": 0.5}
    assert row2["resumed_from_store_iteration"] == 1 and row2["eval_s"] is not None
    assert (row2["iteration_start"], row2["iteration_end"]) == (2, 3)


def test_hoi_stages_are_scored_on_the_tested_task(tmp_path, monkeypatch):
    """A hand-object stage's ledger row carries approach / manipulation success and TTR of the policy it
    trained, on the synthetic-goal test split (issue 22 §4), whichever HOI stage trained it; the report
    shows them. The evaluation itself (``eval.policy_eval.hoi_skill``, the evaluate stage's protocol)
    is a stand-in here; tests/eval covers the rollout and scoring."""
    import logging

    from fullbody_grasp.eval import policy_eval
    from fullbody_grasp.pipeline import campaign
    from fullbody_grasp.pipeline.stage import write_json

    seen = []

    def fake(cfg, root, policy_dir, split, log):
        seen.append((root, policy_dir, split))
        return {"hoi_approach_success": 0.4, "hoi_manipulation_success": 0.1, "hoi_ttr": 0.05, "hoi_clips": 7,
                "hoi_split": split}

    monkeypatch.setattr(policy_eval, "hoi_skill", fake)
    log = logging.getLogger("test")
    for st in ("hoi1", "hoi2"):
        got = campaign._skill(None, tmp_path / "res", st, tmp_path / st, "cpu", log)
        assert got["hoi_approach_success"] == 0.4
    assert seen == [(tmp_path / "res", tmp_path / "hoi1", "goal_test"), (tmp_path / "res", tmp_path / "hoi2", "goal_test")]
    assert campaign._skill(None, tmp_path, "fullbody", tmp_path, "cpu", log) == {}

    store, rep = tmp_path / "store", tmp_path / "report"
    out = _fake_call(tmp_path, 0, 3, 900, name="hoi_full_stage1")
    row = json.loads((out / "row_hoi_full_stage1.json").read_text())
    row.update(stage="hoi1", skill=fake(None, None, None, "goal_test", log), skill_status="measured")
    write_json(out / "row_hoi_full_stage1.json", row)
    campaign.main(["record", "--from", str(out), "--store", str(store), "--report-dir", str(rep)])
    md = (rep / "report.md").read_text()
    assert "approach 0.40, manipulation 0.10, TTR 0.05 (7 goal_test clips, stage-2 env)" in md


def test_campaign_next_follows_the_issues_order_and_targets(tmp_path):
    """`campaign next`: the hand prior until closure >= 0.8 or a plateau (rule declared in the module),
    then the body prior until >= 50 % within 20 cm and <= 20 % falls, then HOI stage 1 and 2; a prior
    left in resume mode is frozen before the stages after it."""
    from fullbody_grasp.pipeline import campaign

    store = tmp_path / "store"
    store.mkdir()

    def row(stage, cum, skill, finished=False):
        return {"stage": stage, "iterations_cumulative": cum, "skill": skill, "skill_status": "measured",
                "finished": finished}

    def plan(rows):
        (store / "ledger.json").write_text(json.dumps({"rows": rows}))
        return campaign.plan(store)

    assert plan([])["next"] == "hand"
    rising = [row("hand", 500 * k, {"hand_closure_rate": 0.1 * k}) for k in range(1, 7)]   # 0.1 .. 0.6
    assert plan(rising)["next"] == "hand"
    assert plan(rising)["status"][0]["why"] == "closure 0.60 (target 0.8)"
    # a row that measured the grasp probe's own ceiling shows it beside the target (the target stays)
    ceil = rising + [row("hand", 3100, {"hand_closure_rate": 0.0, "hand_closure_rate_reference_pose": 0.08})]
    assert plan(ceil)["status"][0]["why"] == "closure 0.00 (target 0.8; the probe's reference-pose ceiling 0.08)"
    flat = rising + [row("hand", 3500, {"hand_closure_rate": 0.61}), row("hand", 4000, {"hand_closure_rate": 0.6})]
    p = plan(flat)
    assert p["next"] == "body" and "plateau" in p["status"][0]["why"]
    # the same flat tail before PLATEAU_MIN_ITERATIONS is no plateau
    assert campaign.plateau([row("hand", 100 * k, {"hand_closure_rate": 0.3}) for k in range(1, 15)],
                            "hand_closure_rate") is None
    (store / "hand").mkdir()
    (store / "hand" / "meta.json").write_text(json.dumps({"mode": "resume"}))
    target = [row("hand", 800, {"hand_closure_rate": 0.85})]
    p = plan(target + [row("body", 600, {"body_within_20cm": 0.7, "body_fall_rate": 0.3})])
    assert p["next"] == "body" and p["steps"][0].endswith("freeze --name hand")
    assert "body_prior.max_iterations=40000" in p["steps"][-1]
    body_ok = [row("body", 900, {"body_within_20cm": 0.55, "body_fall_rate": 0.15})]
    assert plan(target + body_ok)["next"] == "hoi1"
    assert plan(target + body_ok + [row("hoi1", 95000, {"hoi_approach_success": 0.2}, finished=True)])["next"] == "hoi2"
    done = plan(target + body_ok + [row("hoi1", 95000, {}, True), row("hoi2", 190000, {}, True)])
    assert done["next"] == "evaluate" and "eval/full/goal_test" in done["steps"][-1]
    # HOI stage 1 ends on the plateau rule of approach success (declared before any HOI row) ...
    s1 = [row("hoi1", 500 * k, {"hoi_approach_success": min(0.1 * k, 0.3)}) for k in range(1, 8)]
    assert plan(target + body_ok + s1[:4])["next"] == "hoi1"
    p = plan(target + body_ok + s1)
    assert p["next"] == "hoi2" and "plateau" in p["status"][2]["why"]
    # ... stage 2 on it too, or when approach success reaches the target: then the evaluation of `full`
    assert plan(target + body_ok + s1 + [row("hoi2", 600, {"hoi_approach_success": 0.4})])["next"] == "hoi2"
    assert plan(target + body_ok + s1 + [row("hoi2", 900, {"hoi_approach_success": 0.5})])["next"] == "evaluate"
    # stage 1's approach success reaching the target does not skip stage 2 (the target is after stage 2)
    assert plan(target + body_ok + [row("hoi1", 800, {"hoi_approach_success": 0.9})])["next"] == "hoi1"


def test_a_warm_call_with_another_set_resumes_the_work_folder_instead_of_starting_over(tmp_path, monkeypatch):
    """The second call on a warm machine finds the first one's work folder (full state, Adam moments
    included) and resumes from it. Called with another ``--set`` (a lever, a scale), the work folder's
    config.yaml differs from the run's, and the stage's ``prepare_work`` deletes such a folder: the call
    would train from iteration 0 and its checkpoint would replace the store's. ``campaign.train`` adopts
    the new config for the work folder (as the store's import does) and the row lists the changed keys.
    The training is a stand-in that keeps the real stage's ``prepare_work`` (a toy run)."""
    import logging
    import time as _time

    import yaml

    from fullbody_grasp.config import to_dict
    from fullbody_grasp.pipeline import campaign, stage, training

    monkeypatch.setattr(stage, "REPO_ROOT", tmp_path)          # results/smoke under tmp_path
    monkeypatch.setattr(campaign, "REPORT", tmp_path / "report")   # never the committed report, whatever the store
    monkeypatch.setattr(campaign, "_skill", lambda *a, **k: {"hand_closure_rate": 0.0})
    total = {"it": 2}

    def fake_training(name, kind, argv):
        work = tmp_path / "results" / "smoke" / "priors" / f".{kind}.work"
        sets = [a[len("--set="):] for a in argv if a.startswith("--set=")]
        resolved = to_dict(load_config("smoke", None, sets))       # what the stage resolves from its argv
        training.prepare_work(work, resolved, logging.getLogger("test"))
        t0 = _time.time()
        torch.manual_seed(0)
        start = training.start_iteration(work)
        r = train_ase(CircleToyEnv(num_envs=16, seed=0), toy_prior(max_iterations=total["it"], save_interval=1), work)
        (work / "config.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))   # as the stage leaves it
        training.write_progress(work, r, start, total["it"], 16 * 24, t0, t0)

    monkeypatch.setattr(training, "run_prior_training", fake_training)
    store = tmp_path / "store"
    base = ["train", "--stage", "hand", "--profile", "smoke", "--budget-s", "60", "--store", str(store),
            "--store-in-place"]
    campaign.main(base + ["--out", str(tmp_path / "out1")])
    assert read_meta(store / "hand")["iteration"] == 1
    total["it"] = 4
    campaign.main(base + ["--out", str(tmp_path / "out2"), "--set", "hand_prior.ppo.fused_adam=true"])
    row = json.loads((tmp_path / "out2" / "row_hand.json").read_text())
    assert (row["iteration_start"], row["iteration_end"]) == (2, 3), "the work folder was started over"
    assert row["resumed_from_store_iteration"] is None and row["config_changes"] == ["hand_prior.ppo"]
    work = tmp_path / "results" / "smoke" / "priors" / ".hand.work"
    assert yaml.safe_load((work / "config.yaml").read_text())["hand_prior"]["ppo"]["fused_adam"] is True
    assert read_meta(store / "hand")["iteration"] == 3
    assert campaign.adopt_config(work, yaml.safe_load((work / "config.yaml").read_text())) == []
    assert (store / "report" / "report.md").is_file()    # --store-in-place renders a tmp store's report beside it
    assert not (tmp_path / "report").exists()


def test_new_training_data_starts_a_new_run_instead_of_resuming_across_it(tmp_path, monkeypatch):
    """A store checkpoint resumes only on the data it was trained on (``data_id``: the md5 of the
    training references). On other data ``campaign.train`` stops and names ``--new-run``; with it the stage
    starts from scratch as run 2 (counters from zero), the store holds run 2, and the warm call after
    resumes run 2; ``next`` reads the latest run. Training is a toy stand-in, the rest is campaign's own."""
    from fullbody_grasp.pipeline import campaign, stage, training

    monkeypatch.setattr(stage, "REPO_ROOT", tmp_path)
    monkeypatch.setattr(campaign, "REPORT", tmp_path / "report")
    monkeypatch.setattr(campaign, "_skill", lambda *a, **k: {"hand_closure_rate": 0.0})
    total = {"it": 2}
    monkeypatch.setattr(training, "run_prior_training", _toy_training(tmp_path, total))
    refs = tmp_path / "results" / "smoke" / "preprocessed" / "train.npz"
    refs.parent.mkdir(parents=True)
    refs.write_bytes(b"references of data A")
    store = tmp_path / "store"
    base = ["train", "--stage", "hand", "--profile", "smoke", "--budget-s", "60", "--store", str(store),
            "--store-in-place"]
    campaign.main(base + ["--out", str(tmp_path / "o1")])
    meta1 = read_meta(store / "hand")
    assert meta1["run"] == 1 and meta1["iteration"] == 1
    md5_a = meta1["data_id"]["train_md5"]

    refs.write_bytes(b"references of data B")          # new data (e.g. the gpu profile's instead of smoke's)
    total["it"] = 4
    with pytest.raises(SystemExit, match="add --new-run") as e:
        campaign.main(base + ["--out", str(tmp_path / "o2")])
    assert "run 2" in str(e.value) and md5_a in str(e.value)
    assert read_meta(store / "hand")["iteration"] == 1 and not (tmp_path / "o2" / "row_hand.json").exists()

    total["it"] = 2
    campaign.main(base + ["--out", str(tmp_path / "o3"), "--new-run"])
    row = json.loads((tmp_path / "o3" / "row_hand.json").read_text())
    assert row["run"] == 2 and (row["iteration_start"], row["iteration_end"]) == (0, 1)
    assert row["iterations_cumulative"] == 2 and row["env_steps_cumulative"] == row["env_steps_call"]
    assert row["resumed_from_store_iteration"] is None and row["data_id"]["train_md5"] != md5_a
    assert read_meta(store / "hand")["run"] == 2
    with pytest.raises(SystemExit, match="drop --new-run"):
        campaign.main(base + ["--out", str(tmp_path / "o4"), "--new-run"])

    total["it"] = 4
    campaign.main(base + ["--out", str(tmp_path / "o5")])           # the warm call after: resumes run 2
    row = json.loads((tmp_path / "o5" / "row_hand.json").read_text())
    assert row["run"] == 2 and (row["iteration_start"], row["iteration_end"]) == (2, 3)
    hand = campaign.plan(store)["status"][0]
    assert hand["run"] == 2 and hand["calls"] == 2 and hand["iterations"] == 4
    md = (store / "report" / "report.md").read_text()
    assert "| hand | 1 |" in md and "| hand | 2 |" in md


def test_checkpoints_from_before_data_ids_name_their_profile():
    from fullbody_grasp.pipeline import campaign

    old = {"data_note": "results/gpu data = results/smoke's dataset, preprocessed, objects, humanoid (...)"}
    assert campaign.stored_data_id(old) == {"profile": "smoke", "train_md5": None}
    assert campaign.same_data(campaign.stored_data_id(old), {"profile": "smoke", "train_md5": "abc"})
    assert not campaign.same_data(campaign.stored_data_id(old), {"profile": "gpu", "train_md5": "abc"})
    assert not campaign.same_data({"profile": "gpu", "train_md5": "abc"}, {"profile": "gpu", "train_md5": "abd"})
    # a user's own build of the same profile (no pack manifest: profile None) has the same references
    assert campaign.same_data({"profile": "gpu", "train_md5": "abc"}, {"profile": None, "train_md5": "abc"})


def test_campaign_next_starts_the_next_run_when_the_carried_data_changed(tmp_path):
    """`campaign next --results DIR`: when the stage's stored checkpoint was trained on other references than
    DIR's train.npz, the printed command carries --new-run (which `campaign train` demands then) and the
    status says which run comes next; on the same data, or without DIR, it does not."""
    import hashlib

    from fullbody_grasp.pipeline import campaign

    store, res = tmp_path / "store", tmp_path / "results" / "gpu"
    (store / "hand").mkdir(parents=True)
    (res / "preprocessed").mkdir(parents=True)
    old = hashlib.md5(b"old references").hexdigest()[:12]
    (store / "hand" / "meta.json").write_text(json.dumps({"mode": "resume",
                                                          "data_id": {"profile": "gpu", "train_md5": old}}))
    (store / "ledger.json").write_text(json.dumps({"rows": [
        {"stage": "hand", "run": 2, "iterations_cumulative": 866, "skill": {"hand_closure_rate": 0.0},
         "skill_status": "measured"}]}))
    (res / "preprocessed" / "train.npz").write_bytes(b"new references")
    p = campaign.plan(store, res)
    assert p["next"] == "hand" and "--new-run" in p["steps"][-1]
    assert "starts run 3" in p["status"][0]["why"] and old in p["status"][0]["why"]
    assert "--new-run" not in campaign.plan(store)["steps"][-1]
    (res / "preprocessed" / "train.npz").write_bytes(b"old references")
    assert "--new-run" not in campaign.plan(store, res)["steps"][-1]


def test_hoi_stage2_starts_from_the_stores_stage1_checkpoint_on_a_fresh_machine(tmp_path):
    """HOI stage 2 needs stage 1's policy.pt. On a fresh machine, or when the campaign ended stage 1 by
    its plateau rule (no final folder anywhere), it is rebuilt from the store's stage-1 compact
    checkpoint: actor and critic as stored, its iteration; a local one (stage 1 ended on this machine)
    is used as it is; a frozen stage 1 (no critic) or none at all is refused, naming the fix. A stored
    stage 2 that began from another stage-1 iteration is not resumed."""
    from fullbody_grasp.pipeline.campaign import check_stage2_init, stage1_policy
    from fullbody_grasp.rl.compact import full_state

    store, res = tmp_path / "store", tmp_path / "res"
    with pytest.raises(FileNotFoundError, match="campaign train --stage hoi1"):
        stage1_policy(store, res, "full")
    torch.manual_seed(0)
    train_ase(CircleToyEnv(num_envs=16, seed=0), toy_prior(max_iterations=3, save_interval=1), tmp_path / "w1")
    ck = latest_checkpoint(tmp_path / "w1")
    export_compact(ck, store / "hoi_full_stage1", "resume", {"run": 2})
    policy, init = stage1_policy(store, res, "full")
    assert policy == res / "hoi" / "full" / "stage1" / "policy.pt"
    assert init == {"store_name": "hoi_full_stage1", "iteration": 2, "run": 2}
    p = torch.load(policy, weights_only=False)
    stored = full_state(torch.load(store / "hoi_full_stage1" / "actor.pt", weights_only=True))
    assert set(p) >= {"actor_state_dict", "critic_state_dict", "iter"} and "optimizer_state_dict" not in p
    assert all(torch.equal(p["actor_state_dict"][k], v) for k, v in stored.items())
    # a local policy.pt (stage 1 ended here) is the one used: not rebuilt
    mtime = policy.stat().st_mtime_ns
    assert stage1_policy(store, res, "full")[0].stat().st_mtime_ns == mtime
    # stage 2 resumes only from the stage-1 iteration it began with
    check_stage2_init({"iteration": 40, "init": dict(init)}, init, store)
    check_stage2_init({"iteration": 40}, init, store)          # a stage 2 stored before stages recorded it
    with pytest.raises(SystemExit, match="iteration 1 \\(run 2\\); the stage-1 policy now is iteration 2"):
        check_stage2_init({"iteration": 40, "store_name": "hoi_full_stage2", "init": {**init, "iteration": 1}},
                          init, store)
    policy.unlink()
    export_compact(ck, store / "hoi_full_stage1", "frozen", {})
    with pytest.raises(ValueError, match="no critic"):
        stage1_policy(store, res, "full")


def test_a_store_other_than_the_committed_one_renders_its_report_beside_it(tmp_path):
    """A rehearsal's or a user's own store must not overwrite the campaign's committed report."""
    from fullbody_grasp.pipeline.campaign import REPORT, STORE, main, report_dir_for

    assert report_dir_for(STORE) == REPORT and report_dir_for(tmp_path / "s", str(tmp_path / "r")) == tmp_path / "r"
    before = (REPORT / "report.md").stat().st_mtime_ns if (REPORT / "report.md").is_file() else None
    store = tmp_path / "store"
    main(["record", "--from", str(_fake_call(tmp_path, 0, 3, 500)), "--store", str(store), "--device-s", "10"])
    main(["attempt", "--store", str(store), "--what", "refused", "--device-s", "15"])
    md = (store / "report" / "report.md").read_text()
    assert "| hand |" in md and "refused" in md
    after = (REPORT / "report.md").stat().st_mtime_ns if (REPORT / "report.md").is_file() else None
    assert after == before
