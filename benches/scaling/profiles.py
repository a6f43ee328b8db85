"""Compares kiln binaries built with different profiles or flags on the same bakes: rounds
alternate between the binaries (so a change in the machine's load falls on all of them), the
best and the median of the rounds are printed, and every light-map EXR is compared byte for
byte with the first binary's.

    python3 benches/scaling/profiles.py ROUNDS NAME=BINARY ...
    python3 benches/scaling/profiles.py 5 release=target/release/kiln dist=target/dist/kiln

Each bake runs through `/work/bin/slot` when it exists. The results go to
benches/scaling/results/profiles.jsonl, one JSON object per bake.
"""

import filecmp
import json
import os
import statistics
import sys
import time
from pathlib import Path

SLOT = Path("/work/bin/slot")
WORK = Path("/tmp/kiln-profiles")
RESULTS = Path(__file__).parent / "results"
# The bakes: the default Cornell box, and a medium scene (sun-room, default quality).
CASES = {
    "cornell-box": [],
    "sun-room": ["scenes/sun-room.gltf"],
}


def load_average():
    return float(Path("/proc/loadavg").read_text().split()[0])


def bake(binary, scene_args, out):
    argv = [binary, "-q", "bake", *scene_args, "--out", str(out), "--force"]
    prefix = [str(SLOT)] if SLOT.exists() else []
    before = load_average()
    start = time.monotonic()
    pid = os.spawnv(os.P_NOWAIT, (prefix + argv)[0], prefix + argv)
    _, status, usage = os.wait4(pid, 0)
    wall = time.monotonic() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(argv)}")
    report = json.loads((out / "report.json").read_text())
    return dict(
        wall_s=round(wall, 3),
        user_s=round(usage.ru_utime, 3),
        load_before=before,
        load_after=load_average(),
        stages={s["stage"]: s["seconds"] for s in report["stages"]},
    )


def exrs(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*.exr"))


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    rounds = int(sys.argv[1])
    binaries = dict(arg.split("=", 1) for arg in sys.argv[2:])
    RESULTS.mkdir(exist_ok=True)
    records = []
    for case, scene_args in CASES.items():
        for round_ in range(rounds):
            # Alternate the order too, so neither binary always runs first.
            names = list(binaries) if round_ % 2 == 0 else list(reversed(binaries))
            for name in names:
                out = WORK / case / name
                record = bake(binaries[name], scene_args, out)
                record.update(case=case, binary=name, round=round_)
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
    with open(RESULTS / "profiles.jsonl", "w") as f:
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
