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
import copy
import datetime as _dt
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

# name -> sim overrides (the profile's values for everything not named)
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
}


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench_contacts.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="gpu", help="config profile (default gpu)")
    p.add_argument("--device", default="cuda", help="cpu | cuda | cuda:N")
    p.add_argument("--worlds", type=int, nargs="+", default=[4096], help="world counts")
    p.add_argument("--steps", type=int, default=None, help="timed policy steps (default 100 on CUDA, 10 on CPU)")
    p.add_argument("--warmup", type=int, default=None, help="untimed policy steps (default 20 / 3)")
    p.add_argument("--sets", nargs="+", default=list(SETTINGS), choices=list(SETTINGS),
                   help="settings to run, in this order (default: all)")
    p.add_argument("--humanoid", default=None, help="humanoid folder (default results/<profile>/humanoid)")
    p.add_argument("--object", default=None, help="object folder (default results/<profile>/objects/<first>)")
    p.add_argument("--grasp", action="store_true",
                   help="instead of timing: run the cylinder-in-the-hand rig (sim.grasp_rig, CPU) under each setting "
                        "and record how far the held cylinder moves in 2 s (tests/test_sim_grasp.py's rig)")
    p.add_argument("--out-dir", default=str(ROOT / "results" / "contacts"), help="where contacts.json/.md go")
    return p


def with_sim(cfg, overrides: dict):
    c = copy.deepcopy(cfg)
    for k, v in overrides.items():
        if not hasattr(c.sim, k):
            raise KeyError(f"unknown sim key '{k}' in a bench_contacts setting (see configs/base.yaml, sim:)")
        setattr(c.sim, k, type(getattr(c.sim, k))(v))
    return c


def table(rows: list) -> str:
    head = ("| setting | worlds | raw steps/s | Scene.step steps/s | ratio | iter-cap worlds (solver / ls) "
            "| overflow worlds | NaN resets | contacts/world |\n|---|---|---|---|---|---|---|---|---|\n")
    out = []
    for r in rows:
        b = r.get("accuracy_limit_worlds_by_kind", {})
        cpw = r.get("contacts_per_world_last_step")
        out.append(f"| {r['setting']} | {r['worlds']} | {r['raw_steps_per_s']:.0f} | {r['env_steps_per_s']:.0f} | "
                   f"{r['ratio_env_to_raw']:.3f} | {b.get('ITERATIONS', '?')} / {b.get('LS_ITERATIONS', '?')} | "
                   f"{r['overflow_worlds']} | {r['nan_resets']} | {'' if cpw is None else f'{cpw:.1f}'} |")
    return head + "\n".join(out) + "\n"


def grasp_rows(cfg, sets: list, out: Path, log) -> list:
    """The hold rig under each setting (CPU): max displacement of the held cylinder over 2 s, the
    drop of the open-hand control, NaN resets; written to ``out/grasp.json`` after each setting."""
    from fullbody_grasp.sim.bench import device_name
    from fullbody_grasp.sim.grasp_rig import cylinder_hold

    rows = []
    with tempfile.TemporaryDirectory() as td:
        for name in sets:
            t0 = time.perf_counter()
            g = cylinder_hold(with_sim(cfg, SETTINGS[name]), Path(td) / name)
            disp = (g["traj"][:, 0] - g["p0"][0]).norm(dim=1)
            f = g["f_hand"][0]
            rows.append({"setting": name, "held_max_displacement_m": round(float(disp.max()), 5),
                         "held_final_displacement_m": round(float(disp[-1]), 5),
                         "open_hand_drop_m": round(float(g["p0"][1, 2] - g["traj"][-1, 1, 2]), 4),
                         "hand_bodies_in_contact": int((f.norm(dim=1) > 1e-3).sum()), "nan_resets": g["nan"],
                         "wall_s": round(time.perf_counter() - t0, 1)})
            log.info("grasp rig %s: %s", name, rows[-1])
            (out / "grasp.json").write_text(json.dumps({
                "rig": "sim.grasp_rig.cylinder_hold (CPU, hand-only scene, cylinder r 2 cm x 13 cm, 2 s)",
                "profile": cfg.profile, "data": "synthetic SMPL-X model written by the rig (no dataset)",
                "machine": device_name("cpu"), "settings": {k: SETTINGS[k] for k in sets},
                "results": rows}, indent=2) + "\n")
    return rows


def main(argv=None) -> None:
    import os

    import torch

    from fullbody_grasp.sim.bench import bench_assets, device_name, measure
    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger

    torch.set_num_threads(max(1, min(os.cpu_count() or 1, 16)))
    log = get_logger("bench_contacts")
    args = _parser().parse_args(argv)
    cfg = load_config(args.profile)
    cuda = args.device.startswith("cuda")
    steps = args.steps or (100 if cuda else 10)
    warmup = args.warmup if args.warmup is not None else (20 if cuda else 3)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if args.grasp:
        rows = grasp_rows(cfg, args.sets, out, log)
        print("| setting | held max displacement (m) | open-hand drop (m) | hand bodies in contact | NaN |")
        print("|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['setting']} | {r['held_max_displacement_m']:.4f} | {r['open_hand_drop_m']:.3f} | "
                  f"{r['hand_bodies_in_contact']} | {r['nan_resets']} |")
        return
    doc = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "device": args.device,
           "device_name": device_name(args.device), "profile": cfg.profile, "timed_policy_steps": steps,
           "settings": {k: SETTINGS[k] for k in args.sets}, "results": []}
    with tempfile.TemporaryDirectory() as td:
        hum, obj, label = bench_assets(cfg, ROOT / "results" / cfg.profile, args.humanoid, args.object, Path(td))
        doc.update(label)
        for w in args.worlds:
            for name in args.sets:
                t0 = time.perf_counter()
                try:
                    r = measure(with_sim(cfg, SETTINGS[name]), hum, obj, w, args.device, steps, warmup)
                except Exception as e:  # noqa: BLE001 - one failing setting must not lose the others
                    log.error("%s at %d worlds failed: %s", name, w, e)
                    doc["results"].append({"setting": name, "worlds": w, "error": str(e)})
                    continue
                r = {"setting": name, **r, "wall_s": round(time.perf_counter() - t0, 1)}
                doc["results"].append(r)
                log.info("%s %d worlds: raw %.0f, env %.0f steps/s; iteration caps %s; overflow %d; nan %d",
                         name, w, r["raw_steps_per_s"], r["env_steps_per_s"], r["accuracy_limit_worlds_by_kind"],
                         r["overflow_worlds"], r["nan_resets"])
                (out / "contacts.json").write_text(json.dumps(doc, indent=2) + "\n")
                (out / "contacts.md").write_text(table([x for x in doc["results"] if "error" not in x]))
    print(table([x for x in doc["results"] if "error" not in x]))


if __name__ == "__main__":
    main()
