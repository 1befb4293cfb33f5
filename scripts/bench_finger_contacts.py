#!/usr/bin/env python
"""Finger-contact sweep (issue 24): for each named setting of the hand's contact parameters, the
contact-start press (``sim.grasp_rig.press_in_contact``: full-effort closure on a resting 0.1 kg
box whose top touches the straight fingers) and the held-cylinder creep over 6 s
(``sim.grasp_rig.cylinder_hold``), on the CPU. Writes ``reports/bench/finger_contacts_cpu.json``
after every setting (machine, profile, settings, numbers), so a cut run keeps what it measured.

    PYTHONPATH=src python scripts/bench_finger_contacts.py --sets baseline imp_hard
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import datetime as _dt
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from fullbody_grasp.sim.bench import device_name  # noqa: E402  (the CPU model, as every bench names its machine)

HARD = [0.95, 0.99, 0.001, 0.5, 2.0]
# name -> {"sim": {...}, "humanoid": {...}} overrides of the profile's config
SETTINGS = {
    "baseline": {},
    "imp_hard": {"sim": {"finger_solimp": HARD}},
    "imp_hard_mix10": {"sim": {"finger_solimp": HARD, "finger_solmix": 10.0}},
    "imp_vhard_mix10": {"sim": {"finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0], "finger_solmix": 10.0}},
    "tc2dt_imp_hard_mix10": {"sim": {"finger_solref": [0.0167, 1.0], "finger_solimp": HARD, "finger_solmix": 10.0}},
    "imp_hard_mix10_arm3": {"sim": {"finger_solimp": HARD, "finger_solmix": 10.0}, "humanoid": {"armature_hand": 0.003}},
    "direct2e4_imp_vhard_mix10": {"sim": {"finger_solref": [-2.0e4, -283.0], "finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0],
                                          "finger_solmix": 10.0}},
    "imp_vhard_mix10_impratio50": {"sim": {"finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0], "finger_solmix": 10.0,
                                           "impratio": 50.0}},
    "imp_vhard_mix10_arm03": {"sim": {"finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0], "finger_solmix": 10.0},
                              "humanoid": {"armature_hand": 0.0003}},
    "overdamped_imp_vhard_mix10": {"sim": {"finger_solref": [0.02, 2.0], "finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0],
                                           "finger_solmix": 10.0}},
    "overdamped_imp_vhard_mix10_impratio50": {"sim": {"finger_solref": [0.02, 2.0],
                                                      "finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0],
                                                      "finger_solmix": 10.0, "impratio": 50.0}},
    "overdamped_imp_hard_mix10": {"sim": {"finger_solref": [0.02, 2.0], "finger_solimp": HARD, "finger_solmix": 10.0}},
    # the finger actuators' effort limit (N m per hinge) on top of the contact defaults above
    # (measured while the default was 0 = unlimited; "effort0" is the unlimited case under a later default)
    **{f"effort{t:g}": {"humanoid": {"finger_effort_limit": t}} for t in (0, 0.1, 0.2, 0.3, 0.5, 1.0)},
    # with the 0.1 N m default: a harder impedance at small penetration (dmin 0.99) against the creep rate
    "effort0.1_imp_vhard": {"humanoid": {"finger_effort_limit": 0.1}, "sim": {"finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0]}},
    "effort0.1_imp_vvhard": {"humanoid": {"finger_effort_limit": 0.1}, "sim": {"finger_solimp": [0.995, 0.9995, 0.001, 0.5, 2.0]}},
    "effort0.1_imp_vhard_tc2dt": {"humanoid": {"finger_effort_limit": 0.1},
                                  "sim": {"finger_solimp": [0.99, 0.999, 0.001, 0.5, 2.0], "finger_solref": [0.0167, 2.0]}},
}


def configured(cfg, over: dict):
    c = copy.deepcopy(cfg)
    for sec, kv in over.items():
        setattr(c, sec, dataclasses.replace(getattr(c, sec), **kv))
    return c


def measure(cfg, work: Path, hold_s: float) -> dict:
    import torch

    from fullbody_grasp.sim.grasp_rig import cylinder_hold, press_in_contact

    t0 = time.time()
    p = press_in_contact(cfg, work / "press")
    t1 = time.time()
    h = cylinder_hold(cfg, work / "hold", hold_steps=int(round(hold_s * cfg.sim.policy_hz)))
    drop = float(h["p0"][1, 2] - h["traj"][-1, 1, 2])
    f = h["f_hand"][0]
    return {"press": {"box_peak_speed_m_s": round(p["v_peak"], 4), "box_final_speed_m_s": round(p["v_end"], 4),
                      "box_moved_m": round(p["moved"], 4), "finger_sink_max_m": round(p["sink"], 4),
                      "finger_sink_end_m": round(p["sink_end"], 4),
                      "finger_sink_at_start_m": round(p["sink_start"], 5), "hand_force_peak_n": round(p["force_peak"], 1),
                      "touched": p["touched"], "nan_resets": p["nan"], "wall_s": round(t1 - t0, 1)},
            "hold": {**{k: round(v, 5) for k, v in h["creep"].items()}, "open_hand_drop_m": round(drop, 4),
                     "hand_bodies_in_contact": int((f.norm(dim=1) > 1e-3).sum()), "nan_resets": int(h["nan"]),
                     "wall_s": round(time.time() - t1, 1)}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="scripts/bench_finger_contacts.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", default="smoke")
    ap.add_argument("--sets", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument("--hold-seconds", type=float, default=6.0)
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench" / "finger_contacts_cpu.json"))
    a = ap.parse_args(argv)
    import torch

    from fullbody_grasp.config import load_config

    torch.set_num_threads(1)
    cfg = load_config(a.profile)
    out = Path(a.out)
    doc = json.loads(out.read_text()) if out.is_file() else {}
    doc.update({"what": "sim.grasp_rig.press_in_contact (0.1 kg box, 10 cm, top touching the straight fingers, "
                        "flexion hinges to their upper limits for 1 s) and cylinder_hold (r 2 cm x 13 cm, "
                        f"{a.hold_seconds:g} s free after 0.5 s pinned); creep_rate_mm_s = slope of the displacement after 1 s",
                "profile": a.profile, "data": "synthetic SMPL-X model written by the rig (no dataset)",
                "machine": f"{device_name('cpu')} ({__import__('os').cpu_count()} cores, shared with other processes)",
                "settings": {**doc.get("settings", {}), **{k: SETTINGS[k] for k in a.sets}}})
    res = {r["setting"]: r for r in doc.get("results", [])}
    for name in a.sets:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"[{name}] ...", flush=True)
            r = {"setting": name, **measure(configured(cfg, SETTINGS[name]), Path(tmp), a.hold_seconds),
                 "measured_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M")}
        print(json.dumps(r), flush=True)
        res[name] = r
        doc["results"] = list(res.values())
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
