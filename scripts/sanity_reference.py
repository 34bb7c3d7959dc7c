#!/usr/bin/env python3
"""Check the stored OCCT reference data of the fixtures against closed-form geometry.

Usage: python3 scripts/sanity_reference.py [REFERENCE_DIR]   (default kernel-tests/reference; plain Python)

The reference JSON is OCCT output; this script checks it against what the fixture parameters
(models/fixtures/MANIFEST.json) say it must be: box areas, circle radii of cylinder / cone / sphere / torus
sections, the void's two loops, the inch part in mm, the assembly's placed instances, the placed part in the
frame of its representation's own AXIS2_PLACEMENT_3D, volumes. Exit 1 on any mismatch (each printed).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
failures: list[str] = []
checked = 0


def near(what: str, got: float, want: float, rel: float = 1e-9, abs_: float = 2e-9) -> None:
    global checked
    checked += 1
    if abs(got - want) > rel * max(abs(got), abs(want)) + abs_:
        failures.append(f"{what}: got {got!r}, want {want!r}")


def true(what: str, cond: bool) -> None:
    global checked
    checked += 1
    if not cond:
        failures.append(what)


def grid(ref):
    return [lay for lay in ref["layers"] if lay["kind"] == "grid"]


def loops(lay, solid=0):
    for s in lay["sections"]:
        if s["solid"] == solid:
            return s["loops"]
    return []


def circle_loop(m, lay, lo, r, cx=0.0, cy=0.0):
    z = lay["z"]
    true(f"{m} z={z}: loop is one circle edge", lo["n_edges"] == 1 and lo["edges"][0]["type"] == "circle")
    if lo["edges"][0]["type"] == "circle":
        e = lo["edges"][0]
        near(f"{m} z={z} radius", e["radius"], r)
        near(f"{m} z={z} centre x", e["center"][0], cx, abs_=1e-9)
        near(f"{m} z={z} centre y", e["center"][1], cy, abs_=1e-9)
        near(f"{m} z={z} |sweep|", abs(e["sweep"]), 2 * math.pi, abs_=1e-9)
    near(f"{m} z={z} area", lo["area"], math.pi * r * r, rel=1e-9)
    near(f"{m} z={z} length", lo["length"], 2 * math.pi * r, rel=1e-9)


def main(argv: list[str]) -> int:
    d = Path(argv[1]) if len(argv) > 1 else REPO / "kernel-tests" / "reference"
    ref = {p.stem: json.loads(p.read_text()) for p in d.glob("*.json")}
    man = json.loads((REPO / "models" / "fixtures" / "MANIFEST.json").read_text())
    pi = math.pi

    m = "box"
    p = man[m]["params"]
    near(f"{m} volume", ref[m]["solids"][0]["volume"], p["dx"] * p["dy"] * p["dz"])
    for lay in ref[m]["layers"]:
        ls = loops(lay)
        true(f"{m} z={lay['z']}: 1 loop of 4 lines", len(ls) == 1 and [e["type"] for e in ls[0]["edges"]] == ["line"] * 4)
        near(f"{m} z={lay['z']} area", ls[0]["area"], p["dx"] * p["dy"])
        near(f"{m} z={lay['z']} length", ls[0]["length"], 2 * (p["dx"] + p["dy"]))

    m = "cylinder"
    p = man[m]["params"]
    near(f"{m} volume", ref[m]["solids"][0]["volume"], pi * p["radius"] ** 2 * p["height"])
    for lay in grid(ref[m]):
        ls = loops(lay)
        true(f"{m} z={lay['z']}: 1 loop", len(ls) == 1)
        circle_loop(m, lay, ls[0], p["radius"])

    m = "cone"
    p = man[m]["params"]
    for lay in grid(ref[m]):
        r = p["r_bottom"] + (p["r_top"] - p["r_bottom"]) * lay["z"] / p["height"]
        circle_loop(m, lay, loops(lay)[0], r)

    m = "sphere"
    p = man[m]["params"]
    near(f"{m} volume", ref[m]["solids"][0]["volume"], 4 / 3 * pi * p["radius"] ** 3)
    for lay in grid(ref[m]):
        r = math.sqrt(p["radius"] ** 2 - (lay["z"] - p["centre"][2]) ** 2)
        circle_loop(m, lay, loops(lay)[0], r)
    top = [lay for lay in ref[m]["layers"] if lay["kind"] != "grid"]
    true(f"{m}: tangent plane at the pole has no loop", len(top) == 1 and top[0]["n_loops"] == 0)

    m = "torus"
    p = man[m]["params"]
    R, rr, zc = p["major_radius"], p["minor_radius"], p["centre"][2]
    near(f"{m} volume", ref[m]["solids"][0]["volume"], 2 * pi * pi * R * rr * rr, rel=1e-8)
    for lay in grid(ref[m]):
        h = math.sqrt(rr * rr - (lay["z"] - zc) ** 2)
        ls = sorted(loops(lay), key=lambda lo: -lo["length"])
        true(f"{m} z={lay['z']}: 2 loops", len(ls) == 2)
        circle_loop(m, lay, ls[0], R + h)
        circle_loop(m, lay, ls[1], R - h)
        true(f"{m} z={lay['z']}: inner circle is a hole", ls[1]["depth"] == 1 and ls[0]["depth"] == 0)

    m = "ogive"
    p = man[m]["params"]
    R, rr = p["major_radius"], p["minor_radius"]
    h = math.sqrt(rr * rr - R * R)
    near(f"{m} volume", ref[m]["solids"][0]["volume"],
         pi * ((rr * rr + R * R) * h - h ** 3 / 3 - R * (h * R + rr * rr * math.asin(h / rr))), rel=1e-8)
    near(f"{m} top", ref[m]["zmax"], h, abs_=1e-8)
    for lay in grid(ref[m]):
        ls = loops(lay)
        true(f"{m} z={lay['z']}: 1 loop", len(ls) == 1)
        if ls:
            # OCCT cuts its spindle torus into B-spline edges, not one circle: area and length of
            # the circle of radius sqrt(r^2 - z^2) - R within 1e-7 relative (they are ~1e-8 off).
            c = math.sqrt(rr * rr - lay["z"] ** 2) - R
            near(f"{m} z={lay['z']} area", ls[0]["area"], math.pi * c * c, rel=1e-7)
            near(f"{m} z={lay['z']} length", ls[0]["length"], 2 * math.pi * c, rel=1e-7)

    m = "far_sheets_screw"
    p = man[m]["params"]
    R, rr = p["major_radius"], p["minor_radius"]
    # the dome: rho = sqrt(r^2 - w^2) - R for w = z - zc from the rim (rho 10, z 17) to the tip (rho 0)
    zc = 17 - math.sqrt(rr * rr - (10 + R) ** 2)
    w1, w2 = 17 - zc, math.sqrt(rr * rr - R * R)
    prim = lambda w: (rr * rr + R * R) * w - w ** 3 / 3 - R * (w * math.sqrt(rr * rr - w * w) + rr * rr * math.asin(w / rr))  # noqa: E731
    near(f"{m} top", ref[m]["zmax"], zc + w2, abs_=1e-8)
    near(f"{m} volume", ref[m]["solids"][0]["volume"],
         pi * 25 * 10 + pi * 5 / 3 * (25 + 50 + 100) + pi * 100 * 2 + pi * (prim(w2) - prim(w1)), rel=1e-8)
    for lay in grid(ref[m]):
        z = lay["z"]
        ls = loops(lay)
        true(f"{m} z={z}: 1 loop", len(ls) == 1)
        if not ls:
            continue
        if z < 17:
            circle_loop(m, lay, ls[0], 5.0 if z < 10 else z - 5 if z < 15 else 10.0)
        else:
            # OCCT cuts the spindle torus into B-spline edges (as for the ogive): area and length
            c = math.sqrt(rr * rr - (z - zc) ** 2) - R
            near(f"{m} z={z} area", ls[0]["area"], math.pi * c * c, rel=1e-7)
            near(f"{m} z={z} length", ls[0]["length"], 2 * math.pi * c, rel=1e-7)

    m = "box_holes"
    p = man[m]["params"]
    hh = p["horizontal_hole"]
    for lay in grid(ref[m]):
        ls = loops(lay)
        if abs(lay["z"] - hh["z"]) < hh["d"] / 2:
            true(f"{m} z={lay['z']}: horizontal hole splits the section (4 loops)", len(ls) == 4)
            continue
        true(f"{m} z={lay['z']}: 3 loops", len(ls) == 3)
        holes = sorted((lo for lo in ls if lo["depth"] == 1), key=lambda lo: -lo["length"])
        outer = [lo for lo in ls if lo["depth"] == 0]
        near(f"{m} z={lay['z']} outer area", outer[0]["area"], p["dx"] * p["dy"])
        for lo, h in zip(holes, sorted(p["vertical_holes"], key=lambda h: -h["d"])):
            circle_loop(m, lay, lo, h["d"] / 2, h["x"], h["y"])
        want = p["dx"] * p["dy"] - sum(pi * (h["d"] / 2) ** 2 for h in p["vertical_holes"])
        near(f"{m} z={lay['z']} net area", lay["sections"][0]["area"], want, rel=1e-8)

    m = "void_box"
    p = man[m]["params"]
    o, i = p["outer"], p["inner_void"]
    true(f"{m}: one solid with 2 shells", ref[m]["solids"][0]["n_shells"] == 2)
    near(f"{m} volume", ref[m]["solids"][0]["volume"], o["dx"] * o["dy"] * o["dz"] - i["dx"] * i["dy"] * i["dz"])
    true(f"{m}: file has BREP_WITH_VOIDS", ref[m]["step_entities"].get("BREP_WITH_VOIDS") == 1)
    for lay in grid(ref[m]):
        inside = i["z0"] < lay["z"] < i["z0"] + i["dz"]
        ls = loops(lay)
        true(f"{m} z={lay['z']}: {2 if inside else 1} loops", len(ls) == (2 if inside else 1))
        near(f"{m} z={lay['z']} net area", lay["sections"][0]["area"], o["dx"] * o["dy"] - (i["dx"] * i["dy"] if inside else 0))

    m = "inch_part"
    p = man[m]["params"]
    mm = 25.4
    true(f"{m}: unit_in_file INCH", ref[m]["unit_in_file"] == "INCH")
    near(f"{m} bbox x", ref[m]["bbox"][3] - ref[m]["bbox"][0], p["dx_in"] * mm)
    near(f"{m} bbox z", ref[m]["zmax"] - ref[m]["zmin"], p["dz_in"] * mm)
    for lay in grid(ref[m]):
        ls = sorted(loops(lay), key=lambda lo: -lo["length"])
        near(f"{m} z={lay['z']} outer area", ls[0]["area"], p["dx_in"] * p["dy_in"] * mm * mm)
        circle_loop(m, lay, ls[1], p["hole_d_in"] * mm / 2, p["hole_at_in"][0] * mm, p["hole_at_in"][1] * mm)

    m = "assembly_nested"
    sol = ref[m]["solids"]
    by = {s["instance"]: s for s in sol}
    true(f"{m}: 4 placed solids, 3 parts", ref[m]["n_solids"] == 4 and ref[m]["n_parts"] == 3)
    true(f"{m}: pin instanced twice", by["sub/pin_a"]["part_id"] == by["sub/pin_b"]["part_id"] and by["sub/pin_a"]["part_instances"] == 2)
    near(f"{m} post volume", by["sub/post"]["volume"], pi * 36 * 30)
    near(f"{m} pin volume", by["sub/pin_a"]["volume"], pi * 12 / 3 * (9 + 4.5 + 2.25))
    true(f"{m}: pins placed apart", abs(by["sub/pin_a"]["bbox"][0] - by["sub/pin_b"]["bbox"][0]) > 10)
    true(f"{m}: post not at its local origin", by["sub/post"]["bbox"][2] > 1 and by["sub/post"]["bbox"][0] > 1)
    true(f"{m}: post sections are ellipses (tilted)", any(e["type"] == "sampled" and e["curve"] == "Ellipse"
         for lay in grid(ref[m]) for lo in loops(lay, sol.index(by["sub/post"])) for e in lo["edges"]))

    m = "tilted_cylinder"
    p = man[m]["params"]
    a = math.radians(p["axis_tilt_deg"])
    full = [lay for lay in grid(ref[m]) if p["radius"] * math.sin(a) < lay["z"] < p["height"] * math.cos(a) - p["radius"] * math.sin(a)]
    true(f"{m}: some layers cut only the side", len(full) >= 3)
    for lay in full:
        lo = loops(lay)[0]
        near(f"{m} z={lay['z']} ellipse area", lo["area"], pi * p["radius"] ** 2 / math.cos(a), rel=1e-8)
        e = lo["edges"][0]
        true(f"{m} z={lay['z']}: ellipse edge", e.get("curve") == "Ellipse")
        near(f"{m} z={lay['z']} major", e["ellipse"]["major_radius"], p["radius"] / math.cos(a))
        near(f"{m} z={lay['z']} minor", e["ellipse"]["minor_radius"], p["radius"])

    m = "placed_part"
    p = man[m]["params"]
    pl = p["placement"]
    o, zax, xax = pl["origin"], pl["axis"], pl["ref_direction"]
    yax = [zax[1] * xax[2] - zax[2] * xax[1], zax[2] * xax[0] - zax[0] * xax[2], zax[0] * xax[1] - zax[1] * xax[0]]
    world = lambda q: [o[i] + q[0] * xax[i] + q[1] * yax[i] + q[2] * zax[i] for i in range(3)]  # noqa: E731
    dx, dy, dz = p["local_size"]
    corners = [world([a, b, c]) for a in (0, dx) for b in (0, dy) for c in (0, dz)]
    for i, axis in enumerate("xyz"):
        near(f"{m} bbox {axis} min (the placement applied)", ref[m]["bbox"][i], min(c[i] for c in corners), abs_=1e-6)
        near(f"{m} bbox {axis} max (the placement applied)", ref[m]["bbox"][i + 3], max(c[i] for c in corners), abs_=1e-6)
    (ca, cb) = p["step_cut_local"]
    hy, hz = p["hole_at_local_yz"]
    hole = world([0.0, hy, hz])
    for lay in grid(ref[m]):
        lx = o[2] - lay["z"]  # local x along world -z
        ls = sorted(loops(lay), key=lambda lo: -lo["length"])
        cut = (cb[1] - ca[1]) * (cb[2] - ca[2]) if ca[0] < lx < cb[0] else 0.0
        true(f"{m} z={lay['z']}: outline and hole", len(ls) == 2)
        near(f"{m} z={lay['z']} outer area", ls[0]["area"], dy * dz - cut)
        circle_loop(m, lay, ls[1], p["hole_radius"], hole[0], hole[1])

    m = "extruded_spline"
    areas = [loops(lay)[0]["area"] for lay in grid(ref[m])]
    true(f"{m}: every grid layer has the same area", max(areas) - min(areas) <= 1e-6 * max(areas))
    true(f"{m}: file uses SURFACE_OF_LINEAR_EXTRUSION", ref[m]["step_entities"].get("SURFACE_OF_LINEAR_EXTRUSION", 0) > 0)

    m = "revolve_spline"
    for lay in grid(ref[m]):
        pts = [q for e in loops(lay)[0]["edges"] for q in e.get("points", [e["from"]])]
        rs = [math.hypot(x, y) for x, y in pts]
        true(f"{m} z={lay['z']}: section is a circle about the axis (radius spread {max(rs) - min(rs):.2e})", max(rs) - min(rs) < 1e-5)

    m = "sweep"
    p = man[m]["params"]
    top = [lay for lay in ref[m]["layers"] if lay["kind"] == "face"]
    true(f"{m}: top face layer", len(top) == 1)
    near(f"{m} top face area", top[0]["sections"][0]["region"]["area"], pi * p["profile"]["r"] ** 2, rel=1e-7)

    m = "fillets_chamfers"
    p = man[m]["params"]
    rf = p["vertical_edge_fillet"]
    for lay in grid(ref[m]):
        if p["bottom_edge_fillet"] < lay["z"] < p["dz"] - p["top_edge_chamfer"]:
            ls = sorted(loops(lay), key=lambda lo: -lo["length"])
            near(f"{m} z={lay['z']} outer area", ls[0]["area"], p["dx"] * p["dy"] - (4 - pi) * rf * rf)
            circle_loop(m, lay, ls[1], p["centre_hole_d"] / 2)

    for m, r in ref.items():
        for lay in r["layers"]:
            for s in lay["sections"]:
                for lo in s.get("loops", []):
                    true(f"{m} z={lay['z']}: surface deviation {lo['max_surface_dev']} < 1e-6", lo["max_surface_dev"] < 1e-6)

    # Full ellipses (the tilted holes and cylinders): OCCT's stored length against the perimeter integrated
    # here (OCCT's length without a tolerance was 0.6 % off on a 6.96 x 2 ellipse).
    def perimeter(a: float, b: float, n: int = 20000) -> float:
        return sum(math.hypot(a * math.sin(2 * pi * (i + 0.5) / n), b * math.cos(2 * pi * (i + 0.5) / n)) for i in range(n)) * 2 * pi / n

    n_ell = 0
    for m, r in ref.items():
        for lay in r["layers"]:
            for s in lay["sections"]:
                for lo in s.get("loops", []):
                    es = lo["edges"]
                    if len(es) == 1 and "ellipse" in es[0] and lo["closed"]:
                        el = es[0]["ellipse"]
                        near(f"{m} z={lay['z']}: ellipse perimeter", es[0]["length"], perimeter(el["major_radius"], el["minor_radius"]), rel=1e-8)
                        n_ell += 1
    true(f"full ellipses checked: {n_ell}", n_ell >= 8)

    m = "tilted_holes"
    p = man[m]["params"]
    h2 = p["hole2"]
    ax = h2["axis"]
    cos_t = ax[2] / math.sqrt(sum(c * c for c in ax))
    n_h2 = 0
    for lay in grid(ref[m]):
        for lo in loops(lay):
            el = lo["edges"][0].get("ellipse") if len(lo["edges"]) == 1 else None
            if el is None or abs(el["minor_radius"] - h2["r"]) > 1e-9:
                continue
            # the 2 mm hole wholly inside the block: an ellipse of semi-axes r / cos(tilt from z) and r
            n_h2 += 1
            near(f"{m} z={lay['z']}: hole ellipse major radius", el["major_radius"], h2["r"] / cos_t)
            near(f"{m} z={lay['z']}: hole ellipse area", lo["area"], pi * el["major_radius"] * el["minor_radius"], rel=1e-7)
    true(f"{m}: the tilted 2 mm hole is a whole ellipse on {n_h2} layer(s)", n_h2 >= 1)

    for f in failures:
        print(f"FAIL {f}")
    print(f"sanity_reference: {checked - len(failures)} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
