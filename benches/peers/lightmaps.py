#!/usr/bin/env python3
"""The Cornell box's light map, kiln against Blender Cycles' bake, at equal error.

Runs `kiln bake` at each --quality (seed 1) and Cycles' bake (`cycles_bake.py`, in a process
of its own per bake) at each sample count, alternately, into kiln's atlas: Cycles bakes the
.glb that kiln's default bake writes, whose TEXCOORD_1 is kiln's atlas, so both maps compare
texel by texel. Each map is compared with a converged kiln reference: the mean of --reference
bakes (`kiln bake --quality production --seed 11..14`, made here when missing).

Error: luminance of irradiance E, relative to the reference's, on the texels both engines
bake, one texel in from every chart edge (where the two sample a texel's footprint
differently), off the emitter (Cycles' diffuse bake divides by the albedo, and the light's
is 1e-4), off texels that Cycles' highest sample count leaves black (their centre lies in
the dark, part of their footprint does not), where the reference is above 2% of its median:
mean (bias), RMS and 95th
percentile of |error|. The highest sample count also goes against the other Cycles bakes, as
their noise-only error. The equal-error speed-up of kiln over Cycles is
t_cycles (err_cycles / err_kiln)^2 / t_kiln: the time Cycles would need to reach kiln's error
if its error falls as 1 / sqrt(samples). Times are wall seconds: kiln's whole `kiln bake`
(load to output), Cycles' `bpy.ops.object.bake` (scene sync, BVH and bake). Run it holding a
slot:

    /work/bin/slot python3 benches/peers/lightmaps.py
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import OpenEXR
from scipy import ndimage

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def read_exr(path):
    return OpenEXR.File(str(path)).channels()["RGBA"].pixels.astype(np.float64)


def luminance(rgb):
    return 0.2126 * rgb[..., 0] + 0.7152 * rgb[..., 1] + 0.0722 * rgb[..., 2]


def kiln_bake(kiln, scene, out, quality, seed, threads):
    """Runs `kiln bake`; its wall time in seconds and its report."""
    start = time.perf_counter()
    subprocess.run([kiln, "bake", scene, "--out", out, "--force", "--quiet", "--quality", quality,
                    "--seed", str(seed), "--threads", str(threads)], check=True)
    seconds = time.perf_counter() - start
    return seconds, json.loads((out / "report.json").read_text())


def cycles_bake(glb, out, size, samples, threads):
    subprocess.run([sys.executable, HERE / "cycles_bake.py", glb, out, "--size", *map(str, size),
                    "--samples", str(samples), "--threads", str(threads)], check=True,
                   stdout=subprocess.DEVNULL)
    return read_cycles(out)


def read_cycles(path):
    """A `cycles_bake.py` result: seconds, luminance, baked texels, emitter texels."""
    result = np.load(path)
    return (float(result["seconds"]), luminance(result["irradiance"]), result["baked"],
            result["emitter"])


def errors(map_, against, reference, mask):
    """Error of `map_` against `against`, relative to the reference's luminance."""
    e = (map_[mask] - against[mask]) / reference[mask]
    return {"mean": float(e.mean()), "rms": float(np.sqrt((e ** 2).mean())),
            "p95": float(np.percentile(np.abs(e), 95))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kiln", type=Path, default=REPO / "target" / "release" / "kiln")
    ap.add_argument("--scene", type=Path, default=REPO / "scenes" / "cornell-box.gltf")
    ap.add_argument("--out", type=Path, default=Path("/tmp/kiln-peers/lightmaps"))
    ap.add_argument("--reference", type=Path, nargs="*",
                    default=[Path(f"/tmp/kiln-peers/reference/seed-{s}") for s in (11, 12, 13, 14)])
    ap.add_argument("--qualities", nargs="*", default=["preview", "default", "production"])
    ap.add_argument("--samples", type=int, nargs="*", default=[16, 64, 256, 1024],
                    help="Cycles' samples per texel; the last is also its own reference")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reuse", action="store_true",
                    help="keep the bakes already in --out (their recorded seconds) and compare")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for ref in args.reference:
        if not (ref / "photon" / "total.exr").exists():
            seed = int(ref.name.rsplit("-", 1)[-1])
            print(f"making reference {ref} (production, seed {seed})", flush=True)
            kiln_bake(args.kiln, args.scene, ref, "production", seed, args.threads)
    reference_rgba = np.mean([read_exr(r / "photon" / "total.exr") for r in args.reference], axis=0)
    reference = luminance(reference_rgba[..., :3])
    covered = reference_rgba[..., 3] > 0.5
    size = (reference.shape[1], reference.shape[0])

    runs = []  # (engine, setting, seconds, luminance map, mask of texels it baked)
    kiln_runs = list(args.qualities)
    cycles_runs = list(args.samples)
    glb = None
    load = [os.getloadavg()[0]]
    while kiln_runs or cycles_runs:
        if kiln_runs:
            quality = kiln_runs.pop(0)
            out = args.out / f"kiln-{quality}"
            if args.reuse and (out / "report.json").exists():
                report = json.loads((out / "report.json").read_text())
                seconds = report["seconds"]
            else:
                seconds, report = kiln_bake(args.kiln, args.scene, out, quality, 1, args.threads)
            total = read_exr(out / "photon" / "total.exr")
            runs.append(("kiln", quality, seconds, luminance(total[..., :3]), total[..., 3] > 0.5))
            glb = glb or out / "scene.glb"
            print(f"kiln {quality}: {seconds:.2f} s (report {report['seconds']:.2f} s)", flush=True)
            load.append(os.getloadavg()[0])
        if cycles_runs and glb:
            samples = cycles_runs.pop(0)
            out = args.out / f"cycles-{samples}.npz"
            if args.reuse and out.exists():
                seconds, lum, baked, emitter = read_cycles(out)
            else:
                seconds, lum, baked, emitter = cycles_bake(glb, out, size, samples, args.threads)
            runs.append(("cycles", samples, seconds, lum, baked))
            print(f"cycles {samples} samples: {seconds:.2f} s", flush=True)
            load.append(os.getloadavg()[0])

    baked_by_all = covered.copy()
    for *_, baked in runs:
        baked_by_all &= baked
    cycles_high = [r for r in runs if r[0] == "cycles"][-1]
    # Texels Cycles leaves black at its highest count: the centre, which Cycles bakes, lies in
    # the dark (under a block's edge) while part of the footprint, which kiln bakes, is lit.
    mask = (ndimage.binary_erosion(baked_by_all) & ~emitter & (cycles_high[3] > 0)
            & (reference > 0.02 * np.median(reference[covered])))
    table = []
    for engine, setting, seconds, lum, _ in runs:
        row = {"engine": engine, "setting": setting, "seconds": seconds,
               "against_kiln_reference": errors(lum, reference, reference, mask)}
        if engine == "cycles" and setting != cycles_high[1]:
            row["against_cycles_high"] = errors(lum, cycles_high[3], reference, mask)
        table.append(row)
    kiln_default = next(r for r in table if r["engine"] == "kiln" and r["setting"] == "default")
    for row in table:
        if row["engine"] == "cycles":
            for k in (r for r in table if r["engine"] == "kiln"):
                row[f"speedup_vs_kiln_{k['setting']}"] = (
                    row["seconds"] * (row["against_kiln_reference"]["rms"]
                                      / k["against_kiln_reference"]["rms"]) ** 2 / k["seconds"])

    print(f"\n{int(mask.sum())} texels compared ({int(covered.sum())} covered); reference: "
          f"mean of {len(args.reference)} production bakes; load {' '.join(f'{x:.2f}' for x in load)}")
    print("| engine | setting | seconds | mean error | RMS error | p95 error "
          "| RMS against Cycles' highest | equal-error speed-up of kiln default |")
    print("|---|---|---|---|---|---|---|---|")
    for row in table:
        e = row["against_kiln_reference"]
        own = row.get("against_cycles_high", {}).get("rms")
        speedup = row.get("speedup_vs_kiln_default")
        print(f"| {row['engine']} | {row['setting']} | {row['seconds']:.2f} | {e['mean'] * 100:+.2f}% "
              f"| {e['rms'] * 100:.2f}% | {e['p95'] * 100:.2f}% "
              f"| {'' if own is None else f'{own * 100:.2f}%'} "
              f"| {'' if speedup is None else f'{speedup:.1f}×'} |")
    (args.out / "lightmaps.json").write_text(json.dumps(
        {"texels": int(mask.sum()), "load": load, "runs": table,
         "kiln_default_rms": kiln_default["against_kiln_reference"]["rms"]}, indent=1))


if __name__ == "__main__":
    main()
