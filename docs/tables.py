#!/usr/bin/env python3
"""The paper's Tables 1 and 2 beside ours, from one `dina eval` (docs/benchmark.md).

usage: tables.py MANIFEST OUT CSV [--against-dina]
  MANIFEST  the manifest the evaluation ran (docs/benchmark-tables.toml, ...): it names each
            pair's demo, from which a pair's kind is read (its own object, scaled, another)
  OUT       the evaluation's folder (OUT/results.jsonl)
  CSV       the table to write: a row per kind of pair and variant, all pairs first (the
            scores only: they are the same for the same build, where the seconds vary)

Prints the markdown tables of docs/benchmark.md: Table 1 and Table 2 over all pairs with the
paper's rows beside ours, the variants by kind of pair, and the paper preset's departures
measured one by one (F1 above / below the preset, pair by pair); with --against-dina, every
variant against ours pair by pair too.
"""
import csv, json, os, statistics, sys, tomllib

manifest, out, csv_path = sys.argv[1:4]
base = os.path.dirname(os.path.abspath(manifest))
rows = [json.loads(l) for l in open(os.path.join(out, "results.jsonl")) if l.strip()]

# The paper's rows (V, |dV|, P, R, F1, IBS on its own scale), Tables 1 and 2.
PAPER = {
    "c_rina_c": ("C_RINA_C", (7.24, 3.62, 0.48, 0.52, 0.49, 6.96)),
    "rina": ("RINA", (6.19, 4.77, 0.42, 0.51, 0.46, 7.22)),
    "dina": ("DINA", (5.43, 3.34, 0.52, 0.57, 0.53, 6.83)),
    "bps": ("BPS", (2.80, 4.89, 0.34, 0.18, 0.21, 8.98)),
    "anchor": ("Anchor", (4.40, 3.59, 0.50, 0.42, 0.44, 7.69)),
    "contact": ("Contact", (6.14, 3.54, 0.50, 0.53, 0.50, 7.10)),
    "only_pen": ("only L_PEN", (0.01, 6.85, 0.01, 0.00, 0.00, 40.1)),
    "only_itf": ("only L_ITF", (12.5, 6.56, 0.49, 0.59, 0.52, 6.72)),
}
NOT_RUN = {
    "table1": [
        ("ContactOpt", (10.0, 4.97, 0.42, 0.51, 0.44, 7.56), "needs DeepContact, a network trained on ContactPose"),
        ("C_RINA_I", (8.53, 4.19, 0.47, 0.53, 0.47, 7.21), "needs DeepContact's object contact map"),
    ],
    "table2": [
        ("NDF-only", (7.12, 5.37, 0.47, 0.50, 0.47, 7.87), "NDF is a network trained per object category"),
        ("NDF+Dist", (5.47, 3.41, 0.51, 0.48, 0.49, 7.56), "as NDF-only"),
    ],
}
TABLE1 = ["c_rina_c", "rina", "dina", "paper"]
TABLE2 = ["bps", "anchor", "contact", "only_pen", "only_itf", "dina", "paper"]


def short(variant):
    """A readable name for a variant spec of the manifests."""
    if variant.startswith("dina@") and "pen_anchor_points=2000" in variant:
        return "paper, L_PEN over 2000 vertices"
    if variant.startswith("dina@") and "translation_std=0.1" in variant:
        return "paper, noise read as a variance"
    return variant


def source_of(demo):
    path = os.path.join(base, demo)
    with open(path, "rb") as f:
        d = tomllib.load(f)
    mesh = d.get("source", {}).get("mesh", "")
    return os.path.normpath(os.path.join(os.path.dirname(path), mesh))


sources = {}


def kind(r):
    if r["demo"] not in sources:
        sources[r["demo"]] = source_of(r["demo"])
    own = os.path.normpath(os.path.join(base, r["target"])) == sources[r["demo"]]
    if own:
        return "self-analogy" if abs(r["size_ratio"] - 1.0) < 0.05 else "own object x0.8"
    return "another object"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return statistics.mean(xs) if xs else float("nan")


def stats(rs):
    s = lambda k: mean(r["scores"].get(k) for r in rs)
    return {
        "runs": len(rs),
        "precision": s("precision"),
        "recall": s("recall"),
        "f1": s("f1"),
        "V": s("penetration_cm3"),
        "dV": s("dv_cm3"),
        "ibs": s("ibs_difference"),
        "zhao": s("ibs_zhao"),
        "seconds": mean(r["seconds"] for r in rs),
    }


by_variant = {}
for r in rows:
    by_variant.setdefault(short(r["variant"]), []).append(r)
order = list(dict.fromkeys(short(r["variant"]) for r in rows))
kinds = ["all pairs", "another object", "self-analogy", "own object x0.8"]
table = {}
for v in order:
    table[(v, "all pairs")] = stats(by_variant[v])
    for k in kinds[1:]:
        rs = [r for r in by_variant[v] if kind(r) == k]
        if rs:
            table[(v, k)] = stats(rs)

