"""Measures how kiln's time grows with the size of its input, and its speed-up from one thread
to two. Every run is one `kiln bake` or `kiln render` process; its per-stage seconds come from
kiln's own report (`report.json` -> `stages`; a render's JSON -> `stats.seconds`).

    python3 benches/scaling/sweep.py [SWEEP ...]     # from the repository root
    python3 benches/scaling/plot.py                  # the figures, from what this wrote

The sweeps (all of them when none is named):

    triangles  subsets of scenes/city.glb (city_subset.py), preview quality, default density
    photons    the Cornell box, preview quality, --photons 1e5 .. 2e7
    texels     the Cornell box, preview quality, --texels-per-unit 87.5 .. 2800
    patches    the Cornell box, --method radiosity, --patch-size 0.2 .. 0.025 m
    pixels     `kiln render` of the default Cornell bake, 128^2 .. 4096^2 pixels, 4 spp
    threads    a mid-sized case of each at --threads 1 and 2, alternating, best of 2 rounds

Each sweep writes benches/scaling/results/SWEEP.jsonl (one JSON object per run: the sizes,
the stage seconds, the process's wall and CPU seconds, the 1-minute load average before and
after). Runs go through `/work/bin/slot` when it exists (a machine-wide limit on heavy jobs);
the thread runs take both of its slots, so that nothing else shares the two cores.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

KILN = Path("target/release/kiln")
SLOT = Path("/work/bin/slot")
WORK = Path("/tmp/kiln-scaling")
RESULTS = Path(__file__).parent / "results"
CITY_SUBSET = Path(__file__).parent / "city_subset.py"

# Buildings kept of the city's 358: 8 k to 1.2 M triangles drawn.
CITY_BUILDINGS = [0, 2, 8, 30, 100, 358]
PHOTONS = ["1e5", "3e5", "1e6", "3e6", "1e7", "2e7"]
# Texels per metre: the Cornell box's atlas from about 128^2 to two pages of 3148 x 2560.
TEXELS_PER_UNIT = [87.5, 175, 350, 700, 1400, 2800]
PATCH_SIZES = [0.2, 0.1, 0.05, 0.035, 0.025]
RENDER_SIDES = [128, 256, 512, 1024, 2048, 4096]
RENDER_SPP = 4


def load_average():
    """The 1-minute load average, as `uptime` prints it."""
    return float(Path("/proc/loadavg").read_text().split()[0])


def commit():
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return out.stdout.strip()


def run_timed(argv, slots):
    """Runs `argv` holding `slots` of the machine's slots (none when there is no slot script);
    returns its wall seconds and its user and system CPU seconds, timed inside the slot (the
    wait for one is not counted)."""
    prefix = [str(SLOT)] * slots if SLOT.exists() else []
    times = WORK / "time.txt"
    timer = ["/usr/bin/time", "-f", "%e %U %S", "-o", str(times)]
    subprocess.run(prefix + timer + argv, check=True, stdout=subprocess.DEVNULL)
    wall, user, system = (float(t) for t in times.read_text().split()[-3:])
    return wall, user, system


def measure(sweep, argv, out, slots=1, **meta):
    """One run of kiln: argv, then the record of its report in `out`'s JSON."""
    before = load_average()
    wall, user, system = run_timed(argv, slots)
    after = load_average()
    record = dict(
        sweep=sweep,
        argv=" ".join(argv),
        commit=commit(),
        wall_s=round(wall, 3),
        user_s=round(user, 3),
        sys_s=round(system, 3),
        load_before=before,
        load_after=after,
        **meta,
    )
    if out.suffix == ".json":
        render = json.loads(out.read_text())
        record.update(pixels=render["width"] * render["height"], spp=render["spp"])
        record["stages"] = {"render": render["stats"]["seconds"]}
    else:
        report = json.loads((out / "report.json").read_text())
        atlas = report["atlas"]
        record.update(
            triangles=report["triangles"],
            atlas_texels=atlas["width"] * atlas["height"] * atlas["pages"],
            covered_texels=atlas["covered_texels"],
            pages=atlas["pages"],
            peak_memory_mib=report["peak_memory_mib"],
        )
        if "photon" in report:
            record["photons"] = report["photon"]["photons"]["emitted"]
            record["stored_photons"] = report["photon"]["photons"]["stored_global"]
            record["cache_records"] = report["photon"]["bake"]["cache_records"]
        if "radiosity" in report:
            record["patches"] = report["radiosity"]["patches"]
            record["shots"] = report["radiosity"]["shots"]
        record["stages"] = {s["stage"]: s["seconds"] for s in report["stages"]}
    summary = ", ".join(f"{k} {v:.2f}" for k, v in record["stages"].items() if v >= 0.05)
    print(f"{sweep}: {wall:.1f} s wall, load {before}-{after}: {summary}", flush=True)
    return record


