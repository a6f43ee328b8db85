"""Compares kiln binaries built with different profiles or flags on the same bakes: rounds
alternate between the binaries (so a change in the machine's load falls on all of them), the
best and the median of the rounds are printed, and every light-map EXR is compared byte for
byte with the first binary's.

    python3 benches/scaling/profiles.py [--slots N] ROUNDS NAME=BINARY ...
    python3 benches/scaling/profiles.py 5 release=target/release/kiln dist=target/dist/kiln

Each bake runs through `/work/bin/slot` when it exists, holding N of its slots (default 1; 2
keeps other heavy jobs off the two cores while it runs). The results go to
benches/scaling/results/profiles-N-slot.jsonl, one JSON object per bake.
"""

import filecmp
import json
import statistics
import subprocess
import sys
from pathlib import Path

SLOT = Path("/work/bin/slot")
WORK = Path("/tmp/kiln-profiles")
RESULTS = Path(__file__).parent / "results"
CITY_SUBSET = Path(__file__).parent / "city_subset.py"
# The medium scene: 100 of the city's buildings (366,168 triangles), written by city_subset.py.
CITY_100 = WORK / "city-100.glb"
# The bakes: the default Cornell box, and the medium scene at preview quality.
CASES = {
    "cornell-box": [],
    "city-100": [str(CITY_100), "--quality", "preview"],
}


def load_average():
    return float(Path("/proc/loadavg").read_text().split()[0])


def bake(binary, scene_args, out, slots):
    """One bake: its wall and user CPU seconds timed inside the slot (the wait for one is not
    counted), the load average around it and its report's stage seconds."""
    argv = [binary, "-q", "bake", *scene_args, "--out", str(out), "--force"]
    prefix = [str(SLOT)] * slots if SLOT.exists() else []
    times = WORK / "time.txt"
    timer = ["/usr/bin/time", "-f", "%e %U", "-o", str(times)]
    before = load_average()
    subprocess.run(prefix + timer + argv, check=True)
    wall, user = (float(t) for t in times.read_text().split()[-2:])
    report = json.loads((out / "report.json").read_text())
    return dict(
        wall_s=wall,
        user_s=user,
        load_before=before,
        load_after=load_average(),
        stages={s["stage"]: s["seconds"] for s in report["stages"]},
    )


def exrs(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*.exr"))


def main():
    args = sys.argv[1:]
    slots = 1
    if args[:1] == ["--slots"]:
        slots, args = int(args[1]), args[2:]
    if len(args) < 2:
        raise SystemExit(__doc__)
    rounds = int(args[0])
    binaries = dict(arg.split("=", 1) for arg in args[1:])
    RESULTS.mkdir(exist_ok=True)
    WORK.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, str(CITY_SUBSET), "100", str(CITY_100)], check=True)
    records = []
    for case, scene_args in CASES.items():
        for round_ in range(rounds):
            # Alternate the order too, so neither binary always runs first.
            names = list(binaries) if round_ % 2 == 0 else list(reversed(binaries))
            for name in names:
                out = WORK / case / name
                record = bake(binaries[name], scene_args, out, slots)
                record.update(case=case, binary=name, round=round_, slots=slots)
                records.append(record)
                print(
                    f"{case} {name}: {record['wall_s']:.2f} s wall, "
                    f"load {record['load_before']}-{record['load_after']}",
                    flush=True,
                )
        first = next(iter(binaries))
        reference = WORK / case / first
        for name in binaries:
            folder = WORK / case / name
            same = all(
                filecmp.cmp(reference / f, folder / f, shallow=False) for f in exrs(reference)
            )
            print(f"{case} {name}: {len(exrs(folder))} EXRs, same bytes as {first}: {same}")
    with open(RESULTS / f"profiles-{slots}-slot.jsonl", "w") as f:
        for record in records:
            f.write(json.dumps(record) + "\n")
    print("\n| scene | binary | best wall | median wall | best light map | load |")
    print("|---|---|---|---|---|---|")
    for case in CASES:
        for name in binaries:
            mine = [r for r in records if r["case"] == case and r["binary"] == name]
            walls = [r["wall_s"] for r in mine]
            light = min(r["stages"].get("light map", 0) for r in mine)
            loads = [r["load_before"] for r in mine] + [r["load_after"] for r in mine]
            print(
                f"| {case} | {name} | {min(walls):.2f} s | {statistics.median(walls):.2f} s "
                f"| {light:.2f} s | {min(loads):.1f}-{max(loads):.1f} |"
            )


if __name__ == "__main__":
    main()
