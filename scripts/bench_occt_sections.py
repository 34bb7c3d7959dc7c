#!/usr/bin/env python3
"""Time OCCT's BRepAlgoAPI_Section over every layer of each model, on one thread.

Usage:
  .venv/bin/python scripts/bench_occt_sections.py MODEL.step... [--layer-height 0.15] [--runs 3]
      [--compound] [--out out/bench_occt.json]

Layers: z_k = zmin + h*(k + 0.5) for every k with z_k < zmax (zmin, zmax: exact extent of all placed solids,
zmin rounded to 1e-9 mm as in kernel-tests/reference). Default mode sections each placed solid on its own
(solids whose z range misses the plane are skipped, as a slicer would), which is what the reference data
uses; --compound sections the compound of all placed solids in one call per layer instead.
Timed: BRepAlgoAPI_Section construction + Build + Shape() for all layers, SetRunParallel(False). The STEP
load (STEPCAFControl_Reader + placement walk) is timed separately. Each model is timed --runs times; the
median is reported. Prints a table and writes JSON (a list with one object per model).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import occt_common as oc  # noqa: E402
from OCP.BRep import BRep_Builder  # noqa: E402
from OCP.BRepAlgoAPI import BRepAlgoAPI_Section  # noqa: E402
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt  # noqa: E402
from OCP.TopoDS import TopoDS_Compound  # noqa: E402
from reference_sections import r, z_extent  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def section(shape, z: float):
    sec = BRepAlgoAPI_Section(shape, gp_Pln(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1)), False)
    sec.SetRunParallel(False)
    sec.ComputePCurveOn1(False)
    sec.ComputePCurveOn2(False)
    sec.Approximation(True)
    sec.Build()
    if not sec.IsDone():
        raise RuntimeError(f"BRepAlgoAPI_Section failed at z={z}")
    return sec.Shape()


def bench_model(path: Path, h: float, runs: int, compound: bool) -> dict:
    t0 = time.perf_counter()
    model = oc.load_step(path)
    t_load = time.perf_counter() - t0
    bodies = [b.shape for b in model.bodies]
    if not bodies:
        raise RuntimeError(f"{path}: no solid")
    boxes = [oc.bbox(s) for s in bodies]
    ext = [z_extent(s, b) for s, b in zip(bodies, boxes)]
    zmin = r(min(e[0] for e in ext))
    zmax = max(e[1] for e in ext)
    zs = []
    k = 0
    while zmin + h * (k + 0.5) < zmax:
        zs.append(zmin + h * (k + 0.5))
        k += 1
    if compound:
        comp = TopoDS_Compound()
        bld = BRep_Builder()
        bld.MakeCompound(comp)
        for s in bodies:
            bld.Add(comp, s)
        jobs = [[comp] for _ in zs]
    else:
        jobs = [[s for s, e in zip(bodies, ext) if e[0] - 1e-6 <= z <= e[1] + 1e-6] for z in zs]
    times = []
    n_sections = sum(len(j) for j in jobs)
    for _ in range(runs):
        t = time.perf_counter()
        for z, shapes in zip(zs, jobs):
            for s in shapes:
                section(s, z)
        times.append(time.perf_counter() - t)
    med = statistics.median(times)
    return {
        "model": str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path),
        "mode": "compound" if compound else "per_solid",
        "layer_height": h,
        "layers": len(zs),
        "solids": len(bodies),
        "sections": n_sections,
        "load_s": t_load,
        "runs_s": times,
        "median_s": med,
        "s_per_layer": med / len(zs) if zs else None,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="+", type=Path)
    ap.add_argument("--layer-height", type=float, default=0.15)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--compound", action="store_true")
    ap.add_argument("--out", type=Path, default=REPO / "out" / "bench_occt.json")
    args = ap.parse_args()
    results, failed = [], 0
    print(f"{'model':48s} {'layers':>6s} {'solids':>6s} {'load s':>8s} {'median s':>9s} {'ms/layer':>9s}")
    for p in args.models:
        try:
            res = bench_model(p.resolve(), args.layer_height, args.runs, args.compound)
        except Exception as ex:  # noqa: BLE001
            print(f"{p.name:48s} FAILED: {type(ex).__name__}: {ex}")
            results.append({"model": str(p), "error": f"{type(ex).__name__}: {ex}"})
            failed += 1
            continue
        results.append(res)
        spl = res["s_per_layer"]
        print(
            f"{p.stem[:48]:48s} {res['layers']:6d} {res['solids']:6d} {res['load_s']:8.3f} "
            f"{res['median_s']:9.3f} {1000 * spl if spl else float('nan'):9.3f}",
            flush=True,
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps({"generator": oc.generator_info(), "results": results}, indent=1) + "\n")
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
