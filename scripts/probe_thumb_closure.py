#!/usr/bin/env python3
"""Why the synthetic generator's thumb stays straight (issue 22's campaign diagnostics, 2026-12-25).

For each object, one sequence of one subject is generated as ``data.synthetic.generate_sequence``
makes it; at its grasp pose the script prints, for the open hand and the first two closure steps,
the nearest distance to the object surface of the thumb's and the index finger's skin (and which
SMPL-X joint owns that vertex) and of the palm's, then the per-finger closure the generator chose.
A thumb that touches at the open pose stops at its first closure step (what the generator did before
``data.synthetic.thumb_open`` pre-shaped the thumb; ``--set data.synthetic.thumb_open=[0,0,0]`` shows it
again, other values compare pre-shapes).

    python scripts/probe_thumb_closure.py --body-model results/gpu/body_model/smplx/SMPLX_NEUTRAL.npz \\
        cylinder cube mug apple

Reads the profile's ``data.synthetic`` config; writes nothing.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("objects", nargs="+", help="object names of data.synthetic (e.g. cylinder cube mug apple)")
    ap.add_argument("--body-model", required=True, type=Path,
                    help="SMPLX_NEUTRAL.npz (the prepare_body_model stage's, results/<profile>/body_model/smplx/)")
    ap.add_argument("--profile", default="gpu")
    ap.add_argument("--subject", default="s1")
    ap.add_argument("--intent", default="lift")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override, e.g. data.synthetic.thumb_open=[0.5,0,0]")
    args = ap.parse_args(argv)
    if not args.body_model.is_file():
        ap.error(f"{args.body_model}: no such file; run the profile's prepare_body_model stage "
                 f"(snakemake results/{args.profile}/body_model) or pass the model's path")

    from fullbody_grasp.config import load_config
    from fullbody_grasp.data import kinematics as K
    from fullbody_grasp.data import synthetic as S

    cfg = load_config(args.profile, overrides=args.set)
    sc = cfg.data.synthetic
    known = set(sc.train_objects) | set(sc.test_objects)
    bad = [o for o in args.objects if o not in known]
    if bad:
        ap.error(f"unknown object(s) {bad}: data.synthetic has {sorted(known)}")
    buf = K.load_smplx_buffers(str(args.body_model))
    subj = S.make_subject(buf, args.subject, cfg.run.seed, sc.betas_std)
    owner = buf["weights"].numpy().argmax(1)
    palm_ids = np.where(owner == S.R_WRIST)[0]
    close = S._close_fingers

    def probe(buf_, sc_, subj_, fullpose, transl, sdf_world):
        closure = close(buf_, sc_, subj_, fullpose, transl, sdf_world)
        for s in (0.0, 1.0 / sc_.closure_steps, 2.0 / sc_.closure_steps):
            fp = fullpose.copy()
            fp[120:165] = S._finger_pose(subj_, {n: s for n in S.R_FINGERS}, sc_)
            v = K.smplx_vertices(buf_, subj_.vtemp, fp[None])[0] + transl
            parts = []
            for n in ("thumb", "index"):
                ids = subj_.hand["verts"][n]
                d = sdf_world(v[ids])
                parts.append(f"{n} {d.min() * 1e3:+.1f} mm (joint {owner[ids[int(np.argmin(d))]]})")
            parts.append(f"palm {sdf_world(v[palm_ids]).min() * 1e3:+.1f} mm")
            print(f"  closure step {s:.3f}: " + ", ".join(parts))
        print("  closure chosen: " + ", ".join(f"{k} {float(x):.3f}" for k, x in closure.items()))
        return closure

    S._close_fingers = probe
    try:
        for o in args.objects:
            print(f"{args.subject}/{o} ({args.intent}, profile {args.profile}, touch_m {sc.touch_m}, "
                  f"palm_gap_m {sc.palm_gap_m}):")
            S.generate_sequence(buf, subj, o, args.intent, 0, sc, cfg.run.seed, cfg.sim.table_height,
                                float(cfg.data.framerate))
    finally:
        S._close_fingers = close
    return 0


if __name__ == "__main__":
    sys.exit(main())
