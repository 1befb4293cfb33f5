#!/usr/bin/env python3
"""Does a campaign row's training curve move with the episode time-out? (issue 22, 2026-12-25)

With every world's episode counter starting at 0, all worlds time out in the same step every
max_episode_length / num_steps_per_env iterations (the hand prior: 300 / 32 = 9.4), and the curves
move with that period. For each ledger row this prints, per curve (style reward, policy-D accuracy),
the share of spectral power in the band of that period and the autocorrelation at its lag, after
removing a 15-iteration moving average and the first 5 iterations:

    python scripts/ledger_periodicity.py --ledger models/gpu/ledger.json --rows 13 14 15 16 17

Reads the ledger; writes nothing.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def periodicity(x: np.ndarray, period: float, smooth: int = 15) -> tuple[float, float]:
    x = np.asarray(x, float)
    x = x - np.convolve(x, np.ones(smooth) / smooth, "same")
    x = x[smooth // 2 + 1: -(smooth // 2 + 1)]
    x = (x - x.mean()) / (x.std() + 1e-12)
    f = np.fft.rfftfreq(len(x))
    p = np.abs(np.fft.rfft(x)) ** 2
    band = (f > 1 / (period + 1.1)) & (f < 1 / (period - 0.9))
    lag = int(round(period))
    return float(p[band].sum() / p[1:].sum()), float(np.corrcoef(x[:-lag], x[lag:])[0, 1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ledger", type=Path, default=Path("models/gpu/ledger.json"))
    ap.add_argument("--rows", type=int, nargs="+", required=True, help="row numbers (1-based, as report.md)")
    ap.add_argument("--period", type=float, default=300 / 32, help="iterations between synchronous time-outs")
    args = ap.parse_args(argv)
    if not args.ledger.is_file():
        ap.error(f"{args.ledger}: no ledger; pass --ledger models/gpu/ledger.json from the checkout's root")
    rows = json.loads(args.ledger.read_text())["rows"]
    for n in args.rows:
        if not 1 <= n <= len(rows):
            ap.error(f"row {n}: the ledger has rows 1..{len(rows)}")
        r = rows[n - 1]
        keys = r["curve_keys"]
        a = np.array([[np.nan if v is None else v for v in c] for c in r["curve"]], float)[5:]
        out = []
        for k in ("style_reward", "disc_acc_policy"):
            share, ac = periodicity(a[:, keys.index(k)], args.period)
            out.append(f"{k}: band share {share:.2f}, autocorrelation at lag {round(args.period)} {ac:+.2f}")
        print(f"row {n} ({r['stage']}, run {r.get('run')}, iterations {r['iteration_start']}..{r['iteration_end']}): "
              + "; ".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
