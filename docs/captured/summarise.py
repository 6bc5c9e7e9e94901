#!/usr/bin/env python3
"""Tables of the captured-demo benchmark (docs/benchmark.md) from `dina eval`'s results.

usage: summarise.py OUT   (OUT as given to make-benchmark.sh; reads OUT/eval/results.jsonl and
OUT/*.toml, prints markdown and writes OUT/captured.csv)
"""
import csv, json, os, re, sys
from collections import defaultdict

out = sys.argv[1]
rows = [json.loads(l) for l in open(os.path.join(out, "eval", "results.jsonl")) if l.strip()]


def demo_kind(path):
    name = os.path.basename(path)
    return "captured (imported)" if name.startswith("hot3d") else (
        "fit onto the built-in hand" if "builtin" in name else "fit onto the CC0 hand")


def target_kind(r):
    if r["target"].endswith(".glb"):
        return "own object x0.8" if abs(r["size_ratio"] - 1.0) > 0.05 else "own object"
    return "other objects"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else float("nan")


groups = defaultdict(list)
for r in rows:
    groups[(demo_kind(r["demo"]), target_kind(r), r["variant"])].append(r)

fields = ["f1", "precision", "recall", "penetration_cm3", "dv_cm3", "ibs_difference", "ibs_zhao"]
table = []
print("| demos | targets | variant | pairs | F1 | precision | recall | V (cm^3) | abs dV (cm^3) | IBS diff | IBS diff (Zhao) | s per run |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for key in sorted(groups):
    g = groups[key]
    vals = [mean([r["scores"].get(f) for r in g]) for f in fields]
    secs = mean([r["seconds"] for r in g])
    table.append(list(key) + [len(g)] + vals + [secs])
    print("| " + " | ".join(key) + f" | {len(g)} | " + " | ".join(f"{v:.3f}" for v in vals) + f" | {secs:.2f} |")

# DINA against RINA, pair by pair, on objects the demos were not captured with.
print()
print("| demos | targets | pairs | DINA F1 > RINA F1 | DINA F1 >= RINA F1 | mean F1 DINA / RINA | mean V DINA / RINA |")
print("|---|---|---|---|---|---|---|")
by = defaultdict(dict)
for r in rows:
    by[(r["demo"], r["target"], r["size_ratio"] > 0 and round(r["size_ratio"], 3), r["seed"])][r["variant"]] = r
for dk in ["captured (imported)", "fit onto the built-in hand", "fit onto the CC0 hand"]:
    for tk in ["other objects", "own object x0.8", "own object"]:
        pairs = [v for k, v in by.items() if "dina" in v and "rina" in v and demo_kind(k[0]) == dk and target_kind(v["dina"]) == tk]
        if not pairs:
            continue
        f = lambda v, x: v[x]["scores"]["f1"] or 0.0
        better = sum(f(v, "dina") > f(v, "rina") for v in pairs) / len(pairs)
        not_worse = sum(f(v, "dina") >= f(v, "rina") for v in pairs) / len(pairs)
        fd, fr = mean([f(v, "dina") for v in pairs]), mean([f(v, "rina") for v in pairs])
        vd = mean([v["dina"]["scores"]["penetration_cm3"] for v in pairs])
        vr = mean([v["rina"]["scores"]["penetration_cm3"] for v in pairs])
        print(f"| {dk} | {tk} | {len(pairs)} | {better:.0%} | {not_worse:.0%} | {fd:.3f} / {fr:.3f} | {vd:.2f} / {vr:.2f} |")

# The demos' own penetration, as `dina import` and `dina fit` measured it (5 mm voxels).
print()
own = defaultdict(list)
for name in sorted(os.listdir(out)):
    if not name.endswith(".toml") or name == "manifest.toml":
        continue
    text = open(os.path.join(out, name)).read()
    m = re.search(r"penetration ([0-9.]+) cm\^3", text)
    if m:
        own[demo_kind(name)].append(float(m.group(1)))
for k, v in own.items():
    print(f"- {k}: the demos' own penetration V, mean {mean(v):.2f} cm^3 (min {min(v):.2f}, max {max(v):.2f}, {len(v)} demos)")

with open(os.path.join(out, "captured.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["demos", "targets", "variant", "pairs"] + fields + ["seconds"])
    for row in table:
        w.writerow(row[:4] + [f"{x:.4f}" for x in row[4:]])
