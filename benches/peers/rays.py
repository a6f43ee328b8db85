#!/usr/bin/env python3
"""Rays per second, kiln against Embree, on the same triangles and the same rays.

kiln's side is `examples/peer_rays.rs`: `export` writes a scene's drawn triangles (through
kiln's glTF loader), a camera ray set and a cosine bounce ray set (drawn as benches/rays.rs
draws them) and kiln's own hits; `time` builds kiln's BVH and times it on those rays.

Embree's side is Embree 4 through the `embreex` package: one triangle-soup geometry built from
triangles.f32, `EmbreeScene.run(origins, dirs, query=...)`. That call is a Cython loop over
the rays that makes one `rtcIntersect1` (query INTERSECT, output=1: t, u, v, Ng, primID,
geomID per ray) or one `rtcOccluded1` (query OCCLUDED) per ray, with tnear = 0 and tfar = 1e37,
holding the GIL. Two threads are therefore two forked processes sharing the committed scene
(copy on write), each tracing one half of the rays; their wall time runs from the first
start to the last finish. kiln's side makes one `Bvh::closest_hit` / `Bvh::occluded` call per
ray, 0 < t < inf, in chunks of 4096 rays over a rayon pool of 1 or 2 threads.

Rounds alternate: a kiln process (fresh load, build and timing), then an Embree round, so
that a change of machine load falls on both. Each figure is the best of all rounds (each
round itself the best of --repeats passes). Run it holding a slot:

    /work/bin/slot python3 benches/peers/rays.py --rounds 5

Prints a Markdown table (Mrays/s) and the fraction of rays on which Embree agrees with kiln,
and writes every measurement to --json.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import embreex
import embreex.mesh_construction
import embreex.rtcore_scene

REPO = Path(__file__).resolve().parents[2]
KILN = REPO / "target" / "release" / "examples" / "peer_rays"
SCENES = {"city": "scenes/city.glb", "cornell-spheres": "scenes/cornell-spheres.gltf"}
SETS = ["camera", "bounce"]
QUERIES = {"closest": "INTERSECT", "occluded": "OCCLUDED"}
THREADS = [1, 2]


def read_rays(d, name):
    r = np.fromfile(d / f"{name}.rays.f32", "<f4").reshape(-1, 6)
    return np.ascontiguousarray(r[:, :3]), np.ascontiguousarray(r[:, 3:])


def embree_scene(triangles, robust):
    """An Embree scene over the triangle soup, committed; and the commit's wall time."""
    scene = embreex.rtcore_scene.EmbreeScene(robust=robust)
    embreex.mesh_construction.TriangleMesh(scene, triangles)
    one = np.zeros((1, 3), np.float32)
    start = time.perf_counter()
    scene.run(one, one + 1, query="OCCLUDED")  # the first call commits (builds) the scene
    return scene, time.perf_counter() - start


def trace(scene, origins, dirs, query):
    if query == "INTERSECT":
        return scene.run(origins, dirs, query=query, output=1)["primID"]
    return scene.run(origins, dirs, query=query)


class Workers:
    """Processes forked once after the Embree scenes are committed (sharing them copy on
    write), each tracing its share of a ray set on command, so that a timed pass pays no fork."""

    def __init__(self, count, scenes, rays):
        self.links = []
        for index in range(count):
            to_child, from_parent = os.pipe()
            to_parent, from_child = os.pipe()
            if os.fork() == 0:
                os.close(from_parent)
                os.close(to_parent)
                self.serve(index, count, scenes, rays, to_child, from_child)
            os.close(to_child)
            os.close(from_child)
            self.links.append((from_parent, to_parent))

    @staticmethod
    def serve(index, count, scenes, rays, commands, answers):
        with os.fdopen(commands) as inbox:
            for line in inbox:
                engine, name, query = line.split()
                origins, dirs = (np.array_split(a, count)[index] for a in rays[name])
                start = time.perf_counter()
                trace(scenes[engine], origins, dirs, query)
                os.write(answers, np.array([start, time.perf_counter()]).tobytes())
        os._exit(0)

    def seconds(self, engine, name, query):
        """Wall time of one pass over all rays: first start to last finish."""
        for command, _ in self.links:
            os.write(command, f"{engine} {name} {query}\n".encode())
        spans = [np.frombuffer(os.read(answer, 16), np.float64) for _, answer in self.links]
        return max(s[1] for s in spans) - min(s[0] for s in spans)

    def close(self):
        for command, answer in self.links:
            os.close(command)
            os.close(answer)
        for _ in self.links:
            os.wait()


def embree_seconds(scenes, workers, rays, engine, name, query):
    """Wall time of one pass over all rays: in this process (1 thread) or on the workers."""
    if workers is None:
        origins, dirs = rays[name]
        start = time.perf_counter()
        trace(scenes[engine], origins, dirs, query)
        return time.perf_counter() - start
    return workers.seconds(engine, name, query)


