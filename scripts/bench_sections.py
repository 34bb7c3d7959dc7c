#!/usr/bin/env python3
"""Per-layer section time: `nurbslice sections` (1 and 2 threads) against OCCT's BRepAlgoAPI_Section.

Usage:
  .venv/bin/python scripts/bench_sections.py [MODEL.step ...] [--bin target/release/nurbslice]
      [--layer-height 0.15] [--runs 3] [--out docs/bench_sections.md] [--json out/bench_sections.json]

Without models: every file in models/fixtures and models/real. For each model, in this one process:
  1. `nurbslice sections MODEL --layer-height H --json --threads 1` and `--threads 2`, back to back, --runs
     pairs; the time per layer is timing.slice_s / timing.layers from its JSON (median of the runs); the
     2-thread speedup is the median over the pairs of (1-thread time / 2-thread time), each pair measured
     under the same machine load; timing.prepare_s is reported next to it (one-off per model, not per layer);
  2. OCCT BRepAlgoAPI_Section (one thread, scripts/bench_occt_sections.py's `section`) on exactly the z
     values our JSON reports, each placed solid whose z range holds the plane, --runs times, median.
The z values OCCT would have picked (bench_occt_sections.py's rule) are compared with ours; the largest
difference goes in the JSON. Writes a markdown table to stdout and --out, raw numbers to --json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import occt_common as oc  # noqa: E402
from bench_occt_sections import section  # noqa: E402
from reference_sections import r, z_extent  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
NOTES_HEADING = "## Notes (hand-written; kept when the script regenerates this file)"
LONG_RUN_S = 20.0  # a side whose first run takes longer is run once
# The 2-thread speedup is measured on at least this much 1-thread slicing: below it thread wake-up,
# the timer and the shared machine's noise are of the order of the work itself (a 2 ms run of 30 cheap
# layers measured anything from 1.0x to 2.0x). Layer heights are divided by up to SPEEDUP_MAX_DIV to get it
# (at 64 the sphere's 4 us layers and nist_ftc_11, a plate 3 mm thick, still made jobs of only 10-20 ms).
SPEEDUP_MIN_S = 0.25
SPEEDUP_MAX_DIV = 1024
SPEEDUP_RUNS = 5


def run_ours(binary: Path, model: Path, h: float, threads: int) -> tuple[dict, list[float], float]:
    """One run of our sections command: its timing block, its z list, its wall time."""
    cmd = [str(binary), "sections", str(model), "--layer-height", f"{h}", "--json", "--threads", str(threads)]
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"nurbslice sections exit {p.returncode}: {p.stderr.strip()[-300:]}")
    j = json.loads(p.stdout)
    return j["timing"], [s["z"] for s in j["sections"]], wall


def ours(binary: Path, model: Path, h: float, runs: int) -> tuple[dict, dict, list[float]]:
    """Our sections command on 1 and 2 threads, `runs` pairs of runs (1 thread, then 2, back to back, so
    both runs of a pair see the same machine: the shared machine's speed drifts by up to 1.6x between
    minutes). Per side: median slice time, the z list, the timing block; and each pair's speedup."""
    sides = {t: {"slice": [], "prep": [], "load": [], "zs": None, "timing": None} for t in (1, 2)}
    pair_speedups = []
    for _ in range(runs):
        if sides[1]["slice"] and sides[1]["slice"][-1] > LONG_RUN_S:
            break
        pair = {}
        for t in (1, 2):
            timing, zs, wall = run_ours(binary, model, h, t)
            sd = sides[t]
            sd["slice"].append(timing["slice_s"])
            sd["prep"].append(timing.get("prepare_s", 0.0))
            sd["load"].append(timing.get("load_s", 0.0))
            sd["zs"], sd["timing"] = zs, dict(timing, wall_s=wall)
            pair[t] = timing["slice_s"]
        if pair[2] > 0:
            pair_speedups.append(pair[1] / pair[2])
    out = []
    for t in (1, 2):
        sd = sides[t]
        n = sd["timing"]["layers"] or len(sd["zs"])
        med = statistics.median(sd["slice"])
        out.append(
            {
                "threads": t,
                "layers": n,
                "zs": sd["zs"],
                "slice_runs_s": sd["slice"],
                "slice_s": med,
                "prepare_s": statistics.median(sd["prep"]),
                "load_s": statistics.median(sd["load"]),
                "ms_per_layer": 1000 * med / n if n else None,
                "threads_reported": sd["timing"].get("threads"),
            }
        )
    return out[0], out[1], pair_speedups


