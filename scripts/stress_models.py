#!/usr/bin/env python3
"""Generate random solids with cadquery / OCCT for the kernel stress run (scripts/stress_kernel.sh).

Usage: .venv/bin/python scripts/stress_models.py OUT_DIR [--count N] [--seed S]

Model k is built from random.Random(S * 100003 + k), so a failing model is rebuilt from its name alone
(stress_<S>_<k>.step). A model is a base body (box, cylinder, cone, sphere, torus, extruded spline
profile, revolved spline profile, loft, twisted extrusion), then 1-4 random Boolean operations with
primitives at random positions and orientations (tilted holes, bosses, spheres, tori, cones), random
fillets / chamfers on some edges, sometimes a shell, and in half the models a rotation about a random
axis (so that planes, cylinders and cones meet the layer planes at general angles). Shapes OCCT itself
rejects (BRepCheck invalid, or an operation that throws) are skipped and the skip is printed; the rest
are written with the fixture writer (AP214, one PRODUCT) and read back with OCCT: a model whose volume or
solid count OCCT's reader changes is skipped too (its reference would not be the part). Each written model's recipe goes to
OUT_DIR/MANIFEST.json.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cadquery as cq  # noqa: E402
import make_fixtures as mf  # noqa: E402


def rvec(rng: random.Random, lo: float, hi: float) -> cq.Vector:
    return cq.Vector(rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(lo, hi))


def rdir(rng: random.Random, tilt_max_deg: float = 90.0) -> cq.Vector:
    """A unit direction at most tilt_max_deg from +z (uniform in azimuth); sometimes an exact axis."""
    if rng.random() < 0.3:
        return rng.choice([cq.Vector(0, 0, 1), cq.Vector(1, 0, 0), cq.Vector(0, 1, 0)])
    t = math.radians(rng.uniform(0.0, tilt_max_deg))
    a = rng.uniform(0.0, 2 * math.pi)
    return cq.Vector(math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t))


def spline_profile(rng: random.Random, n: int, r0: float) -> list[tuple[float, float]]:
    """n points around the origin at radius r0 * (0.6..1.0), in angle order: a star-shaped closed profile."""
    # angles kept apart so that the periodic spline does not loop
    angs = [2 * math.pi * (i + 0.3 * rng.random()) / n for i in range(n)]
    return [(r0 * rng.uniform(0.6, 1.0) * math.cos(a), r0 * rng.uniform(0.6, 1.0) * math.sin(a)) for a in angs]


def base_body(rng: random.Random, recipe: list) -> cq.Workplane:
    kind = rng.choice(["box", "cylinder", "cone", "sphere", "torus", "spline_extrude", "revolve", "loft", "twist"])
    s = rng.uniform(15.0, 40.0)
    if kind == "box":
        d = (s, s * rng.uniform(0.5, 1.2), s * rng.uniform(0.3, 1.0))
        recipe.append(["box", d])
        return cq.Workplane("XY").box(*d)
    if kind == "cylinder":
        r, h = s / 2, s * rng.uniform(0.4, 1.2)
        recipe.append(["cylinder", r, h])
        return cq.Workplane("XY").circle(r).extrude(h)
    if kind == "cone":
        r1, r2, h = s / 2, s / 2 * rng.uniform(0.0, 0.8), s * rng.uniform(0.5, 1.2)
        recipe.append(["cone", r1, r2, h])
        return cq.Workplane().add(cq.Solid.makeCone(r1, r2, h))
    if kind == "sphere":
        recipe.append(["sphere", s / 2])
        return cq.Workplane("XY").sphere(s / 2)
    if kind == "torus":
        a, b = s / 2, s / 2 * rng.uniform(0.15, 0.45)
        recipe.append(["torus", a, b])
        return cq.Workplane().add(cq.Solid.makeTorus(a, b))
    if kind == "spline_extrude":
        pts = spline_profile(rng, rng.randint(4, 8), s / 2)
        h = s * rng.uniform(0.3, 1.0)
        recipe.append(["spline_extrude", pts, h])
        return cq.Workplane("XY").spline(pts, periodic=True, includeCurrent=False).close().extrude(h)
    if kind == "revolve":
        n = rng.randint(3, 6)
        h = s * rng.uniform(0.6, 1.2)
        pts = [(0.0, 0.0)] + [(s / 2 * rng.uniform(0.3, 1.0), h * (i + 1) / (n + 1)) for i in range(n)] + [(0.0, h)]
        recipe.append(["revolve", pts])
        # profile in XZ: spline from the axis out and back to the axis, closed by the axis line
        return cq.Workplane("XZ").spline(pts, includeCurrent=False).close().revolve(360, (0, 0, 0), (0, 1, 0))
    if kind == "loft":
        h = s * rng.uniform(0.5, 1.2)
        rot = rng.uniform(0, 90)
        recipe.append(["loft", s, h, rot])
        return (cq.Workplane("XY").circle(s / 2).workplane(offset=h / 2).rect(s * 0.8, s * 0.5)
                .workplane(offset=h / 2).transformed(rotate=(0, 0, rot)).ellipse(s / 2, s / 4).loft(combine=True))
    h = s * rng.uniform(0.5, 1.2)
    deg = rng.uniform(20, 120)
    recipe.append(["twist", s, h, deg])
    return cq.Workplane("XY").rect(s, s * 0.5).twistExtrude(h, deg)


def tool_body(rng: random.Random, size: float, recipe: list) -> cq.Shape:
    kind = rng.choice(["cylinder", "cylinder", "sphere", "box", "cone", "torus"])
    p = rvec(rng, -size / 2, size / 2)
    d = rdir(rng)
    if kind == "cylinder":
        r = rng.uniform(1.0, size / 5)
        recipe.append(["cylinder", list(p.toTuple()), list(d.toTuple()), r])
        return cq.Solid.makeCylinder(r, 3 * size, pnt=p - d * 1.5 * size, dir=d)
    if kind == "sphere":
        r = rng.uniform(2.0, size / 3)
        recipe.append(["sphere", list(p.toTuple()), r])
        return cq.Solid.makeSphere(r, pnt=p)
    if kind == "box":
        e = [rng.uniform(2.0, size / 2) for _ in range(3)]
        ang = rng.uniform(0, 180)
        recipe.append(["box", list(p.toTuple()), list(d.toTuple()), e, ang])
        b = cq.Solid.makeBox(*e, pnt=cq.Vector(-e[0] / 2, -e[1] / 2, -e[2] / 2))
        return b.rotate(cq.Vector(0, 0, 0), d, ang).translate(p)
    if kind == "cone":
        r1, r2, h = rng.uniform(2.0, size / 4), rng.uniform(0.0, size / 6), rng.uniform(3.0, size)
        recipe.append(["cone", list(p.toTuple()), list(d.toTuple()), r1, r2, h])
        return cq.Solid.makeCone(r1, r2, h, pnt=p, dir=d)
    a = rng.uniform(3.0, size / 3)
    b = rng.uniform(0.5, a * 0.5)
    recipe.append(["torus", list(p.toTuple()), list(d.toTuple()), a, b])
    return cq.Solid.makeTorus(a, b, pnt=p, dir=d)


def try_op(wp: cq.Workplane, op, what: list, recipe: list) -> cq.Workplane:
    """wp after op, recorded in the recipe; wp unchanged (and "... refused" recorded) where OCCT refuses it."""
    try:
        nxt = op(wp)
        if nxt.val().isValid():
            recipe.append(what)
            return nxt
    except Exception:  # noqa: BLE001 - OCCT refuses many fillets; the model goes on without it
        pass
    recipe.append([what[0] + " refused"] + what[1:])
    return wp


def build(rng: random.Random) -> tuple[cq.Shape, list]:
    recipe: list = []
    wp = base_body(rng, recipe)
    size = max(wp.val().BoundingBox().xlen, wp.val().BoundingBox().ylen, wp.val().BoundingBox().zlen)
    for _ in range(rng.randint(1, 4)):
        op = rng.choice(["cut", "cut", "union"])
        t = tool_body(rng, size, recipe)
        recipe[-1].insert(0, op)
        nxt = wp.cut(cq.Workplane().add(t)) if op == "cut" else wp.union(cq.Workplane().add(t))
        if nxt.val().isValid() and nxt.val().Volume() > 1.0:
            wp = nxt
        else:
            recipe[-1].insert(0, "skipped")
    r = rng.random()
    if r < 0.35:
        sel = rng.choice([">Z", "<Z", "|Z", ">X", "#Z"])
        rad = rng.uniform(0.3, 2.5)
        wp = try_op(wp, lambda w: w.edges(sel).fillet(rad), ["fillet", sel, rad], recipe)
    elif r < 0.55:
        sel = rng.choice([">Z", "<Z", "|Z", ">Y"])
        c = rng.uniform(0.3, 2.0)
        wp = try_op(wp, lambda w: w.edges(sel).chamfer(c), ["chamfer", sel, c], recipe)
    elif r < 0.65:
        th = rng.uniform(0.8, 2.0)
        wp = try_op(wp, lambda w: w.faces(">Z").shell(-th), ["shell", th], recipe)
    shape = wp.val()
    if rng.random() < 0.5:
        ax = rdir(rng)
        ang = rng.uniform(5, 175)
        shape = shape.rotate(cq.Vector(0, 0, 0), ax, ang)
        recipe.append(["rotate", list(ax.toTuple()), ang])
    return shape, recipe


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--count", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    manifest = {}
    written = 0
    for k in range(args.count):
        name = f"stress_{args.seed}_{k}"
        rng = random.Random(args.seed * 100003 + k)
        try:
            shape, recipe = build(rng)
        except Exception as ex:  # noqa: BLE001 - a recipe OCCT cannot build is skipped, and said so
            print(f"skip {name}: build failed: {type(ex).__name__}: {ex}")
            continue
        if not shape.isValid() or len(shape.Solids()) == 0:
            print(f"skip {name}: OCCT says the shape is invalid ({len(shape.Solids())} solids)")
            continue
        bb = shape.BoundingBox()
        shape = shape.translate(cq.Vector(0, 0, -bb.zmin))
        path = args.out / f"{name}.step"
        mf.write_part(shape, path, name, json.dumps(recipe)[:200])
        # The reference is OCCT reading the file back: where that changes the solid (its reader's
        # healing turned a revolved body with three dents into the dents alone: 13053 -> 44 mm3),
        # the reference is not the part, so the model is left out.
        v0, back = shape.Volume(), cq.importers.importStep(str(path)).val()
        v1 = back.Volume()
        if abs(v1 - v0) > 1e-3 * abs(v0) or len(back.Solids()) != len(shape.Solids()):
            print(f"skip {name}: OCCT reads its own file back as another solid (volume {v0:.3f} -> {v1:.3f} mm3, "
                  f"{len(shape.Solids())} -> {len(back.Solids())} solids)")
            path.unlink()
            continue
        manifest[name] = recipe
        written += 1
        print(f"{name}: {len(shape.Faces())} faces, {json.dumps(recipe)[:160]}")
    (args.out / "MANIFEST.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"{written} of {args.count} models written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