def agreement(d, name, origins, dirs, scene):
    """Fractions of rays on which Embree answers as kiln did (see the README)."""
    kiln_id = np.fromfile(d / f"{name}.closest.i32", "<i4")
    kiln_t = np.fromfile(d / f"{name}.t.f32", "<f4")
    kiln_occ = np.fromfile(d / f"{name}.occluded.u8", np.uint8).astype(bool)
    hit = scene.run(origins, dirs, query="INTERSECT", output=1)
    occ = scene.run(origins, dirs, query="OCCLUDED") == 0
    same_id = hit["primID"] == kiln_id
    both_hit = (hit["primID"] >= 0) & (kiln_id >= 0)
    close = np.abs(hit["tfar"] - np.where(both_hit, kiln_t, 0)) <= 1e-4 * hit["tfar"]
    same_t = same_id | (both_hit & close)
    return {
        "same_triangle": float(same_id.mean()),
        "same_t": float(same_t.mean()),
        "same_occluded": float((occ == kiln_occ).mean()),
        # Embree's tnear = 0 is inclusive, kiln's t > 0 is not: a spawned origin lying exactly
        # on another triangle is a hit at t = 0 for Embree only.
        "differ_embree_t0": int(((hit["primID"] != kiln_id) & (hit["tfar"] == 0)).sum()),
        "differ": int((~same_id).sum()),
        "kiln_hits": int((kiln_id >= 0).sum()),
        "embree_hits": int((hit["primID"] >= 0).sum()),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", nargs="*", default=list(SCENES))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3, help="passes per round; the best counts")
    ap.add_argument("--rays", type=int, default=1 << 18, help="rays per set")
    ap.add_argument("--dir", type=Path, default=Path("/tmp/kiln-peers/rays"))
    ap.add_argument("--json", type=Path, default=Path("/tmp/kiln-peers/rays.json"))
    args = ap.parse_args()
    if not KILN.exists():
        sys.exit(f"{KILN} is missing: cargo build --release --example peer_rays")
    results = {"embree_version": embreex.__version__ if hasattr(embreex, "__version__") else "",
               "load": [], "scenes": {}}
    for scene_name in args.scenes:
        d = args.dir / scene_name
        subprocess.run([KILN, "export", REPO / SCENES[scene_name], d, "--rays", str(args.rays)],
                       check=True)
        triangles = np.fromfile(d / "triangles.f32", "<f4").reshape(-1, 3, 3)
        rays = {name: read_rays(d, name) for name in SETS}
        best = {}  # (engine, set, query, threads) -> seconds
        builds = {}

        def keep(key, seconds):
            best[key] = min(best.get(key, np.inf), seconds)

        variants = {"embree": True, "embree-nonrobust": False}
        scenes = {}
        for engine, robust in variants.items():
            scenes[engine], seconds = embree_scene(triangles, robust)
            builds[engine] = seconds
        pools = {1: None, 2: Workers(2, scenes, rays)}
        for _ in range(args.rounds):
            results["load"].append(os.getloadavg()[0])
            out = subprocess.run([KILN, "time", REPO / SCENES[scene_name], d,
                                  "--repeats", str(args.repeats)],
                                 check=True, capture_output=True, text=True).stdout
            for line in out.splitlines():
                m = json.loads(line)
                if m["what"] == "trace":
                    keep(("kiln", m["set"], m["query"], m["threads"]), m["seconds"])
                else:
                    builds[f"kiln-{m['threads']}t"] = min(
                        builds.get(f"kiln-{m['threads']}t", np.inf), m["seconds"])
            for engine in scenes:
                for name in SETS:
                    for query, embree_query in QUERIES.items():
                        for threads in THREADS:
                            for _ in range(args.repeats):
                                keep((engine, name, query, threads),
                                     embree_seconds(scenes, pools[threads], rays, engine, name,
                                                    embree_query))
        pools[2].close()
        agree = {name: agreement(d, name, *rays[name], scenes["embree"]) for name in SETS}
        results["scenes"][scene_name] = {
            "triangles": len(triangles),
            "rays": {name: len(rays[name][0]) for name in SETS},
            "build_seconds": builds,
            "mrays": {"/".join(map(str, k)): len(rays[k[1]][0]) / s / 1e6
                      for k, s in best.items()},
            "agreement": agree,
        }
        results["load"].append(os.getloadavg()[0])
        print(f"\n{scene_name}: {len(triangles)} triangles; build kiln "
              f"{builds['kiln-1t']:.3f} s (1 thread) {builds['kiln-2t']:.3f} s (2), Embree "
              f"{builds['embree']:.3f} s (robust), {builds['embree-nonrobust']:.3f} s (not)")
        print("| rays | query | threads | kiln Mrays/s | Embree Mrays/s | kiln / Embree "
              "| Embree non-robust Mrays/s |")
        print("|---|---|---|---|---|---|---|")
        for name in SETS:
            for query in QUERIES:
                for threads in THREADS:
                    n = len(rays[name][0])
                    k, e, f = (n / best[(engine, name, query, threads)] / 1e6
                               for engine in ["kiln", "embree", "embree-nonrobust"])
                    print(f"| {name} | {query} | {threads} | {k:.2f} | {e:.2f} | {k / e:.2f} "
                          f"| {f:.2f} |")
        for name, a in agree.items():
            print(f"{name}: same triangle {a['same_triangle']:.5f}, same t "
                  f"{a['same_t']:.5f}, same occlusion {a['same_occluded']:.5f} "
                  f"(hits: kiln {a['kiln_hits']}, Embree {a['embree_hits']}; of the "
                  f"{a['differ']} that differ, {a['differ_embree_t0']} are Embree hits at t = 0)")
    print(f"\nload (1-minute average, each round): {' '.join(f'{x:.2f}' for x in results['load'])}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
