#!/usr/bin/env python3
"""How far the scores' IBS density moves the IBS differences, against their own noise.

Reads the results.jsonl of `dina eval docs/score-density.toml` (variants
`dina@score.samples=N,score.redraw=R`: every job of a pair has the same result, scored with the
IBS of N samples per object, its samples drawn a R-th time) and prints, per metric and density:
- the set's mean (what the tables report) for each draw, and its spread over the draws;
- the shift of each pair's mean over its draws from the densest one's, against that pair's
  spread over its draws at the densest (the metric's noise);
- whether the other scores (contact, penetration) are the same in every job of a pair.

    python3 docs/score_density.py eval-density/results.jsonl
"""

import json
import re
import statistics as st
import sys
from collections import defaultdict

METRICS = ("ibs_difference", "ibs_zhao")
OTHERS = ("precision", "recall", "f1", "penetration_cm3", "dv_cm3")


def main(path):
    # values[metric][n][pair][redraw]
    values = defaultdict(lambda: defaultdict(lambda: defaultdict(dict)))
    others = defaultdict(set)
    for line in open(path):
        r = json.loads(line)
        m = re.fullmatch(r"dina@score\.samples=(\d+),score\.redraw=(\d+)", r["variant"])
        if not m or not r.get("scores"):
            continue
        n, k = int(m[1]), int(m[2])
        s = r["scores"]
        others[r["pair"]].add(tuple(s[o] for o in OTHERS))
        for metric in METRICS:
            if s.get(metric) is not None:
                values[metric][n][r["pair"]][k] = s[metric]
    same = sum(len(v) == 1 for v in others.values())
    print(f"contact and penetration scores the same in every job of a pair: {same} of {len(others)} pairs")
    for metric in METRICS:
        densities = sorted(values[metric], reverse=True)
        top = densities[0]
        pairs = sorted(p for p in values[metric][top] if all(len(values[metric][n].get(p, {})) >= 2 for n in densities))
        print(f"\n{metric} ({len(pairs)} pairs scored at every density, {top} the densest)")
        print("| samples per object | set mean, each draw | spread of the set mean over draws | median pair shift / pair noise | pairs within 2x their noise |")
        print("|---|---|---|---|---|")
        noise = {p: st.stdev(values[metric][top][p].values()) for p in pairs}
        base = {p: st.mean(values[metric][top][p].values()) for p in pairs}
        for n in densities:
            draws = sorted({k for p in pairs for k in values[metric][n][p]})
            means = [st.mean(values[metric][n][p][k] for p in pairs if k in values[metric][n][p]) for k in draws]
            shift = {p: st.mean(values[metric][n][p].values()) - base[p] for p in pairs}
            ratio = [abs(shift[p]) / noise[p] for p in pairs if noise[p] > 0]
            within = sum(abs(shift[p]) <= 2 * noise[p] for p in pairs)
            print(
                f"| {n} | {', '.join(f'{m:.4f}' for m in means)} | {max(means) - min(means):.4f} "
                f"| {st.median(ratio):.2f} | {within} of {len(pairs)} |"
            )
        for n in densities[1:]:
            shift = [st.mean(values[metric][n][p].values()) - base[p] for p in pairs]
            print(f"  {n}: mean pair shift {st.mean(shift):+.4f}, median pair noise at {top} {st.median(noise.values()):.4f}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: score_density.py RESULTS.jsonl")
    main(sys.argv[1])