def compare(a, b, key="f1"):
    """Over the (pair, seed) runs both variants scored: how often A's `key` is above B's, below."""
    ra = {(r["pair"], r["seed"]): r["scores"][key] for r in by_variant[a]}
    rb = {(r["pair"], r["seed"]): r["scores"][key] for r in by_variant[b]}
    both = [(ra[k], rb[k]) for k in ra if k in rb and None not in (ra[k], rb[k])]
    return sum(x > y + 1e-9 for x, y in both), sum(x < y - 1e-9 for x, y in both), len(both)


def paper_cells(p):
    return " | ".join(f"{x:.2f}" if x < 10 else f"{x:.1f}" for x in p)


print(f"{len(set((r['pair'], r['seed']) for r in rows))} pairs x seeds, {len(rows)} runs\n")
head = "| Method | paper V | paper abs dV | paper P | paper R | paper F1 | paper IBS | our V | our abs dV | our P | our R | our F1 | our IBS [15] (ours) | s per run |"
sep = "|" + "---|" * 14
for name, variants, extra in (("Table 1", TABLE1, NOT_RUN["table1"]), ("Table 2", TABLE2, NOT_RUN["table2"])):
    print(f"**{name}**, all pairs:\n\n{head}\n{sep}")
    for label, p, why in extra:
        print(f"| {label} | " + paper_cells(p) + f" | not run: {why} | | | | | | |")
    for v in variants:
        if (v, "all pairs") not in table:
            continue
        t = table[(v, "all pairs")]
        label, p = PAPER.get(v, ("`paper` (the paper preset, our code)", None))
        paper = paper_cells(p) if p else " | | | | | "
        print(
            f"| {label} | {paper} | {t['V']:.2f} | {t['dV']:.2f} | {t['precision']:.3f} | {t['recall']:.3f} | "
            f"{t['f1']:.3f} | {t['zhao']:.4f} ({t['ibs']:.4f}) | {t['seconds']:.2f} |"
        )
    print()

print("By kind of pair:\n\n| kind of pair | variant | runs | P | R | F1 | V (cm^3) | abs dV | IBS [15] (ours) |\n|---|---|---|---|---|---|---|---|---|")
for k in kinds[1:]:
    for v in order:
        t = table.get((v, k))
        if t:
            print(
                f"| {k} | {v} | {t['runs']} | {t['precision']:.3f} | {t['recall']:.3f} | {t['f1']:.3f} | {t['V']:.2f} | "
                f"{t['dV']:.2f} | {t['zhao']:.4f} ({t['ibs']:.4f}) |"
            )
print()

if "paper" in by_variant:
    print("Against the paper preset, pair by pair:\n\n| variant | F1 | V (cm^3) | IBS [15] | F1 above / below `paper` | s per run |\n|---|---|---|---|---|---|")
    for v in order:
        t, (above, below, _) = table[(v, "all pairs")], compare(v, "paper")
        cmp = "" if v == "paper" else f"{above} / {below}"
        print(f"| {v} | {t['f1']:.3f} | {t['V']:.2f} | {t['zhao']:.4f} | {cmp} | {t['seconds']:.2f} |")

if "--against-dina" in sys.argv[4:] and "dina" in by_variant:
    print("\nAgainst ours (`dina`), pair by pair:\n\n| variant | F1 | P | R | V (cm^3) | IBS [15] (ours) | F1 above / below `dina` | s per run |\n|---|---|---|---|---|---|---|---|")
    for v in order:
        t, (above, below, _) = table[(v, "all pairs")], compare(v, "dina")
        cmp = "" if v == "dina" else f"{above} / {below}"
        print(
            f"| `{v}` | {t['f1']:.3f} | {t['precision']:.3f} | {t['recall']:.3f} | {t['V']:.2f} | "
            f"{t['zhao']:.4f} ({t['ibs']:.4f}) | {cmp} | {t['seconds']:.2f} |"
        )

PAIRS = [("dina", "rina"), ("dina", "contact"), ("dina", "c_rina_c"), ("c_rina_c", "rina"), ("dina", "anchor"), ("dina", "bps"), ("dina", "only_itf")]
present = [(a, b) for a, b in PAIRS if a in by_variant and b in by_variant]
if present:
    print("\nPair by pair, over all pairs (F1; V in cm^3):\n\n| A | B | A's F1 above / below B's | A's V below / above B's |\n|---|---|---|---|")
    for a, b in present:
        (up, down, n), (vhigh, vlow, _) = compare(a, b), compare(a, b, "penetration_cm3")
        print(f"| {a} | {b} | {up} / {down} of {n} | {vlow} / {vhigh} |")

with open(csv_path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["kind", "variant", "runs", "precision", "recall", "f1", "penetration_cm3", "dv_cm3", "ibs_difference", "ibs_zhao"])
    for k in kinds:
        for v in order:
            t = table.get((v, k))
            if t:
                w.writerow([k, v, t["runs"]] + [f"{t[c]:.6f}" for c in ("precision", "recall", "f1", "V", "dV", "ibs", "zhao")])
