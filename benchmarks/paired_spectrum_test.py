"""The paired ensemble test of a spectral path (docs/benchmarks/fast_spectrum.md): do the rank curves of
figures 3-4 move by less than a tenth of their error bar when the same systems are analysed another way?

    python benchmarks/paired_spectrum_test.py reproduction FOLDER   # A: dense records, B: the same seeds, fast

For every metric, definition and rearranger 1-5 of `jampy.pipeline.paired.compare_minima` (systems paired by
seed, compared at the dgamma cells both analyses hold) it prints the largest |mean difference B - A| over the
cells in units of the SEM of A's curve there, and the window-mean paired difference; the verdict is "moves"
where that largest shift is at or above SHIFT_LIMIT.
"""

from __future__ import annotations

import argparse
import math

from jampy.pipeline import paired

#: the issue's criterion for a spectral path to become the default: every curve moves by < 0.1 of its SEM
SHIFT_LIMIT = 0.1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", help="folder of the reference records (dense path)")
    p.add_argument("b", help="folder of the same systems' records analysed the other way")
    args = p.parse_args(argv)
    cmp = paired.compare_minima(args.a, args.b)
    print(f"# {args.b} - {args.a}: {len(cmp['seeds'])} systems paired (seeds {', '.join(map(str, cmp['seeds']))})")
    print("| metric | definition | rearranger | largest shift / SEM of the curve | window-mean difference | verdict |")
    print("| --- | --- | --- | --- | --- | --- |")
    worst, n_move, n_rows = 0.0, 0, 0
    for metric, by_def in cmp["curves"].items():
        if metric.startswith("t_opt"):
            continue  # the rank curves only (T_opt is a horizon, not a rank)
        for dname, by_r in by_def.items():
            for r, c in by_r.items():
                w, x = c["window"], c["max_shift_sem"]
                moves = math.isfinite(x) and x >= SHIFT_LIMIT
                n_move += moves
                n_rows += 1
                worst = max(worst, x) if math.isfinite(x) else worst
                print(f"| {metric} | {dname} | {r} | {x:.2f} | {w.mean:+.4f} +- {w.sem:.4f} | "
                      f"{'moves' if moves else 'within'} |")
    print(f"# {n_move} of {n_rows} curves move by >= {SHIFT_LIMIT} SEM (largest {worst:.2f}): "
          f"{'fails' if n_move else 'passes'} the paired ensemble test")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