def bake(sweep, scene, args, threads=None, slots=1, **meta):
    out = WORK / sweep
    argv = [str(KILN), "-q", "bake", *([scene] if scene else []), "--out", str(out), "--force"]
    argv += args
    if threads:
        argv += ["--threads", str(threads)]
    return measure(sweep, argv, out, slots=slots, threads=threads or os.cpu_count(), **meta)


def render(sweep, side, threads=None, slots=1):
    out = WORK / f"{sweep}.exr"
    lightmaps = WORK / "render-bake"
    if not (lightmaps / "report.json").exists():
        subprocess.run(
            ([str(SLOT)] if SLOT.exists() else [])
            + [str(KILN), "-q", "bake", "--out", str(lightmaps), "--force"],
            check=True,
        )
    argv = [str(KILN), "-q", "render", "--lightmaps", str(lightmaps), "--out", str(out)]
    argv += ["--width", str(side), "--height", str(side), "--spp", str(RENDER_SPP)]
    if threads:
        argv += ["--threads", str(threads)]
    return measure(
        sweep, argv, out.with_suffix(".json"), slots=slots, threads=threads or os.cpu_count()
    )


def city(buildings):
    path = WORK / f"city-{buildings}.glb"
    if not path.exists():
        subprocess.run([sys.executable, str(CITY_SUBSET), str(buildings), str(path)], check=True)
    return str(path)


def sweep_triangles():
    return [
        bake("triangles", city(b), ["--quality", "preview"], buildings=b) for b in CITY_BUILDINGS
    ]


def sweep_photons():
    return [bake("photons", None, ["--quality", "preview", "--photons", n]) for n in PHOTONS]


def sweep_texels():
    return [
        bake("texels", None, ["--quality", "preview", "--texels-per-unit", str(t)])
        for t in TEXELS_PER_UNIT
    ]


def sweep_patches():
    return [
        bake("patches", None, ["--method", "radiosity", "--patch-size", str(p)], patch_size=p)
        for p in PATCH_SIZES
    ]


def sweep_pixels():
    return [render("pixels", side) for side in RENDER_SIDES]


def sweep_threads():
    """A mid-sized case of each sweep at 1 and 2 threads, alternating, holding both slots."""
    preview = ["--quality", "preview"]
    bakes = [
        ("city", city(100), preview),
        ("photons", None, preview + ["--photons", "3e6"]),
        ("texels", None, preview + ["--texels-per-unit", "700"]),
        ("patches", None, ["--method", "radiosity"]),
    ]
    cases = [
        (case, lambda t, scene=scene, args=args: bake("threads", scene, args, t, slots=2))
        for case, scene, args in bakes
    ]
    cases.append(("pixels", lambda t: render("threads", 1024, t, slots=2)))
    records = []
    for round_ in range(2):
        for case, run in cases:
            for threads in (1, 2) if round_ == 0 else (2, 1):
                record = run(threads)
                record.update(case=case, round=round_)
                records.append(record)
    return records


SWEEPS = {
    "triangles": sweep_triangles,
    "photons": sweep_photons,
    "texels": sweep_texels,
    "patches": sweep_patches,
    "pixels": sweep_pixels,
    "threads": sweep_threads,
}


def main():
    names = sys.argv[1:] or list(SWEEPS)
    unknown = [n for n in names if n not in SWEEPS]
    if unknown:
        raise SystemExit(f"unknown sweep {unknown}; the sweeps are {list(SWEEPS)}")
    if not KILN.exists():
        raise SystemExit(f"{KILN} is missing: cargo build --release first")
    WORK.mkdir(parents=True, exist_ok=True)
    RESULTS.mkdir(exist_ok=True)
    for name in names:
        records = SWEEPS[name]()
        with open(RESULTS / f"{name}.jsonl", "w") as f:
            for record in records:
                f.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main()