def run_pair(binary: Path, model: Path, h: float) -> float:
    """Two 1-thread runs of the same job started together: the slower one's slice time. Two processes
    that share nothing are the most a 2-core machine can give two threads of this work right now (the
    cores' shared caches, memory bus and, on a shared host, its other tenants included)."""
    cmd = [str(binary), "sections", str(model), "--layer-height", f"{h}", "--json", "--threads", "1"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [pr.communicate() for pr in procs]
    for pr, (_, err) in zip(procs, outs):
        if pr.returncode != 0:
            raise RuntimeError(f"nurbslice sections exit {pr.returncode}: {err.strip()[-300:]}")
    return max(json.loads(o)["timing"]["slice_s"] for o, _ in outs)


def speedup_job(binary: Path, model: Path, h: float, runs: int, o1: dict, o2: dict) -> dict:
    """The 2-thread speedup on a job of at least SPEEDUP_MIN_S of 1-thread slicing: at the bench's layer
    height H when its run is that long already, else at H / k with k the smallest integer (at most
    SPEEDUP_MAX_DIV) that should make it so. At least SPEEDUP_RUNS interleaved pairs (including those at H
    when k = 1); the speedup is the fastest 1-thread run over the fastest 2-thread run (the shared machine
    only ever adds time, and its slow spells last seconds: a pair's own ratio moved 1.2-2.3)."""
    t1 = o1["slice_s"]
    k = 1 if t1 >= SPEEDUP_MIN_S else min(SPEEDUP_MAX_DIV, max(2, math.ceil(SPEEDUP_MIN_S / max(t1, 1e-6))))
    s1, s2, layers = [], [], o1["layers"]
    if k == 1:
        s1, s2 = list(o1["slice_runs_s"]), list(o2["slice_runs_s"])
    more = max(0, SPEEDUP_RUNS - len(s1)) if k == 1 else max(runs, SPEEDUP_RUNS)
    if more:
        j1, j2, _ = ours(binary, model, h / k, more)
        s1 += j1["slice_runs_s"]
        s2 += j2["slice_runs_s"]
        layers = j1["layers"]
    # The machine's ceiling for this job, measured between the same kind of runs: 2 x (fastest 1-thread
    # run) / (fastest pair of 1-thread processes run side by side).
    sp = []
    for _ in range(SPEEDUP_RUNS):
        sp.append(run_pair(binary, model, h / k))
        j1, _, _ = ours(binary, model, h / k, 1)
        s1 += j1["slice_runs_s"]
    ceiling = 2 * min(s1) / min(sp) if min(sp) > 0 else None
    speedup = min(s1) / min(s2) if min(s2) > 0 else None
    return {"layer_height": h / k, "layers": layers, "slice_1t_s": min(s1), "slice_2t_s": min(s2),
            "runs_1t_s": s1, "runs_2t_s": s2, "pair_runs_s": sp, "speedup": speedup, "ceiling": ceiling,
            "of_ceiling": speedup / ceiling if speedup and ceiling else None}


def occt(model: Path, zs: list[float], runs: int) -> dict:
    t0 = time.perf_counter()
    m = oc.load_step(model)
    t_load = time.perf_counter() - t0
    bodies = [b.shape for b in m.bodies]
    if not bodies:
        raise RuntimeError("no solid")
    boxes = [oc.bbox(s) for s in bodies]
    ext = [z_extent(s, b) for s, b in zip(bodies, boxes)]
    # The z values bench_occt_sections.py would use, for the record.
    zmin = r(min(e[0] for e in ext))
    zmax = max(e[1] for e in ext)
    h = (zs[1] - zs[0]) if len(zs) > 1 else None
    own = []
    if h:
        k = 0
        while zmin + h * (k + 0.5) < zmax:
            own.append(zmin + h * (k + 0.5))
            k += 1
    dz = max((abs(a - b) for a, b in zip(own, zs)), default=None) if len(own) == len(zs) else None
    jobs = [[s for s, e in zip(bodies, ext) if e[0] - 1e-6 <= z <= e[1] + 1e-6] for z in zs]
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        for z, shapes in zip(zs, jobs):
            for s in shapes:
                section(s, z)
        times.append(time.perf_counter() - t)
        if times[-1] > LONG_RUN_S:
            break  # one run of a slow model is enough (and keeps the whole table under an hour)
    med = statistics.median(times)
    return {
        "load_s": t_load,
        "runs_s": times,
        "median_s": med,
        "ms_per_layer": 1000 * med / len(zs) if zs else None,
        "solids": len(bodies),
        "sections": sum(len(j) for j in jobs),
        "own_layers": len(own),
        "max_z_difference_vs_own_rule": dz,
    }


def fmt(x, d=3):
    return "-" if x is None else f"{x:.{d}f}"


def row(res: dict) -> str:
    name = Path(res["model"]).stem
    if "error" in res:
        msg = re.sub(r"\S+\.(?:step|stp|STEP|STP): ", "", res["error"])
        msg = msg.replace("RuntimeError: ", "").replace("nurbslice: error: ", "")
        return f"| {name} | FAILED: {msg[:160].replace('|', '/')} | | | | | | | | | |"
    o1, o2, oc_res = res["ours_1t"], res["ours_2t"], res["occt_1t"]
    ratio, speedup = res["ratio_1t"], res["speedup_2t"]
    job = res.get("job") or {}
    job_txt = "-" if job.get("speedup") is None else f"{job['speedup']:.2f} ({job['layers']} x {job['layer_height']:.3g} mm)"
    return (
        f"| {name} | {o1['layers']} | {fmt(o1['ms_per_layer'])} | {fmt(o2['ms_per_layer'])} | "
        f"{fmt(oc_res['ms_per_layer'])} | {'-' if ratio is None else f'{ratio:.2g}'} | {fmt(speedup, 2)} | "
        f"{job_txt} | {fmt(job.get('ceiling'), 2)} | {fmt(job.get('of_ceiling'), 2)} | "
        f"{fmt(1000 * o1['prepare_s'], 1)} |"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--bin", type=Path, default=REPO / "target" / "release" / "nurbslice")
    ap.add_argument("--layer-height", type=float, default=0.15)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "bench_sections.md")
    ap.add_argument("--json", type=Path, default=REPO / "out" / "bench_sections.json")
    ap.add_argument("--from-json", action="store_true", help="rewrite the table from --json, run nothing")
    args = ap.parse_args()
    if args.from_json:
        data = json.loads(args.json.read_text())
        results, meta = data["results"], data.get("meta", {})
        for r_ in results:  # older files: a model with no layers was not yet an error
            if "error" not in r_ and not r_.get("layers"):
                r_["error"] = "no layers: nurbslice sections reported none (empty z range)"
    else:
        results, meta = run_all(args)
    write(results, meta, args)
    return 1 if any("error" in x for x in results) else 0


def run_all(args) -> tuple[list, dict]:
    models = args.models or sorted((REPO / "models" / "fixtures").glob("*.step")) + sorted(
        p for p in (REPO / "models" / "real").iterdir() if p.suffix.lower() in (".step", ".stp")
    )
    results = []
    meta = {"start_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "load_start": os.getloadavg()[0],
            "runs": args.runs, "layer_height": args.layer_height}
    for p in models:
        p = p.resolve()
        res = {"model": str(p.relative_to(REPO)) if p.is_relative_to(REPO) else str(p)}
        try:
            o1, o2, pairs = ours(args.bin, p, args.layer_height, args.runs)
            if not o1["layers"]:
                raise RuntimeError("no layers: nurbslice sections reported none (empty z range)")
            if o1["zs"] != o2["zs"]:
                raise RuntimeError("1- and 2-thread runs report different z values")
            job = speedup_job(args.bin, p, args.layer_height, args.runs, o1, o2)
            oc_res = occt(p, o1["zs"], args.runs)
        except Exception as ex:  # noqa: BLE001
            res["error"] = f"{type(ex).__name__}: {ex}"
            results.append(res)
            print(row(res), file=sys.stderr, flush=True)
            continue
        for o in (o1, o2):
            o.pop("zs")
        res.update({"layers": o1["layers"], "ours_1t": o1, "ours_2t": o2, "occt_1t": oc_res})
        res["ratio_1t"] = o1["ms_per_layer"] / oc_res["ms_per_layer"] if oc_res["ms_per_layer"] else None
        res["speedup_pairs"] = pairs
        res["speedup_2t"] = statistics.median(pairs) if pairs else None
        res["job"] = job
        results.append(res)
        print(row(res), file=sys.stderr, flush=True)
    meta["load_end"] = os.getloadavg()[0]
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"generator": oc.generator_info(), "meta": meta, "results": results}, indent=1) + "\n")
    return results, meta


