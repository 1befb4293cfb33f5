#!/usr/bin/env python
"""Contact-settings sweep of the simulator benchmark (issue 19): what each MuJoCo contact/solver
setting costs, in one run on one device.

    PYTHONPATH=src python stages/bench_contacts.py --device cuda --worlds 4096 8192 --out-dir results/gpu/contacts
    PYTHONPATH=src python stages/bench_contacts.py --device cpu --worlds 16 --steps 10 --sets baseline pyr_imp1

Each named setting is a set of ``sim.*`` overrides applied to the profile's config; for each
setting and world count it runs ``fullbody_grasp.sim.bench.measure`` (``Scene.step`` vs the raw
solver of the same model, same states) and records env/raw policy-steps/s, worlds whose contact
buffers overflowed, NaN resets, and worlds that reached a solver / line-search iteration cap in
the timed steps. Results go to ``<out-dir>/contacts.json`` after every measurement (a run cut by
a time limit keeps what it measured) and a Markdown table ``<out-dir>/contacts.md``.
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import datetime as _dt
import json
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

# name -> sim overrides (the profile's values for everything not named). The "issue 25" rows below
# are the GPU table's: one lever at a time against the baseline, then the combinations. A value
# "@peak" is sized at run time from the measured contact peak (``--peak``; see ``peak_overrides``).
SETTINGS = {
    "baseline": {},
    "ell_imp1": {"impratio": 1.0},
    "pyr_imp10": {"cone": "pyramidal"},
    "pyr_imp1": {"cone": "pyramidal", "impratio": 1.0},
    "ell_imp10_tol1e-6": {"tolerance": 1e-6},
    "pyr_imp1_tol1e-6": {"cone": "pyramidal", "impratio": 1.0, "tolerance": 1e-6},
    "ell_imp10_noself": {"body_self_collision": False},
    "pyr_imp1_noself": {"cone": "pyramidal", "impratio": 1.0, "body_self_collision": False},
    "ell_imp10_tol1e-6_noself": {"tolerance": 1e-6, "body_self_collision": False},
    "pyr_imp1_tol1e-6_noself": {"cone": "pyramidal", "impratio": 1.0, "tolerance": 1e-6,
                                "body_self_collision": False},
    "ell_imp10_it10": {"solver_iterations": 10},
    "pyr_imp1_mu1.5": {"cone": "pyramidal", "impratio": 1.0, "friction": 1.5},
    "pyr_imp1_it50": {"cone": "pyramidal", "impratio": 1.0, "solver_iterations": 50},
    "ell_imp3": {"impratio": 3.0},
    "ell_imp10_ls5": {"ls_iterations": 5},
    "ell_imp10_ncon160": {"nconmax": 160},
    "ell_imp10_ncon128_noself": {"nconmax": 128, "body_self_collision": False},
    "pyr_imp1_ncon128_noself": {"cone": "pyramidal", "impratio": 1.0, "nconmax": 128, "body_self_collision": False},
    # --- issue 25: elliptic + impratio 10 (the only cone that holds a grasp, docs/performance.md) ---
    "tol1e-4": {"tolerance": 1e-4},
    "tol1e-5": {"tolerance": 1e-5},
    "tol1e-6": {"tolerance": 1e-6},
    "it10": {"solver_iterations": 10},
    "it30": {"solver_iterations": 30},
    "ls3": {"ls_iterations": 3},
    "ls5": {"ls_iterations": 5},
    "ls20": {"ls_iterations": 20},
    "lstol0.1": {"ls_tolerance": 0.1},
    "noself": {"body_self_collision": False},
    "ncon_peak": {"nconmax": "@peak", "njmax": "@peak", "njmax_rows_per_contact": 0},
    "hull32": {"max_hull_vertices": 32},
    "hull16": {"max_hull_vertices": 16},
    "margin1mm": {"contact_margin": 0.001},
    "margin1mm_nomulticcd": {"contact_margin": 0.001, "enable_multiccd": False},
    "nomulticcd": {"enable_multiccd": False},
    "tol1e-5_noself_ncon_peak": {"tolerance": 1e-5, "body_self_collision": False, "nconmax": "@peak",
                                 "njmax": "@peak", "njmax_rows_per_contact": 0},
    "tol1e-5_noself_ncon_peak_hull32": {"tolerance": 1e-5, "body_self_collision": False, "nconmax": "@peak",
                                        "njmax": "@peak", "njmax_rows_per_contact": 0, "max_hull_vertices": 32},
    "tol1e-6_noself_ncon_peak_hull32_ls5": {"tolerance": 1e-6, "body_self_collision": False, "nconmax": "@peak",
                                            "njmax": "@peak", "njmax_rows_per_contact": 0, "max_hull_vertices": 32,
                                            "ls_iterations": 5},
}
# the issue-25 table: what ``--sets issue25`` runs (in this order). margin1mm is a control: newton
# zeroes every MuJoCo geom margin when box geoms exist and nativeccd (MuJoCo's default) or multiccd
# is on (newton #2106, SolverMuJoCo._zero_margins_for_native_ccd), so it must equal the baseline.
ISSUE25 = ["baseline", "tol1e-4", "tol1e-5", "tol1e-6", "it10", "it30", "ls3", "ls5", "ls20", "lstol0.1", "noself",
           "ncon_peak", "hull32", "hull16", "margin1mm", "nomulticcd",
           "tol1e-5_noself_ncon_peak", "tol1e-5_noself_ncon_peak_hull32", "tol1e-6_noself_ncon_peak_hull32_ls5"]
PEAK_HEADROOM = 1.25   # buffers sized at 1.25 x the measured per-world peak (rounded up to 8)


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench_contacts.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="gpu", help="config profile (default gpu)")
    p.add_argument("--device", default="cuda", help="cpu | cuda | cuda:N")
    p.add_argument("--worlds", type=int, nargs="+", default=[4096], help="world counts")
    p.add_argument("--steps", type=int, default=None, help="timed policy steps (default 100 on CUDA, 10 on CPU)")
    p.add_argument("--warmup", type=int, default=None, help="untimed policy steps (default 20 / 3)")
    p.add_argument("--sets", nargs="+", default=list(SETTINGS), choices=list(SETTINGS) + ["issue25"], metavar="SET",
                   help="settings to run, in this order (default: all; 'issue25' = the issue-25 table's rows)")
    p.add_argument("--humanoid", default=None,
                   help="humanoid folder (default results/<profile>/humanoid; else one is built from the "
                        "synthetic SMPL-X model, which the output says)")
    p.add_argument("--object", default=None, help="object folder (default results/<profile>/objects/<first>)")
    p.add_argument("--grasp", action="store_true",
                   help="only the grasp rigs (no timing): the cylinder hold (and the finger press where "
                        "sim.grasp_rig has one) under each setting")
    p.add_argument("--rig", action="store_true",
                   help="with the timing rows: also run the grasp rigs under each setting on the same device")
    p.add_argument("--hold-s", type=float, default=6.0, help="cylinder hold duration in s (default 6)")
    p.add_argument("--peak", action="store_true",
                   help="measure the per-world contact / constraint peak first (humanoid falling under random "
                        "actions; right hand closing on the object pinned in it) and size the '@peak' rows from it")
    p.add_argument("--peak-only", action="store_true", help="only the peak measurement (then exit)")
    p.add_argument("--peak-worlds", type=int, default=None, help="worlds of the peak run (default: the first --worlds)")
    p.add_argument("--peak-s", type=float, default=3.0, help="simulated seconds per peak scenario (default 3)")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows already in <out-dir>/contacts.json and run only the missing ones "
                        "(a time-limited call can be repeated until the table is complete)")
    p.add_argument("--budget-s", type=float, default=None,
                   help="start no new row after this many seconds (with --resume, the same command run again "
                        "continues; the exit message says how many rows are left)")
    p.add_argument("--out-dir", default=str(ROOT / "results" / "contacts"), help="where contacts.json/.md go")
    return p


def with_sim(cfg, overrides: dict, peak: dict | None = None):
    c = copy.deepcopy(cfg)
    for k, v in overrides.items():
        if not hasattr(c.sim, k):
            raise KeyError(f"unknown sim key '{k}' in a bench_contacts setting (see configs/base.yaml, sim:)")
        if v == "@peak":
            if not peak or k not in peak:
                raise ValueError(f"setting needs sim.{k} sized from the contact peak: run with --peak")
            v = peak[k]
        setattr(c.sim, k, type(getattr(c.sim, k))(v))
    return c


def peak_overrides(peak: dict) -> dict:
    """``nconmax`` / ``njmax`` from the measured per-world peaks x PEAK_HEADROOM, rounded up to 8."""
    up = lambda x: int(8 * math.ceil(PEAK_HEADROOM * x / 8))  # noqa: E731
    return {"nconmax": max(8, up(peak["contacts_per_world_max"])), "njmax": max(8, up(peak["efc_rows_per_world_max"]))}


def _per_world_counts(sc):
    """(contacts per world, constraint rows per world) of the last substep, numpy (W,)."""
    import numpy as np

    d = sc.solver.mjw_data
    n = int(d.nacon.numpy()[0])
    wid = d.contact.worldid.numpy()[:n]
    con = np.bincount(wid[wid >= 0], minlength=sc.W)[:sc.W]
    return con, d.nefc.numpy().reshape(-1)[:sc.W].copy()


def contact_peak(cfg, hum, obj, worlds: int, device: str, seconds: float, log) -> dict:
    """Per-world peak of MuJoCo contacts and constraint rows, sampled after every policy step, in
    two scenarios on the full scene: ``fallen`` (reset to the default pose, random actions of 0.5
    std, as stages/bench.py: the humanoid falls and lies on the ground) and ``hand_closed`` (the object pinned at
    the centre of the right-hand finger bodies, every finger hinge driven to its upper limit). The
    buffers are sized generously for the run (nconmax 512, njmax 4096) so nothing is dropped."""
    import numpy as np
    import torch

    from fullbody_grasp.sim import Scene

    c = with_sim(cfg, {"nconmax": 512, "njmax": 4096})
    sc = Scene(c, hum, obj, worlds, device)
    n_steps = max(1, int(round(seconds * cfg.sim.policy_hz)))
    gen = torch.Generator(device=sc.device).manual_seed(cfg.run.seed)
    out = {"worlds": worlds, "policy_steps_per_scenario": n_steps, "sampled": "after each policy step (last substep)",
           "buffers_during_peak_run": {"nconmax": sc.nconmax, "njmax": sc.njmax}, "scenarios": {}}

    def run(name, act_fn):
        nan0 = sc.nan_count
        cmax = np.zeros(sc.W, np.int64)
        emax = np.zeros(sc.W, np.int64)
        total = 0
        for i in range(n_steps):
            sc.step(act_fn(i))
            con, efc = _per_world_counts(sc)
            cmax, emax = np.maximum(cmax, con), np.maximum(emax, efc)
            total = max(total, int(con.sum()))
        ovf = sc.check_overflow(clear=True)
        out["scenarios"][name] = {"contacts_per_world_max": int(cmax.max()), "contacts_per_world_p99": float(np.percentile(cmax, 99)),
                                  "efc_rows_per_world_max": int(emax.max()), "efc_rows_per_world_p99": float(np.percentile(emax, 99)),
                                  "contacts_all_worlds_max_over_worlds": round(total / sc.W, 2),
                                  "overflow_worlds": ovf, "nan_resets": sc.nan_count - nan0}
        log.info("contact peak %s: %s", name, out["scenarios"][name])

    sc.reset()
    run("fallen", lambda i: 0.1 * torch.randn(sc.W, sc.num_actions, device=sc.device, generator=gen))

    # the hand closed on the object: object pinned among the finger bodies, fingers at their upper limits
    from fullbody_grasp.sim.grasp_rig import hinge_names

    hinges = hinge_names(sc.dof_names)
    summary = json.loads((Path(hum) / "summary.json").read_text()) if (Path(hum) / "summary.json").exists() else {}
    limits = summary.get("limits", {})
    fingers = ("thumb", "index", "middle", "ring", "pinky")
    close = torch.zeros(sc.num_actions, device=sc.device)
    for i, h in enumerate(hinges):
        digit = h.rsplit("_", 1)[0].removeprefix("right_").rstrip("0123456789")
        if digit in fingers:
            close[i] = float(limits[h][1]) if h in limits else 1.2
    sc.reset()
    names = sc.body_names
    fb = [names.index(n) for n in names if n.startswith("right_") and
          n.removeprefix("right_").rstrip("0123456789") in fingers]
    if not fb:
        raise ValueError(f"{hum}: no right-hand finger bodies (right_<thumb|index|...>N) for the hand_closed peak")
    centre = sc.state()["body_pos"][:, fb].mean(1)
    pose = torch.cat([centre, torch.tensor([[0.0, 0.0, 0.0, 1.0]], device=sc.device).expand(sc.W, 4)], 1)
    sc.reset(object_pose=pose)
    sc.set_object_pinned(True)
    run("hand_closed", lambda i: (close - sc.state()["joint_q"]) / sc.k_s)
    sc.set_object_pinned(False)
    sc_all = out["scenarios"].values()
    out["contacts_per_world_max"] = max(s["contacts_per_world_max"] for s in sc_all)
    out["efc_rows_per_world_max"] = max(s["efc_rows_per_world_max"] for s in sc_all)
    out["sized"] = peak_overrides(out)
    out["sized"]["note"] = (f"{PEAK_HEADROOM} x the per-world peak, rounded up to 8 (MuJoCo Warp pools nconmax x "
                            "worlds contacts; njmax is per world); the '@peak' rows set sim.njmax_rows_per_contact 0 "
                            "so that njmax is used as sized")
    return out


def table(rows: list) -> str:
    head = ("| setting | worlds | raw steps/s | Scene.step steps/s | ratio | converged | iter-cap worlds (solver / ls) "
            "| overflow worlds | NaN resets | contacts/world | nconmax / njmax |\n|---|---|---|---|---|---|---|---|---|---|---|\n")
    out = []
    for r in rows:
        b = r.get("accuracy_limit_worlds_by_kind", {})
        cpw = r.get("contacts_per_world_last_step")
        cs = r.get("converged_share")
        out.append(f"| {r['setting']} | {r['worlds']} | {r['raw_steps_per_s']:.0f} | {r['env_steps_per_s']:.0f} | "
                   f"{r['ratio_env_to_raw']:.3f} | {'' if cs is None else f'{cs:.3f}'} | "
                   f"{b.get('ITERATIONS', '?')} / {b.get('LS_ITERATIONS', '?')} | "
                   f"{r['overflow_worlds']} | {r['nan_resets']} | {'' if cpw is None else f'{cpw:.1f}'} | "
                   f"{r.get('nconmax', '?')} / {r.get('njmax', '?')} |")
    return head + "\n".join(out) + "\n"


def rig_table(rows: list) -> str:
    head = ("| setting | device | held max move 2 s (mm) | held max move (mm, whole hold) | creep 0-end / 2 s-end (mm/s) | open-hand drop (m) "
            "| press: box speed (m/s) | press: box moved (mm) | NaN |\n|---|---|---|---|---|---|---|---|---|\n")
    out = []
    for r in rows:
        h, p = r.get("hold", {}), r.get("press", {})
        f = lambda d, k, m=1.0: ("" if not isinstance(d.get(k), (int, float)) else f"{m * d[k]:.1f}")  # noqa: E731
        out.append(f"| {r['setting']} | {r['device']} | {f(h, 'max_displacement_2s_m', 1e3)} | "
                   f"{f(h, 'max_displacement_m', 1e3)} | {f(h, 'creep_mm_per_s')} / {f(h, 'creep_after_2s_mm_per_s')} | "
                   f"{'' if 'open_hand_drop_m' not in h else format(h['open_hand_drop_m'], '.3f')} | "
                   f"{p.get('box_speed_max_m_s', p.get('status', ''))} | {f(p, 'box_displacement_m', 1e3)} | "
                   f"{h.get('nan_resets', '')} |")
    return head + "\n".join(out) + "\n"


@contextlib.contextmanager
def _rig_on(device: str, hold_steps: int):
    """Run sim.grasp_rig's rigs on ``device`` for ``hold_steps`` free steps without editing them:
    the rig builds its Scene on the CPU with HOLD_STEPS free steps, so for the call its module's
    HOLD_STEPS and the Scene class it imports (sim.scene.Scene) are swapped for ones that do this.
    (Once grasp_rig takes device / duration arguments, pass them instead: see ``rig_rows``.)"""
    from fullbody_grasp.sim import grasp_rig, scene as scene_mod

    orig_scene, orig_hold = scene_mod.Scene, grasp_rig.HOLD_STEPS

    class _OnDevice(orig_scene):
        def __init__(self, cfg, hum, obj, n, _device="cpu", **kw):
            super().__init__(cfg, hum, obj, n, device, **kw)

    scene_mod.Scene, grasp_rig.HOLD_STEPS = _OnDevice, hold_steps
    try:
        yield grasp_rig
    finally:
        scene_mod.Scene, grasp_rig.HOLD_STEPS = orig_scene, orig_hold


def rig_rows_one(cfg, name: str, device: str, hold_s: float, workdir: Path) -> dict:
    """The grasp rigs of sim.grasp_rig under one setting on ``device``: the cylinder hold over
    ``hold_s`` seconds (max displacement of the held cylinder at 2 s and over the hold, creep rate
    = final displacement / hold time, the open-hand control's drop), and the finger press starting
    in contact (``press_in_contact``; issue 24's rig)."""
    import inspect

    hz = cfg.sim.policy_hz
    hold_steps = int(round(hold_s * hz))
    row = {"setting": name, "device": device, "hold_s": hold_s}
    t0 = time.perf_counter()
    with _rig_on(device, hold_steps) as rig:
        g = rig.cylinder_hold(cfg, workdir / "hold", hold_steps=hold_steps)
        disp = (g["traj"][:, 0] - g["p0"][0]).norm(dim=1).cpu()
        n2 = min(len(disp), 2 * hz)
        f = g["f_hand"][0].cpu()
        row["hold"] = {"max_displacement_2s_m": round(float(disp[:n2].max()), 5),
                       "max_displacement_m": round(float(disp.max()), 5),
                       "final_displacement_m": round(float(disp[-1]), 5),
                       "creep_mm_per_s": round(1e3 * float(disp[-1]) / (len(disp) / hz), 3),
                       # the rate once settled: from 2 s to the end of the hold
                       "creep_after_2s_mm_per_s": (round(1e3 * float(disp[-1] - disp[n2 - 1]) / ((len(disp) - n2) / hz), 3)
                                                   if len(disp) > n2 else None),
                       "open_hand_drop_m": round(float(g["p0"][1, 2] - g["traj"][-1, 1, 2]), 4),
                       "hand_bodies_in_contact": int((f.norm(dim=1) > 1e-3).sum()), "nan_resets": g["nan"],
                       "free_steps": len(disp)}
        if len(disp) != hold_steps:     # grasp_rig changed how it sets its duration: say so, do not mislabel
            row["hold"]["warning"] = (f"the rig ran {len(disp)} free steps, {hold_steps} asked: sim.grasp_rig no longer "
                                      "reads HOLD_STEPS; update stages/bench_contacts.py _rig_on")
        if isinstance(g.get("creep"), dict):   # the rig's own creep statistics (sim.grasp_rig.creep_stats)
            row["hold"]["creep_stats"] = {k: v for k, v in g["creep"].items() if isinstance(v, (int, float, str))}
        press = getattr(rig, "press_in_contact", None)
        if press is None:
            row["press"] = {"status": "not run: sim.grasp_rig has no press_in_contact (the contact-start press rig of issue 24)"}
        else:
            kw = {"device": device} if "device" in inspect.signature(press).parameters else {}
            r = press(cfg, workdir / "press", **kw)
            row["press"] = {k: (round(float(v), 5) if isinstance(v, (int, float)) else v)
                            for k, v in r.items() if isinstance(v, (int, float, str, bool))}
    row["wall_s"] = round(time.perf_counter() - t0, 1)
    return row


def main(argv=None) -> None:
    import os

    import torch

    from fullbody_grasp.sim.bench import bench_assets, device_name, measure
    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger

    torch.set_num_threads(max(1, min(os.cpu_count() or 1, 16)))
    log = get_logger("bench_contacts")
    args = _parser().parse_args(argv)
    sets = [x for s in args.sets for x in (ISSUE25 if s == "issue25" else [s])]
    cfg = load_config(args.profile)
    cuda = args.device.startswith("cuda")
    steps = args.steps or (100 if cuda else 10)
    warmup = args.warmup if args.warmup is not None else (20 if cuda else 3)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if args.grasp:
        rows = []
        with tempfile.TemporaryDirectory() as td:
            for name in sets:
                rows.append(rig_rows_one(with_sim(cfg, {k: v for k, v in SETTINGS[name].items() if v != "@peak"}),
                                         name, args.device, args.hold_s, Path(td) / name))
                log.info("grasp rigs %s: %s", name, rows[-1])
                (out / "grasp.json").write_text(json.dumps({
                    "rig": f"sim.grasp_rig (hand-only scene, cylinder r 2 cm x 13 cm, {args.hold_s} s hold)",
                    "profile": cfg.profile, "data": "synthetic SMPL-X model written by the rig (no dataset)",
                    "device": args.device, "machine": device_name(args.device),
                    "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                    "settings": {k: SETTINGS[k] for k in sets}, "results": rows}, indent=2) + "\n")
        print(rig_table(rows))
        return
    prev = json.loads((out / "contacts.json").read_text()) if args.resume and (out / "contacts.json").exists() else {}
    doc = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "device": args.device,
           "device_name": device_name(args.device), "host_cpus": os.cpu_count(), "profile": cfg.profile,
           "timed_policy_steps": steps, "warmup_policy_steps": warmup,
           "converged": "share of worlds that never reached the solver's iteration cap in the warm-up + timed steps",
           "settings": {k: SETTINGS[k] for k in sets}, "results": [], "rigs": []}
    if prev:
        if prev.get("device_name") != doc["device_name"]:
            raise SystemExit(f"--resume: {out / 'contacts.json'} was measured on {prev.get('device_name')}, this is "
                             f"{doc['device_name']}: use another --out-dir or drop --resume")
        doc.update({k: prev[k] for k in ("results", "rigs", "peak") if k in prev})
        doc["settings"] = {**prev.get("settings", {}), **doc["settings"]}
        doc["resumed_from"] = prev.get("date")
    done = {(r["setting"], r["worlds"]) for r in doc["results"] if "error" not in r}
    rigs_done = {r["setting"] for r in doc["rigs"] if "error" not in r}

    def save():
        (out / "contacts.json").write_text(json.dumps(doc, indent=2) + "\n")
        (out / "contacts.md").write_text(table([x for x in doc["results"] if "error" not in x])
                                         + ("\n" + rig_table([x for x in doc["rigs"] if "error" not in x])
                                            if doc["rigs"] else ""))

    t_start = time.perf_counter()
    skipped = []

    def out_of_time(what) -> bool:
        if args.budget_s is not None and time.perf_counter() - t_start > args.budget_s:
            skipped.append(what)
            return True
        return False

    need_peak = args.peak or args.peak_only or any("@peak" in SETTINGS[n].values() for n in sets)
    with tempfile.TemporaryDirectory() as td:
        hum, obj, label = _assets_full(cfg, args, Path(td))
        if prev and any(prev.get(k) != v for k, v in label.items()):
            log.warning("--resume: the earlier rows ran on %s; this call has %s (its new rows say so)",
                        {k: prev.get(k) for k in label}, label)
        doc.update(label if not prev else {k: prev.get(k, v) for k, v in label.items()})
        if need_peak and "peak" not in doc:
            pw = args.peak_worlds or args.worlds[0]
            doc["peak"] = contact_peak(cfg, hum, obj, pw, args.device, args.peak_s, log)
            save()
        if args.peak_only:
            print(json.dumps(doc["peak"], indent=2))
            return
        sized = doc.get("peak", {}).get("sized")
        for w in args.worlds:
            for name in sets:
                if (name, w) in done or out_of_time(f"{name}@{w}"):
                    continue
                t0 = time.perf_counter()
                try:
                    c = with_sim(cfg, SETTINGS[name], sized)
                    r = measure(c, hum, obj, w, args.device, steps, warmup)
                except Exception as e:  # noqa: BLE001 - one failing setting must not lose the others
                    log.error("%s at %d worlds failed: %s", name, w, e)
                    doc["results"].append({"setting": name, "worlds": w, "error": str(e)})
                    save()
                    continue
                it = r["accuracy_limit_worlds_by_kind"].get("ITERATIONS", 0)
                r = {"setting": name, "sim_overrides": {k: getattr(c.sim, k) for k in SETTINGS[name]}, **label, **r,
                     "converged_share": round(1.0 - it / w, 5), "wall_s": round(time.perf_counter() - t0, 1)}
                doc["results"] = [x for x in doc["results"] if (x["setting"], x["worlds"]) != (name, w)] + [r]
                log.info("%s %d worlds: raw %.0f, env %.0f steps/s; converged %.3f; iteration caps %s; overflow %d; "
                         "nan %d", name, w, r["raw_steps_per_s"], r["env_steps_per_s"], r["converged_share"],
                         r["accuracy_limit_worlds_by_kind"], r["overflow_worlds"], r["nan_resets"])
                save()
        if args.rig:
            for name in sets:
                if name in rigs_done or out_of_time(f"rig {name}"):
                    continue
                try:
                    row = rig_rows_one(with_sim(cfg, SETTINGS[name], sized), name, args.device, args.hold_s,
                                       Path(td) / "rig" / name)
                except Exception as e:  # noqa: BLE001
                    log.error("grasp rigs under %s failed: %s", name, e)
                    row = {"setting": name, "device": args.device, "error": str(e)}
                doc["rigs"] = [x for x in doc["rigs"] if x["setting"] != name] + [row]
                log.info("grasp rigs %s: %s", name, row)
                save()
    print(table([x for x in doc["results"] if "error" not in x]))
    if doc["rigs"]:
        print(rig_table([x for x in doc["rigs"] if "error" not in x]))
    if skipped:
        log.warning("time budget (%.0f s) spent: %d rows not run (%s ...): run the same command again with --resume",
                    args.budget_s, len(skipped), ", ".join(skipped[:3]))
        raise SystemExit(3)
    log.info("table complete: %s", out / "contacts.json")


def _assets_full(cfg, args, tmp: Path):
    """bench's humanoid/object, except that a missing humanoid is built from the synthetic SMPL-X
    model (the contact peak needs a body that can fall, not the stand-in hand)."""
    from fullbody_grasp.sim.bench import bench_assets

    res = ROOT / "results" / cfg.profile
    hum = Path(args.humanoid) if args.humanoid else res / "humanoid"
    if hum.exists() and any(hum.glob("*.xml")):
        return bench_assets(cfg, res, args.humanoid, args.object, tmp)
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid

    hd = tmp / "humanoid"
    summary = build_humanoid(write_synthetic_smplx(tmp / "SMPLX_NEUTRAL.npz", seed=0), cfg.humanoid, hd)
    (hd / "summary.json").write_text(json.dumps(summary))
    _, obj, label = bench_assets(cfg, res, str(hd), args.object, tmp)
    label["humanoid"] = f"built from the synthetic SMPL-X model (seed 0): {hum} not built"
    return hd, obj, label


if __name__ == "__main__":
    main()
