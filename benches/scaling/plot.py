"""Draws the scaling figures from what sweep.py measured (benches/scaling/results/*.jsonl) and
prints their tables in Markdown, for BENCHMARKS.md.

    pip install matplotlib    # once
    python3 benches/scaling/plot.py

Writes benches/scaling/SWEEP.svg for each sweep measured: each stage's seconds (report.json)
and the process's wall seconds against the sweep's size, on log-log axes, with a line of
slope 1 (time proportional to size) for reference; and threads.svg, each stage's speed-up
from 1 thread to 2.
"""

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("svg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).parent
RESULTS = HERE / "results"

# What each sweep varies: the record's field and the axis label.
SIZES = {
    "triangles": ("triangles", "triangles drawn (city subsets, preview)"),
    "photons": ("photons", "photons emitted (Cornell box, preview)"),
    "texels": ("covered_texels", "covered texels (Cornell box, preview)"),
    "patches": ("patches", "radiosity patches (Cornell box, hemicube 128, shooting)"),
    "pixels": ("pixels", "pixels rendered (Cornell box, 4 spp)"),
}
# What else each sweep's table shows: the record's fields beside the size.
CONTEXT = {
    "triangles": ["covered_texels", "cache_records"],
    "photons": ["stored_photons", "peak_memory_mib"],
    "texels": ["atlas_texels", "pages", "peak_memory_mib"],
    "patches": ["shots"],
    "pixels": [],
}
# Stages shorter than this at every size are left out of a figure.
MIN_STAGE_SECONDS = 0.05
# The thread-scaling table and figure keep stages at least this long on one thread.
MIN_THREAD_STAGE_SECONDS = 1.0
TARGET_SPEEDUP = 1.8

plt.rcParams["svg.hashsalt"] = "kiln-scaling"
plt.rcParams["font.size"] = 9


def read(sweep):
    path = RESULTS / f"{sweep}.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line]


def slope(xs, ys):
    """The least-squares slope of log y against log x: the exponent of a power law."""
    lx = [math.log(x) for x in xs]
    ly = [math.log(max(y, 1e-4)) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    den = sum((a - mx) ** 2 for a in lx)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / den


def load_range(records):
    loads = [r["load_before"] for r in records] + [r["load_after"] for r in records]
    return f"load {min(loads):.1f}-{max(loads):.1f}"


def plot_sweep(sweep, records):
    field, label = SIZES[sweep]
    records = sorted(records, key=lambda r: r[field])
    xs = [r[field] for r in records]
    stages = [
        s
        for s in records[-1]["stages"]
        if max(r["stages"].get(s, 0) for r in records) >= MIN_STAGE_SECONDS
    ]
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    for stage in stages:
        ax.plot(xs, [max(r["stages"].get(stage, 0), 1e-3) for r in records], "o-", label=stage)
    walls = [r["wall_s"] for r in records]
    ax.plot(xs, walls, "k^--", label="process wall")
    ax.plot(xs, [walls[-1] * x / xs[-1] for x in xs], ":", color="grey", label="∝ size")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel("seconds")
    ax.set_title(f"kiln {sweep}: 2 threads, {load_range(records)}, commit {records[0]['commit']}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / f"{sweep}.svg", metadata={"Date": None})
    plt.close(fig)

    print(f"\n### {sweep}\n")
    context = CONTEXT[sweep]
    print(f"| {field} | " + " | ".join(context + stages) + " | wall | load avg |")
    print("|---" * (len(context) + len(stages) + 3) + "|")
    for r in records:
        cells = [f"{r[c]:,.0f}" if c in r else "" for c in context]
        cells += [f"{r['stages'].get(s, 0):.2f}" for s in stages]
        load = f"{r['load_before']:.1f}-{r['load_after']:.1f}"
        print(f"| {r[field]:,} | " + " | ".join(cells) + f" | {r['wall_s']:.1f} | {load} |")
    top = records[-3:]
    exps = [
        f"{s} {slope([r[field] for r in top], [r['stages'].get(s, 0) for r in top]):.2f}"
        for s in stages
        if top[-1]["stages"].get(s, 0) >= MIN_STAGE_SECONDS
    ]
    print("\nPower-law exponent over the three largest sizes: " + ", ".join(exps))


def plot_threads(records):
    """Best of the rounds per case, thread count and stage; the speed-up 1 -> 2."""
    best = {}
    for r in records:
        for stage, seconds in r["stages"].items():
            key = (r["case"], stage, r["threads"])
            best[key] = min(best.get(key, math.inf), seconds)
        key = (r["case"], "process wall", r["threads"])
        best[key] = min(best.get(key, math.inf), r["wall_s"])
    rows = []
    for case, stage, threads in best:
        if threads == 1 and best[(case, stage, 1)] >= MIN_THREAD_STAGE_SECONDS:
            one, two = best[(case, stage, 1)], best[(case, stage, 2)]
            rows.append((case, stage, one, two, one / two))
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    labels = [f"{case}: {stage}" for case, stage, *_ in rows]
    ax.barh(labels, [row[4] for row in rows], color="tab:blue")
    ax.axvline(TARGET_SPEEDUP, color="tab:red", ls="--", label=f"target {TARGET_SPEEDUP}x")
    ax.axvline(2.0, color="grey", ls=":", label="2x (ideal)")
    ax.set_xlim(0, 2.2)
    ax.invert_yaxis()
    ax.set_xlabel("speed-up, --threads 1 -> 2 (best of rounds)")
    ax.set_title(f"kiln: 2 threads against 1, {load_range(records)}")
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left")
    fig.tight_layout()
    fig.savefig(HERE / "threads.svg", metadata={"Date": None})
    plt.close(fig)

    print("\n### threads\n")
    print("| case | stage | 1 thread | 2 threads | speed-up | efficiency |")
    print("|---|---|---|---|---|---|")
    for case, stage, one, two, up in rows:
        print(f"| {case} | {stage} | {one:.2f} s | {two:.2f} s | {up:.2f}x | {up / 2:.0%} |")
    print(f"\n{load_range(records)}, commit {records[0]['commit']}")


def main():
    for sweep in SIZES:
        records = read(sweep)
        if records:
            plot_sweep(sweep, records)
    records = read("threads")
    if records:
        plot_threads(records)


if __name__ == "__main__":
    main()