def write(results: list, meta: dict, args) -> None:
    ok = [x for x in results if "error" not in x]
    geo = lambda v: (statistics.geometric_mean(v) if v else None)  # noqa: E731
    tot1 = sum(x["ours_1t"]["slice_s"] for x in ok)
    tot2 = sum(x["ours_2t"]["slice_s"] for x in ok)
    toto = sum(x["occt_1t"]["median_s"] for x in ok)
    met_ratio = [Path(x["model"]).stem for x in ok if x["ratio_1t"] is not None and x["ratio_1t"] <= 0.5]
    miss_ratio = [f"{Path(x['model']).stem} {x['ratio_1t']:.2f}" for x in ok if x["ratio_1t"] is not None and x["ratio_1t"] > 0.5]
    job_speed = lambda x: (x.get("job") or {}).get("speedup")  # noqa: E731
    met_speed = [Path(x["model"]).stem for x in ok if job_speed(x) is not None and job_speed(x) >= 1.8]
    miss_speed = [f"{Path(x['model']).stem} {job_speed(x):.2f}" for x in ok if job_speed(x) is not None and job_speed(x) < 1.8]
    ceil = lambda x: (x.get("job") or {}).get("ceiling")  # noqa: E731
    of_ceil = [(x["job"]["of_ceiling"]) for x in ok if (x.get("job") or {}).get("of_ceiling")]
    low_ceil = [f"{Path(x['model']).stem} {ceil(x):.2f}" for x in ok if ceil(x) is not None and ceil(x) < 1.8]
    # Missed although two independent processes got 1.8x on the same job.
    ceil_ok_miss = [f"{Path(x['model']).stem} {job_speed(x):.2f} of {ceil(x):.2f}" for x in ok
                    if ceil(x) is not None and ceil(x) >= 1.8 and job_speed(x) is not None and job_speed(x) < 1.8]
    jobs_1t = [x["job"]["slice_1t_s"] for x in ok if x.get("job")]
    jobs_2t = [x["job"]["slice_2t_s"] for x in ok if x.get("job")]
    head = [
        "# Section time per layer: nurbslice vs OCCT BRepAlgoAPI_Section",
        "",
        f"Generated by `scripts/bench_sections.sh`, run started {meta.get('start_utc', '?')}; {os.cpu_count()} CPUs "
        f"(load average {meta.get('load_start', float('nan')):.1f} at the start, "
        f"{meta.get('load_end', float('nan')):.1f} at the end: the machine is shared with other builders, so "
        "times are noisy); layer height "
        f"{meta.get('layer_height', args.layer_height)} mm; median of {meta.get('runs', args.runs)} runs (one run "
        f"where the first took over {LONG_RUN_S:.0f} s).",
        "Ours: `nurbslice sections --layer-height H --json --threads N`, timing.slice_s / layers (load and prepare "
        "excluded; prepare is a one-off per model, in the last column). OCCT: BRepAlgoAPI_Section per placed "
        "solid (SetRunParallel(False), Approximation on, no pcurves; scripts/bench_occt_sections.py's `section`) "
        "on exactly the z values our JSON reports, in the same run; load excluded. 2t speedup: median over the "
        "run pairs (1 thread, then 2, back to back) of 1-thread time / 2-thread time, at H; and on a job of at "
        f"least {SPEEDUP_MIN_S} s of 1-thread slicing (H divided by an integer up to {SPEEDUP_MAX_DIV} where the "
        f"run at H is shorter; layer count and height given), fastest of {SPEEDUP_RUNS} interleaved 1-thread runs "
        "over fastest 2-thread run. The target is judged on the job. Machine ceiling: on the same job, two "
        "1-thread processes started together, 2 x fastest 1-thread run / fastest such pair (the most two cores "
        "of this machine gave that work at the time: a job of two independent processes shares nothing but "
        "the hardware); 'of ceiling' is our 2-thread speedup over it.",
        "Targets: ours(1t) <= 0.5 x OCCT per layer; 2 threads >= 1.8x faster than 1.",
        "",
        "| model | layers | ours 1t ms/layer | ours 2t ms/layer | OCCT 1t ms/layer | ours/OCCT | 2t speedup at H "
        "| 2t speedup, job | machine ceiling | of ceiling | prepare ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    foot = [
        "",
        f"Models sectioned: {len(ok)} of {len(results)}. Totals over them: ours 1t {tot1:.3f} s, "
        f"ours 2t {tot2:.3f} s, OCCT {toto:.3f} s; total ratio ours/OCCT {fmt(tot1 / toto if toto else None, 3)}, "
        f"total 2t speedup {fmt(tot1 / tot2 if tot2 else None, 2)}; geometric mean ratio "
        f"{fmt(geo([x['ratio_1t'] for x in ok if x['ratio_1t']]), 3)}.",
        f"Ratio target (<= 0.5) met on {len(met_ratio)} of {len(ok)}; missed on: {', '.join(miss_ratio) or 'none'}.",
        f"Speedup target (>= 1.8, on the job) met on {len(met_speed)} of {len(ok)}; missed on: "
        f"{', '.join(miss_speed) or 'none'}. Over all the jobs: 1 thread {sum(jobs_1t):.2f} s, 2 threads "
        f"{sum(jobs_2t):.2f} s, total speedup {fmt(sum(jobs_1t) / sum(jobs_2t) if jobs_2t else None, 2)}; geometric "
        f"mean speedup {fmt(geo([job_speed(x) for x in ok if job_speed(x)]), 2)}.",
        f"Machine ceiling below 1.8 (two independent processes could not get 1.8x either) on {len(low_ceil)} "
        f"of {len(ok)} jobs: {', '.join(low_ceil) or 'none'}. Our speedup over the ceiling: geometric mean "
        f"{fmt(geo(of_ceil), 2)}, lowest {fmt(min(of_ceil, default=None), 2)}; at least 0.9 of it on "
        f"{sum(1 for v in of_ceil if v >= 0.9)} of {len(of_ceil)}. Missed where the ceiling was 1.8 or more: "
        f"{len(ceil_ok_miss)} ({', '.join(ceil_ok_miss) or 'none'}).",
    ]
    text = "\n".join(head + [row(x) for x in results] + foot) + "\n"
    keep = ""
    if args.out.exists():
        prev = args.out.read_text()
        i = prev.find(NOTES_HEADING)
        if i >= 0:
            keep = "\n" + prev[i:]
    text += keep or f"\n{NOTES_HEADING}\n\n(none yet)\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
