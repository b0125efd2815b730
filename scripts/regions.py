#!/usr/bin/env python3
"""The paper's regions against a sweep's results (docs/reproduction.md's tables).

    python3 scripts/regions.py fig2 docs/data/fig2-w40-t200/results.csv
    python3 scripts/regions.py fig3 docs/data/fig3-w40-t200/results.csv
    python3 scripts/regions.py replicates docs/data/replicates-w40-t200/results.csv

Prints Markdown. `fig2`: per region of MODEL.md section 7 (the paper's Fig. 2 statements),
the points of the sweep inside it, Phi_av's range and median, and how many points end
ordered parallel (Phi_av > +0.2), unordered or crossed (|Phi_av| <= 0.2) or ordered
perpendicular (< -0.2). `fig3`: the same split for high friction (mu_L, mu_S >= 1) and
low friction (both <= 0.1). `replicates`: mean, spread and values over the seeds at each
point. Standard library only.
"""
import csv
import statistics
import sys

EPS = 1e-9
ORDERED = 0.2

REGIONS = [
    ("(a)", "rho_L <= 0.1 or rho_S <= 0.1", "~ 0, no stripes",
     lambda l, s: l <= 0.1 + EPS or s <= 0.1 + EPS),
    ("(b)", "rho_L >= 0.15, rho_S >= 0.45", "~ -1, perpendicular",
     lambda l, s: l >= 0.15 - EPS and s >= 0.45 - EPS),
    ("(c)", "rho_L + rho_S <= 0.55, 0.15 <= rho_L <= 0.40, 0.15 <= rho_S <= 0.35",
     "~ +1, parallel",
     lambda l, s: l + s <= 0.55 + EPS and 0.15 - EPS <= l <= 0.40 + EPS
     and 0.15 - EPS <= s <= 0.35 + EPS),
    ("(d)", "0.55 <= rho_L + rho_S <= 0.85, 0.20 <= rho_S <= 0.40", "~ 0, crossed",
     lambda l, s: 0.55 - EPS <= l + s <= 0.85 + EPS and 0.20 - EPS <= s <= 0.40 + EPS),
]


def rows(path):
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "ok" and r["phi_av"]]


def split(values):
    """'n > +0.2 / |.| <= 0.2 / < -0.2' counts."""
    pos = sum(v > ORDERED for v in values)
    neg = sum(v < -ORDERED for v in values)
    return f"{pos} / {len(values) - pos - neg} / {neg}"


def stats(values):
    if not values:
        return "-", "-"
    lo, hi = min(values), max(values)
    return f"{lo:+.2f} .. {hi:+.2f}", f"{statistics.median(values):+.2f}"


def fig2(path):
    data = [(float(r["rho_l"]), float(r["rho_s"]), float(r["phi_av"])) for r in rows(path)]
    print(f"{len(data)} finished points.\n")
    print("| region | where | paper | points | Phi_av range | median "
          "| > +0.2 / within 0.2 / < -0.2 |")
    print("|---|---|---|---|---|---|---|")
    for name, where, paper, inside in REGIONS:
        values = [p for l, s, p in data if inside(l, s)]
        rng, med = stats(values)
        print(f"| {name} | {where} | {paper} | {len(values)} | {rng} | {med} | {split(values)} |")
    outside = [p for l, s, p in data if not any(r[3](l, s) for r in REGIONS)]
    rng, med = stats(outside)
    print(f"| none | between the regions | - | {len(outside)} | {rng} | {med} | {split(outside)} |")


def fig3(path):
    data = [(float(r["mu_l"]), float(r["mu_s"]), float(r["phi_av"])) for r in rows(path)]
    print(f"{len(data)} finished points.\n")
    print("| friction | paper | points | Phi_av range | median | > +0.2 / within 0.2 / < -0.2 |")
    print("|---|---|---|---|---|---|")
    groups = [
        ("high: mu_L, mu_S >= 1", "parallel (> 0)", lambda a, b: a >= 1 - EPS and b >= 1 - EPS),
        ("low: mu_L, mu_S <= 0.1", "perpendicular (< 0)", lambda a, b: a <= 0.1 + EPS and b <= 0.1 + EPS),
        ("mu_S >= 1, any mu_L", "-", lambda a, b: b >= 1 - EPS),
        ("mu_S <= 0.1, any mu_L", "-", lambda a, b: b <= 0.1 + EPS),
    ]
    for name, paper, inside in groups:
        values = [p for a, b, p in data if inside(a, b)]
        rng, med = stats(values)
        print(f"| {name} | {paper} | {len(values)} | {rng} | {med} | {split(values)} |")


def replicates(path):
    by_point = {}
    for r in rows(path):
        by_point.setdefault((float(r["rho_l"]), float(r["rho_s"])), []).append(
            (int(float(r["replicate"])), float(r["phi_av"])))
    print("| (rho_L, rho_S) | region | seeds | mean | sd | values |")
    print("|---|---|---|---|---|---|")
    for (l, s), reps in sorted(by_point.items()):
        values = [p for _, p in sorted(reps)]
        region = " ".join(r[0] for r in REGIONS if r[3](l, s)) or "-"
        sd = f"{statistics.stdev(values):.2f}" if len(values) > 1 else "-"
        print(f"| ({l:.2f}, {s:.2f}) | {region} | {len(values)} | {statistics.mean(values):+.2f} "
              f"| {sd} | {', '.join(f'{v:+.2f}' for v in values)} |")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("fig2", "fig3", "replicates"):
        sys.exit(__doc__)
    {"fig2": fig2, "fig3": fig3, "replicates": replicates}[sys.argv[1]](sys.argv[2])
