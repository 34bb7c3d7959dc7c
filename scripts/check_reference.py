#!/usr/bin/env python3
"""Regenerate the fixtures and the OCCT reference sections in a temp dir and compare with the stored ones.

Usage: .venv/bin/python scripts/check_reference.py [--only STEM,...] [--fixtures-only] [--keep]
(normally through scripts/check_reference.sh, which makes the venv first).

Fixtures: regenerated with scripts/make_fixtures.py; a STEP file whose bytes differ from models/fixtures is
reported (a note, since a different OCCT build may print a last digit differently), and its reference is
then computed from the regenerated file, so a geometric change shows up below.
References: recomputed with scripts/reference_sections.py for every fixture (from the temp copies) and every
models/real file, and compared with kernel-tests/reference/<stem>.json:
  same structure (layers, solids, sections, loops, edges, edge types, flags, counts);
  lengths, areas and volumes within 1e-9 relative (+ 2e-9 absolute for the 1e-9 rounding);
  coordinates (points, end points, centres, radii, bounding boxes, z) within 1e-7 mm;
  sampled point lists of a different count: both polylines within 2e-5 mm of each other.
Then (without --only) scripts/sanity_reference.py checks the regenerated fixture data against closed-form
geometry (box areas, circle radii, void loops, inch scaling, assembly placements, volumes).
Exit status: 0 when everything matches, 1 on any difference (each one printed), 2 on a generator failure.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

REPO = Path(__file__).resolve().parent.parent
REF_DIR = REPO / "kernel-tests" / "reference"
IGNORED = {"generator", "model", "model_sha256", "_timing"}
RELATIVE = {"length", "area", "area_green", "volume", "area_below", "area_above", "outer_length", "hole_lengths"}
LOOSE = {"area_tolerance", "max_surface_dev", "edge_tolerance", "max_dz", "gap", "max_joint_gap"}


def close(key: str, a: float, b: float) -> bool:
    if key in RELATIVE:
        return abs(a - b) <= 1e-9 * max(abs(a), abs(b)) + 2e-9
    if key in LOOSE:
        return abs(a - b) <= 1e-7 + 1e-6 * max(abs(a), abs(b))
    return abs(a - b) <= 1e-7 + 1e-9 * max(abs(a), abs(b))


def seg_dist(p, a, b) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    ll = ax * ax + ay * ay
    t = 0.0 if ll == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / ll))
    return math.dist(p, (a[0] + t * ax, a[1] + t * ay))


def polyline_dist(pts, poly) -> float:
    worst = 0.0
    j = 0
    for p in pts:
        # points run in the same direction: search a window around the last best segment
        best, bj = math.inf, j
        for k in range(max(0, j - 50), min(len(poly) - 1, j + 400)):
            d = seg_dist(p, poly[k], poly[k + 1])
            if d < best:
                best, bj = d, k
        if best > 2e-5:  # window missed: full search
            for k in range(len(poly) - 1):
                d = seg_dist(p, poly[k], poly[k + 1])
                if d < best:
                    best, bj = d, k
        j = bj
        worst = max(worst, best)
    return worst


def compare(a, b, path: str, key: str, diffs: list[str]) -> None:
    if len(diffs) > 50:
        return
    if isinstance(a, dict) and isinstance(b, dict):
        ka, kb = set(a) - IGNORED, set(b) - IGNORED
        if ka != kb:
            diffs.append(f"{path}: keys differ: only stored {sorted(ka - kb)}, only new {sorted(kb - ka)}")
        for k in sorted(ka & kb):
            compare(a[k], b[k], f"{path}.{k}", k, diffs)
    elif isinstance(a, list) and isinstance(b, list):
        if key == "points" and len(a) != len(b) and len(a) > 1 and len(b) > 1:
            d = max(polyline_dist(a, b), polyline_dist(b, a))
            if d > 2e-5:
                diffs.append(f"{path}: point lists {len(a)} vs {len(b)} points, {d:.3g} mm apart")
            return
        if len(a) != len(b):
            diffs.append(f"{path}: {len(a)} stored vs {len(b)} new items")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, f"{path}[{i}]", key, diffs)
    elif isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None or b is None:
        if a != b:
            diffs.append(f"{path}: stored {a!r} vs new {b!r}")
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if not close(key, float(a), float(b)):
            diffs.append(f"{path}: stored {a!r} vs new {b!r}")
    elif a != b:
        diffs.append(f"{path}: stored {a!r} vs new {b!r}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="", help="comma-separated model stems")
    ap.add_argument("--fixtures-only", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the temp dir")
    args = ap.parse_args()
    want = set(filter(None, args.only.split(",")))

    import make_fixtures
    import reference_sections as rs

    tmp = Path(tempfile.mkdtemp(prefix="nurbslice-ref-"))
    failures: list[str] = []
    failed_models: set[str] = set()
    models: list = []
    try:
        fx_dir = tmp / "fixtures"
        if make_fixtures.main(["make_fixtures.py", str(fx_dir)]) != 0:
            print("make_fixtures.py failed")
            return 2
        for new in sorted(fx_dir.iterdir()):
            old = REPO / "models" / "fixtures" / new.name
            if not old.exists():
                failures.append(f"models/fixtures/{new.name}: not stored")
                failed_models.add(new.stem)
            elif old.read_bytes() != new.read_bytes():
                print(f"note: models/fixtures/{new.name}: regenerated bytes differ (geometry compared below)")
        stored_fx = {p.name for p in (REPO / "models" / "fixtures").glob("*.step")}
        for name in sorted(stored_fx - {p.name for p in fx_dir.glob("*.step")}):
            failures.append(f"models/fixtures/{name}: stored but no longer generated")
            failed_models.add(Path(name).stem)

        models = [(p, True) for p in sorted(fx_dir.glob("*.step"))]
        if not args.fixtures_only:
            models += [(p, False) for p, is_fx in rs.default_models() if not is_fx]
        if want:
            models = [(p, f) for p, f in models if p.stem in want]
        ref_tmp = tmp / "reference"
        ref_tmp.mkdir()
        for p, is_fx in models:
            stored = REF_DIR / f"{p.stem}.json"
            try:
                new = rs.reference_for(p, is_fx)
            except Exception as ex:  # noqa: BLE001
                failures.append(f"{p.stem}: reference generation failed: {type(ex).__name__}: {ex}")
                failed_models.add(p.stem)
                continue
            rs.dump(new, ref_tmp / f"{p.stem}.json")
            if not stored.exists():
                failures.append(f"{stored.relative_to(REPO)}: missing")
                failed_models.add(p.stem)
                continue
            new = json.loads((ref_tmp / f"{p.stem}.json").read_text())
            old = json.loads(stored.read_text())
            if not is_fx and old.get("model_sha256") != new.get("model_sha256"):
                failures.append(f"{p.stem}: model file changed since the reference was made (sha256)")
                failed_models.add(p.stem)
            diffs: list[str] = []
            compare(old, new, p.stem, "", diffs)
            if diffs:
                failures.extend(diffs[:20])
                if len(diffs) > 20:
                    failures.append(f"{p.stem}: ... and more differences")
                failed_models.add(p.stem)
                print(f"DIFF {p.stem}: {len(diffs)} differences")
            else:
                print(f"ok   {p.stem}")
        if not want:
            import sanity_reference

            print("closed-form checks of the regenerated fixture references:")
            if sanity_reference.main(["sanity_reference.py", str(ref_tmp)]) != 0:
                failures.append("sanity_reference.py: regenerated fixture data disagrees with closed-form geometry")
                failed_models.add("sanity")
            expected = {p.stem for p, _ in models}
            for extra in sorted(REF_DIR.glob("*.json")):
                if extra.stem not in expected and not args.fixtures_only:
                    failures.append(f"{extra.relative_to(REPO)}: no model generates it")
                    failed_models.add(extra.stem)
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    for f in failures:
        print(f"FAIL {f}")
    n_failed = len(failed_models)
    print(f"check_reference: {max(len(models) - n_failed, 0)} passed, {n_failed} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
