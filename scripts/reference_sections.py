#!/usr/bin/env python3
"""Compute OCCT reference plane sections for the kernel tests.

Usage:
  .venv/bin/python scripts/reference_sections.py [--out DIR] [--only STEM,...] [--layer-height H] [--grid N]
      [MODEL.step ...]

Without MODEL arguments: every models/fixtures/*.step and models/real/*.st[e]p (case-insensitive).
Writes DIR/<model-file-stem>.json (default DIR: kernel-tests/reference). The format is documented in
kernel-tests/README.md; FORMAT_VERSION below changes whenever it does.

Method: STEPCAFControl_Reader (lengths converted to mm), assembly tree walked with placements applied, every
solid sectioned on its own with BRepAlgoAPI_Section(solid, plane z = Z) on one thread, section edges chained
into loops, each loop measured (length: GCPnts_AbscissaPoint; area: BRepGProp on a planar face built on the
loop) and stored edge by edge (lines and circles exactly, other curves as points with chord deviation at most
1e-5 mm).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import occt_common as oc  # noqa: E402
from OCP.BRep import BRep_Tool  # noqa: E402
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface  # noqa: E402
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Section  # noqa: E402
from OCP.BRepTools import BRepTools  # noqa: E402
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire  # noqa: E402
from OCP.BRepExtrema import BRepExtrema_DistShapeShape  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GCPnts import GCPnts_AbscissaPoint, GCPnts_QuasiUniformDeflection  # noqa: E402
from OCP.GeomAbs import GeomAbs_CurveType, GeomAbs_Plane, GeomAbs_SurfaceType  # noqa: E402
from OCP.GeomAPI import GeomAPI_ProjectPointOnSurf  # noqa: E402
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD, TopAbs_VERTEX, TopAbs_WIRE  # noqa: E402
from OCP.TopExp import TopExp, TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Shape, TopoDS_Vertex  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
FORMAT_VERSION = 1
LAYER_HEIGHT = 0.15
N_GRID_LAYERS = 8
ENDS = False  # also the two lowest and two highest grid layers (stress models, see is_stress)
JOIN_TOL = 0.05  # mm: open chains whose ends are this close are joined (and a chain closed)
POINT_DEFLECTION = 1e-5  # mm: max chord deviation of stored points on non-analytic edges
ROUND = 9  # decimals (1e-9 mm)
# Relative tolerance of curve lengths. GCPnts_AbscissaPoint.Length_s without one integrates with a fixed
# Gauss rule: an ellipse of semi-axes 6.96 and 2 comes out 30.531 mm where it is 30.351 (0.6 % off).
LENGTH_TOL = 1e-9
NEIGHBOUR_DZ = 1e-6  # mm: degenerate layers also store the areas of the sections this far below / above


def r(v: float) -> float:
    v = round(float(v), ROUND)
    return 0.0 if v == 0 else v


def rp(p) -> list[float]:
    return [r(p.X()), r(p.Y())]


def curve_type_name(t) -> str:
    return GeomAbs_CurveType(t).name.replace("GeomAbs_", "")


def surface_type_name(t) -> str:
    return GeomAbs_SurfaceType(t).name.replace("GeomAbs_", "")


def step_entity_counts(path: Path) -> dict[str, int]:
    """Histogram of entity type names in the DATA section (complex entities count each part)."""
    text = path.read_text(errors="replace")
    i = text.find("DATA;")
    data = text[i:] if i >= 0 else text
    counts: dict[str, int] = {}
    for m in re.finditer(r"#\d+\s*=\s*(\(?)\s*([A-Z_][A-Z0-9_]*)\s*\(", data):
        counts[m.group(2)] = counts.get(m.group(2), 0) + 1
        if m.group(1):  # complex entity: also count the other parts up to the closing ');'
            end = data.find(";", m.end())
            seg = data[m.end() : end]
            depth = 1
            for t in re.finditer(r"([A-Z_][A-Z0-9_]*)\s*\(|\(|\)", seg):
                tok = t.group(0)
                if tok == ")":
                    depth -= 1
                elif t.group(1):
                    if depth == 0:
                        counts[t.group(1)] = counts.get(t.group(1), 0) + 1
                    depth += 1
                else:
                    depth += 1
    return dict(sorted(counts.items()))


# ----------------------------------------------------------------------------------------------------------
# edges


def edge_points(curve: BRepAdaptor_Curve, u0: float, u1: float) -> list[tuple[float, gp_Pnt]]:
    """Parameters and points from u0 to u1 with chord deviation <= POINT_DEFLECTION (checked at the
    midpoint of every chord and refined by bisection until it holds)."""
    q = GCPnts_QuasiUniformDeflection(curve, POINT_DEFLECTION, u0, u1)
    params = [q.Parameter(i) for i in range(1, q.NbPoints() + 1)] if q.IsDone() and q.NbPoints() >= 2 else [u0, u1]
    out: list[tuple[float, gp_Pnt]] = []

    def dev(pa: gp_Pnt, pb: gp_Pnt, pm: gp_Pnt) -> float:
        ax, ay, az = pb.X() - pa.X(), pb.Y() - pa.Y(), pb.Z() - pa.Z()
        mx, my, mz = pm.X() - pa.X(), pm.Y() - pa.Y(), pm.Z() - pa.Z()
        ll = ax * ax + ay * ay + az * az
        t = 0.0 if ll == 0 else max(0.0, min(1.0, (mx * ax + my * ay + mz * az) / ll))
        dx, dy, dz = mx - t * ax, my - t * ay, mz - t * az
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    def refine(ua: float, pa: gp_Pnt, ub: float, pb: gp_Pnt, depth: int) -> None:
        um = 0.5 * (ua + ub)
        pm = curve.Value(um)
        # check at the midpoint and the quarter points (a chord can cross the curve at its midpoint)
        worst = dev(pa, pb, pm)
        for uq in (0.5 * (ua + um), 0.5 * (um + ub)):
            worst = max(worst, dev(pa, pb, curve.Value(uq)))
        if worst > POINT_DEFLECTION and depth < 30:
            refine(ua, pa, um, pm, depth + 1)
            refine(um, pm, ub, pb, depth + 1)
        else:
            out.append((ub, pb))

    p_prev = curve.Value(params[0])
    out.append((params[0], p_prev))
    for u in params[1:]:
        p = curve.Value(u)
        refine(out[-1][0], p_prev, u, p, 0)
        p_prev = p
    return out


def circle_arc_bbox(c: BRepAdaptor_Curve, u0: float, u1: float) -> list[float]:
    """Exact [xmin, ymin, xmax, ymax] of a circular arc u0..u1 (u increasing)."""
    circ = c.Circle()
    xd, yd = circ.XAxis().Direction(), circ.YAxis().Direction()
    pts = [c.Value(u0), c.Value(u1)]
    for ax, ay in ((xd.X(), yd.X()), (xd.Y(), yd.Y())):
        phi = math.atan2(ay, ax)
        for base in (phi, phi + math.pi):
            u = base + 2 * math.pi * math.ceil((u0 - base) / (2 * math.pi))
            while u <= u1:
                pts.append(c.Value(u))
                u += 2 * math.pi
    xs, ys = [p.X() for p in pts], [p.Y() for p in pts]
    return [min(xs), min(ys), max(xs), max(ys)]


def edge_record(edge, z: float, rev: bool) -> tuple[dict, list[tuple[float, float]], float, list[float]]:
    """Exact or sampled form of one section edge in traversal order: from the curve's first parameter to
    its last, or the other way round when `rev` (the edge's own orientation flag is not used).

    Returns (record, polygon points for internal use, max |point.z - z| over the samples, bbox)."""
    c = BRepAdaptor_Curve(edge)
    u0, u1 = c.FirstParameter(), c.LastParameter()
    ps, pe = c.Value(u0), c.Value(u1)
    if rev:
        ps, pe = pe, ps
    t = c.GetType()
    name = curve_type_name(t)
    rec: dict = {"type": None, "from": rp(ps), "to": rp(pe)}
    length = GCPnts_AbscissaPoint.Length_s(c, LENGTH_TOL)
    dz = max(abs(ps.Z() - z), abs(pe.Z() - z))
    poly: list[tuple[float, float]]
    if name == "Line":
        rec["type"] = "line"
        poly = [(ps.X(), ps.Y()), (pe.X(), pe.Y())]
        bb = [min(ps.X(), pe.X()), min(ps.Y(), pe.Y()), max(ps.X(), pe.X()), max(ps.Y(), pe.Y())]
    elif name == "Circle":
        circ = c.Circle()
        ctr = circ.Location()
        axz = circ.Axis().Direction().Z()
        sweep = (u1 - u0) * (1.0 if axz > 0 else -1.0) * (-1.0 if rev else 1.0)
        rec.update(type="circle", center=rp(ctr), radius=r(circ.Radius()), ccw=sweep > 0, sweep=r(sweep))
        dz = max(dz, abs(ctr.Z() - z))
        if abs(abs(axz) - 1.0) > 1e-9:
            rec["axis_z"] = r(axz)  # circle not in a horizontal plane (should not happen)
        n = max(8, int(abs(sweep) / (2 * math.acos(max(-1.0, 1 - 1e-4 / max(circ.Radius(), 1e-9)))) + 1))
        pts = [c.Value(u0 + (u1 - u0) * i / n) for i in range(n + 1)]
        if rev:
            pts.reverse()
        poly = [(p.X(), p.Y()) for p in pts]
        bb = circle_arc_bbox(c, u0, u1)
    else:
        rec["type"] = "sampled"
        rec["curve"] = name
        if name == "Ellipse":
            e = c.Ellipse()
            rec["ellipse"] = {
                "center": rp(e.Location()),
                "major_radius": r(e.MajorRadius()),
                "minor_radius": r(e.MinorRadius()),
                "major_dir": [r(e.XAxis().Direction().X()), r(e.XAxis().Direction().Y())],
            }
        samples = edge_points(c, u0, u1)
        if rev:
            samples.reverse()
        pts = [p for _, p in samples]
        dz = max(dz, max(abs(p.Z() - z) for p in pts))
        rec["points"] = [rp(p) for p in pts]
        poly = [(p.X(), p.Y()) for p in pts]
        bb = [min(p[0] for p in poly), min(p[1] for p in poly), max(p[0] for p in poly), max(p[1] for p in poly)]
    rec["length"] = r(length)
    return rec, poly, dz, bb


class _Nodes:
    """Vertex identity (TopoDS IsSame) -> small integer."""

    def __init__(self) -> None:
        self.by_hash: dict[int, list[tuple[object, int]]] = {}
        self.n = 0

    def id(self, v) -> int:
        bucket = self.by_hash.setdefault(hash(v), [])
        for w, i in bucket:
            if w.IsSame(v):
                return i
        bucket.append((v, self.n))
        self.n += 1
        return self.n - 1


def chain_edges(edges: list) -> tuple[list[dict], dict]:
    """Chain section edges into loops.

    1. Topologically: consecutive edges share a TopoDS vertex (as BRepAlgoAPI_Section built them; at a
       vertex with more than two edges the first unused edge in section order is taken).
    2. Open chains are then joined end to end, nearest pair first, where the ends are at most JOIN_TOL
       apart (real files have section edges whose ends miss each other by up to a few 0.01 mm).
    Returns (chains, node -> incident edges); a chain is
    {"items": [(edge, rev, node0, node1, p_start, p_end)], "closed_topo": bool}."""
    nodes = _Nodes()
    info = []
    for e in edges:
        v0, v1 = TopoDS_Vertex(), TopoDS_Vertex()
        TopExp.Vertices_s(e, v0, v1, False)
        c = BRepAdaptor_Curve(e)
        p0, p1 = c.Value(c.FirstParameter()), c.Value(c.LastParameter())
        n0 = nodes.id(v0) if not v0.IsNull() else -1 - 2 * len(info)
        n1 = nodes.id(v1) if not v1.IsNull() else -2 - 2 * len(info)
        info.append((e, n0, n1, (p0.X(), p0.Y(), p0.Z()), (p1.X(), p1.Y(), p1.Z())))
    adj: dict[int, list[int]] = {}
    for i, (_, n0, n1, _, _) in enumerate(info):
        adj.setdefault(n0, []).append(i)
        if n1 != n0:
            adj.setdefault(n1, []).append(i)
    used = [False] * len(info)

    def item(i: int, rev: bool):
        e, n0, n1, p0, p1 = info[i]
        return (e, rev, n1, n0, p1, p0) if rev else (e, rev, n0, n1, p0, p1)

    def next_from(node: int):
        for j in adj.get(node, []):
            if not used[j]:
                return j
        return None

    chains = []
    for i in range(len(info)):
        if used[i]:
            continue
        used[i] = True
        ch = [item(i, False)]
        start = ch[0][2]
        closed = ch[0][3] == start
        while not closed:
            j = next_from(ch[-1][3])
            if j is None:
                break
            used[j] = True
            ch.append(item(j, info[j][1] != ch[-1][3]))
            closed = ch[-1][3] == start
        while not closed:
            j = next_from(ch[0][2])
            if j is None:
                break
            used[j] = True
            # arrive at ch[0]'s start node: traverse j so that it ends there
            ch.insert(0, item(j, info[j][2] != ch[0][2]))
            closed = ch[-1][3] == ch[0][2]
        chains.append({"items": ch, "closed_topo": closed})

    # 2. distance joins of open chains
    def d3(a, b) -> float:
        return math.dist(a, b)

    while True:
        open_ = [k for k, c in enumerate(chains) if not c["closed_topo"]]
        best = None
        for ia in open_:
            ea = chains[ia]["items"][-1][5]
            for ib in open_:
                if ib == ia:
                    continue
                for flip in (False, True):
                    items_b = chains[ib]["items"]
                    sb = items_b[-1][5] if flip else items_b[0][4]
                    dd = d3(ea, sb)
                    if dd <= JOIN_TOL and (best is None or dd < best[0]):
                        best = (dd, ia, ib, flip)
        if best is None:
            break
        _, ia, ib, flip = best
        items_b = chains[ib]["items"]
        if flip:
            items_b = [(e, not rv, n1, n0, p1, p0) for (e, rv, n0, n1, p0, p1) in reversed(items_b)]
        chains[ia]["items"] = chains[ia]["items"] + items_b
        chains[ia]["joined"] = chains[ia].get("joined", 0) + 1
        del chains[ib]
    return chains, {n: v for n, v in adj.items() if n >= 0}


def green_area(recs: list[dict], items) -> tuple[float, float]:
    """|Area| of the loop by Green's theorem on the stored form: exact for lines and arcs (chord +
    circular segment), polyline for sampled edges, closing chord across any gap. Also returns the error
    bound of the sampled parts (2/3 * deflection * length) plus 1e-9."""
    a = 0.0
    slack = 1e-9
    pts_prev = None
    for rec, it in zip(recs, items):
        if rec["type"] == "sampled":
            pts = rec["points"]
            slack += (2.0 / 3.0) * POINT_DEFLECTION * rec["length"]
        else:
            pts = [rec["from"], rec["to"]]
        if pts_prev is not None:
            pts = [pts_prev] + pts  # bridge from the previous end (zero length when joined)
        for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
            a += 0.5 * (x0 * y1 - x1 * y0)
        if rec["type"] == "circle":
            t = rec["sweep"]
            a += 0.5 * rec["radius"] ** 2 * (t - math.sin(t))
        pts_prev = pts[-1]
    x0, y0 = pts_prev
    x1, y1 = recs[0]["from"]
    a += 0.5 * (x0 * y1 - x1 * y0)
    return abs(a), slack


def point_in_polygon(x: float, y: float, poly: list[tuple[float, float]]) -> bool:
    inside = False
    n = len(poly)
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        if (y0 > y) != (y1 > y):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if xc > x:
                inside = not inside
    return inside


def face_area(face) -> float:
    """Absolute area by adaptive integration (relative error 1e-12): the fixed-order default is off by
    percents on high-degree B-spline section curves."""
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props, 1e-12)
    return abs(props.Mass())


def loop_wire(items, z: float):
    """A wire over the chain's edges in traversal order; where consecutive edges do not share a vertex
    (distance joins, closing gap) a straight bridge edge is inserted. None when OCCT refuses."""
    mw = BRepBuilderAPI_MakeWire()
    n = len(items)
    for k, (e, rev, n0, n1, p0, p1) in enumerate(items):
        mw.Add(TopoDS.Edge_s(e.Reversed() if rev else e.Oriented(TopAbs_FORWARD)))
        if not mw.IsDone():
            return None
        nxt = items[(k + 1) % n]
        if nxt[2] != n1 and math.dist(p1, nxt[4]) > 1e-7:
            me = BRepBuilderAPI_MakeEdge(gp_Pnt(p1[0], p1[1], z), gp_Pnt(nxt[4][0], nxt[4][1], z))
            if not me.IsDone():
                return None
            mw.Add(me.Edge())
            if not mw.IsDone():
                return None
    return mw.Wire()


def loop_record(chain: dict, z: float, solid_faces_dev) -> tuple[dict, list[tuple[float, float]]]:
    items = chain["items"]
    edges = [it[0] for it in items]
    recs, poly, max_dz, tol, bbs = [], [], 0.0, 0.0, []
    for e, rev, *_ in items:
        rec, pp, dz, ebb = edge_record(e, z, rev)
        bbs.append(ebb)
        recs.append(rec)
        if poly and pp and math.dist(poly[-1], pp[0]) < 1e-9:
            pp = pp[1:]
        poly.extend(pp)
        max_dz = max(max_dz, dz)
        tol = max(tol, BRep_Tool.Tolerance_s(e))
    # continuity and closure, measured on the 3D end points
    gaps = [math.dist(a[5], b[4]) for a, b in zip(items, items[1:])]
    close_gap = math.dist(items[-1][5], items[0][4])
    single_line = len(recs) == 1 and recs[0]["type"] == "line"
    closed = (chain["closed_topo"] or close_gap <= JOIN_TOL) and not single_line
    length = sum(GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(e), LENGTH_TOL) for e in edges)
    rec = {
        "closed": closed,
        "gap": r(close_gap),
        "max_joint_gap": r(max(gaps) if gaps else 0.0),
        "distance_joins": chain.get("joined", 0),
        "length": r(length),
        "area": None,
        "bbox": [r(min(b[0] for b in bbs)), r(min(b[1] for b in bbs)), r(max(b[2] for b in bbs)), r(max(b[3] for b in bbs))],
        "depth": 0,
        "max_dz": r(max_dz),
        "edge_tolerance": r(tol),
        "max_surface_dev": r(solid_faces_dev(edges)),
        "n_edges": len(recs),
        "edges": recs,
    }
    if closed:
        pa, slack = green_area(recs, items)
        w = loop_wire(items, z)
        mf = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1)), w, True) if w is not None else None
        if mf is not None and mf.IsDone():
            rec["area"] = r(face_area(mf.Face()))
            rec["area_method"] = "brepgprop"
        else:
            rec["area"] = r(pa)
            rec["area_method"] = "green"
        rec["area_green"] = r(pa)
        # OCCT's edges may miss each other by up to 0.05 mm on real files: the area is then only defined
        # to about gap * size. area_tolerance bounds |area - true area| as far as this data can tell.
        exact = max(gaps + [close_gap]) <= 1e-7 and rec["area_method"] == "brepgprop"
        rec["area_tolerance"] = r(1e-9 * rec["area"] if exact else abs(rec["area"] - pa) + slack)
    rec["edges"] = rec.pop("edges")  # keep the bulky part last
    return rec, poly


# ----------------------------------------------------------------------------------------------------------
# sections


def section_solid(body: oc.Body, z: float) -> dict:
    plane = gp_Pln(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1))
    sec = BRepAlgoAPI_Section(body.shape, plane, False)
    sec.SetRunParallel(False)
    sec.ComputePCurveOn1(False)
    sec.ComputePCurveOn2(False)
    sec.Approximation(True)
    sec.Build()
    if not sec.IsDone():
        return {"error": "BRepAlgoAPI_Section failed"}
    res = sec.Shape()
    edges = []
    exp = TopExp_Explorer(res, TopAbs_EDGE)
    while exp.More():
        edges.append(TopoDS.Edge_s(exp.Current()))
        exp.Next()
    n_vertices = 0
    exp = TopExp_Explorer(res, TopAbs_VERTEX)
    while exp.More():
        n_vertices += 1
        exp.Next()
    out: dict = {"n_section_edges": len(edges)}
    if not edges:
        out["n_section_vertices"] = n_vertices
        out["loops"] = []
        out["area"] = 0.0
        out["max_node_degree"] = 0
        out["region"] = region(body, z)
        out["consistent"] = out["region"].get("area") == 0.0
        return out

    def faces_dev(loop_edges) -> float:
        """Max distance of samples of the non-analytic loop edges from the face each edge lies on."""
        worst = 0.0
        for e in loop_edges:
            c = BRepAdaptor_Curve(e)
            name = curve_type_name(c.GetType())
            if name in ("Line", "Circle"):
                continue
            faces = []
            anc = TopoDS_Shape()
            if sec.HasAncestorFaceOn1(e, anc):
                faces.append(TopoDS.Face_s(anc))
            if not faces:
                continue
            srf = BRep_Tool.Surface_s(faces[0])
            u0, u1 = c.FirstParameter(), c.LastParameter()
            for i in range(11):
                p = c.Value(u0 + (u1 - u0) * i / 10)
                proj = GeomAPI_ProjectPointOnSurf(p, srf)
                if proj.NbPoints() > 0:
                    worst = max(worst, proj.LowerDistance())
        return worst

    loops, polys = [], []
    chains, node_degree = chain_edges(edges)
    for ch in chains:
        rec, poly = loop_record(ch, z, faces_dev)
        loops.append(rec)
        polys.append(poly)
    # nesting depth among closed loops of this solid (even-odd containment of a point of each loop)
    for i, li in enumerate(loops):
        if not li["closed"] or not polys[i]:
            continue
        px, py = polys[i][len(polys[i]) // 2] if len(polys[i]) > 2 else polys[i][0]
        if len(polys[i]) >= 2:
            (ax, ay), (bx, by) = polys[i][0], polys[i][1]
            px, py = 0.5 * (ax + bx), 0.5 * (ay + by)
        d = 0
        for j, lj in enumerate(loops):
            if j != i and lj["closed"] and lj["area"] is not None and li["area"] is not None and lj["area"] > li["area"]:
                if point_in_polygon(px, py, polys[j]):
                    d += 1
        li["depth"] = d
    out["area"] = r(
        sum((a["area"] if a["depth"] % 2 == 0 else -a["area"]) for a in loops if a["closed"] and a["area"] is not None)
    )
    out["loops"] = loops
    out["max_node_degree"] = max((len(v) for v in node_degree.values()), default=0)
    out["region"] = region(body, z)
    ra = out["region"].get("area")
    out["consistent"] = ra is not None and abs(ra - out["area"]) <= 1e-6 * max(abs(ra), 1.0)
    return out


def region(body: oc.Body, z: float) -> dict:
    """Independent check of the section: BRepAlgoAPI_Common of the solid with a planar face z = Z larger
    than the solid. The result faces are the material region at z (outer wire + hole wires, as OCCT's
    classifier decides), so their area is the net cross-section area, nesting and degenerate cases
    included."""
    box = oc.bbox(body.shape)
    f = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0, 0, z), gp_Dir(0, 0, 1)), box[0] - 1, box[3] + 1, box[1] - 1, box[4] + 1).Face()
    com = BRepAlgoAPI_Common(body.shape, f)
    if not com.IsDone():
        return {"error": "BRepAlgoAPI_Common failed"}
    faces = []
    exp = TopExp_Explorer(com.Shape(), TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        outer = BRepTools.OuterWire_s(face)
        holes = []
        wexp = TopExp_Explorer(face, TopAbs_WIRE)
        while wexp.More():
            w = TopoDS.Wire_s(wexp.Current())
            if not w.IsSame(outer):
                holes.append(r(wire_length(w)))
            wexp.Next()
        faces.append({"area": r(face_area(face)), "outer_length": r(wire_length(outer)), "hole_lengths": sorted(holes)})
        exp.Next()
    faces.sort(key=lambda f: -f["area"])
    return {"area": r(sum(f["area"] for f in faces)), "faces": faces}


def wire_length(w) -> float:
    total = 0.0
    exp = TopExp_Explorer(w, TopAbs_EDGE)
    while exp.More():
        total += GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(TopoDS.Edge_s(exp.Current())), LENGTH_TOL)
        exp.Next()
    return total


def z_extent(shape, box) -> tuple[float, float]:
    """Exact lowest and highest z of a shape: distance to planar faces 1 mm below / above its bounding box
    (Bnd_Box is enlarged by tolerances, 1e-7 on B-spline faces)."""
    out = []
    for zt, sgn in ((box[2] - 1.0, -1.0), (box[5] + 1.0, 1.0)):
        f = BRepBuilderAPI_MakeFace(
            gp_Pln(gp_Pnt(0, 0, zt), gp_Dir(0, 0, 1)), box[0] - 1, box[3] + 1, box[1] - 1, box[4] + 1
        ).Face()
        d = BRepExtrema_DistShapeShape(shape, f)
        if not d.IsDone():
            out.append(box[2] if sgn < 0 else box[5])
        else:
            out.append(zt - sgn * d.Value())
    return out[0], out[1]


def horizontal_face_zs(bodies) -> list[float]:
    zs = set()
    for b in bodies:
        exp = TopExp_Explorer(b.shape, TopAbs_FACE)
        while exp.More():
            s = BRepAdaptor_Surface(TopoDS.Face_s(exp.Current()))
            if s.GetType() == GeomAbs_Plane:
                pl = s.Plane()
                if abs(abs(pl.Axis().Direction().Z()) - 1.0) < 1e-12:
                    zs.add(pl.Location().Z())
            exp.Next()
    return sorted(zs)


def vertex_zs(bodies) -> list[float]:
    zs = set()
    for b in bodies:
        exp = TopExp_Explorer(b.shape, TopAbs_VERTEX)
        while exp.More():
            zs.add(BRep_Tool.Pnt_s(TopoDS.Vertex_s(exp.Current())).Z())
            exp.Next()
    return sorted(zs)


# Layers that failed at another layer height than the stored grid's (found by scripts/kernel_layers.sh or
# scripts/stress_kernel.sh), kept as regression layers of the model's reference: stem -> [(z, why)]. They are
# grid layers (compared loop by loop) with a "regression" note.
REGRESSION_LAYERS: dict[str, list[tuple[float, str]]] = {
    "voron0_minisb_adxl_mount_ldo_asm": [
        (288.150003662, "0.3 mm layer 1.5 um above a corner whose vertex is 3 um off its line edge: open chains"),
    ],
    "stress_1_28": [
        (24.3500001, "0.1 mm layer 6.6 um below the top of a spline edge, between two edge samples: section lost"),
    ],
    "voron0_rpi_btt_pico_din_mount_sw2019_asm": [
        (2.95, "0.3 mm layer: a fillet's trace ended on a crossing 6.9 um off its surface, its last span 35 um past and back: 9 um off"),
    ],
}


def choose_layers(zmin: float, zmax: float, bodies, degenerate: bool, stem: str = "") -> list[dict]:
    n = int(math.floor((zmax - zmin) / LAYER_HEIGHT - 0.5 + 1e-9)) + 1  # k with z_k < zmax
    n = max(n, 0)
    ks = sorted({int((i + 0.5) * n / N_GRID_LAYERS) for i in range(N_GRID_LAYERS)}) if n >= N_GRID_LAYERS else list(range(n))
    if ENDS and n >= 4:  # the first and last two layers too (fillets, tangencies, tilted caps live there)
        ks = sorted(set(ks) | {0, 1, n - 2, n - 1})
    layers = [{"z": zmin + LAYER_HEIGHT * (k + 0.5), "kind": "grid", "k": k} for k in ks]
    for z, why in REGRESSION_LAYERS.get(stem, []):
        if all(abs(z - lay["z"]) > 1e-9 for lay in layers):
            layers.append({"z": z, "kind": "grid", "regression": why})
    if degenerate:
        faces = horizontal_face_zs(bodies)
        verts = vertex_zs(bodies)
        extra: list[dict] = []
        top_faces = [f for f in faces if abs(f - zmax) < 1e-7]
        top_verts = [v for v in verts if abs(v - zmax) < 1e-7]
        if top_faces:
            extra.append({"z": top_faces[-1], "kind": "face"})
        elif top_verts:
            extra.append({"z": top_verts[-1], "kind": "tangent_vertex"})
        else:
            extra.append({"z": zmax, "kind": "tangent"})
        inner_faces = [f for f in faces if zmin + 1e-6 < f < zmax - 1e-6]
        if inner_faces:
            extra.append({"z": inner_faces[len(inner_faces) // 2], "kind": "face"})
        inner_verts = [v for v in verts if zmin + 1e-6 < v < zmax - 1e-6 and all(abs(v - f) > 1e-6 for f in faces)]
        if inner_verts:
            extra.append({"z": inner_verts[len(inner_verts) // 2], "kind": "vertex"})
        seen = [lay["z"] for lay in layers]
        for e in extra:
            if all(abs(e["z"] - z) > 1e-9 for z in seen):
                seen.append(e["z"])
                layers.append(e)
    return sorted(layers, key=lambda lay: lay["z"])


def face_type_counts(shape) -> dict[str, int]:
    counts: dict[str, int] = {}
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        t = surface_type_name(BRepAdaptor_Surface(TopoDS.Face_s(exp.Current())).GetType())
        counts[t] = counts.get(t, 0) + 1
        exp.Next()
    return dict(sorted(counts.items()))


def reference_for(path: Path, is_fixture: bool) -> dict:
    t0 = time.perf_counter()
    model = oc.load_step(path)
    t_load = time.perf_counter() - t0
    bodies = model.bodies
    if not bodies:
        raise RuntimeError(f"{path}: no solid found")
    boxes = [oc.bbox(b.shape) for b in bodies]
    bb = [min(x[0] for x in boxes), min(x[1] for x in boxes), min(x[2] for x in boxes)]
    bb += [max(x[3] for x in boxes), max(x[4] for x in boxes), max(x[5] for x in boxes)]
    ext = [z_extent(b.shape, box) for b, box in zip(bodies, boxes)]
    zlo, zhi = min(e[0] for e in ext), max(e[1] for e in ext)
    bb[2], bb[5] = zlo, zhi
    zmin = r(zlo)  # the grid starts at the rounded zmin; every z is stored as the exact double used
    part_count: dict[str, int] = {}
    for b in bodies:
        if b.index_in_part == 0:
            part_count[b.part_key] = part_count.get(b.part_key, 0) + 1
    solids = []
    for i, (b, box, e) in enumerate(zip(bodies, boxes, ext)):
        box = [box[0], box[1], e[0], box[3], box[4], e[1]]  # z exact (Bnd_Box bounds whole tori, ...)
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(b.shape, props, 1e-9)
        nf = sum(face_type_counts(b.shape).values())
        solids.append(
            {
                "index": i,
                "kind": b.kind,
                "part": b.part,
                "instance": b.instance,
                "part_id": b.part_key,
                "solid_in_part": b.index_in_part,
                "part_instances": part_count.get(b.part_key, 1),
                "n_shells": b.n_shells,
                "n_faces": nf,
                "face_types": face_type_counts(b.shape),
                "volume": r(props.Mass()),
                "bbox": [r(v) for v in box],
            }
        )
    global N_GRID_LAYERS, ENDS
    saved = (N_GRID_LAYERS, ENDS)
    if is_stress(path):
        N_GRID_LAYERS, ENDS = 16, True
    try:
        layers = choose_layers(zmin, zhi, bodies, is_fixture or is_stress(path), path.stem)
    finally:
        N_GRID_LAYERS, ENDS = saved
    t1 = time.perf_counter()
    out_layers = []
    for lay in layers:
        z = lay["z"]
        secs = []
        for i, b in enumerate(bodies):
            box = boxes[i]
            if z < box[2] - 1e-6 or z > box[5] + 1e-6:
                continue
            try:
                s = section_solid(b, z)
            except Exception as ex:  # noqa: BLE001 - recorded, never hidden
                s = {"error": f"{type(ex).__name__}: {ex}"}
            if lay["kind"] != "grid":
                for key, dz in (("area_below", -NEIGHBOUR_DZ), ("area_above", NEIGHBOUR_DZ)):
                    try:
                        s[key] = section_solid(b, z + dz).get("area")
                    except Exception:  # noqa: BLE001
                        s[key] = None
            if s.get("error") or s.get("n_section_edges", 0) > 0 or s.get("n_section_vertices", 0) > 0:
                secs.append({"solid": i, **s})
        lay_out = {"z": z, "kind": lay["kind"]}
        for key in ("k", "regression"):
            if key in lay:
                lay_out[key] = lay[key]
        lay_out["n_loops"] = sum(len(s.get("loops", [])) for s in secs)
        lay_out["area"] = r(sum(s.get("area") or 0.0 for s in secs))
        if lay["kind"] != "grid":
            for key in ("area_below", "area_above"):
                lay_out[key] = r(sum(s.get(key) or 0.0 for s in secs))
        lay_out["sections"] = secs
        out_layers.append(lay_out)
    t_sec = time.perf_counter() - t1
    return {
        "format_version": FORMAT_VERSION,
        "generator": {"script": "scripts/reference_sections.py", **oc.generator_info()},
        "unit": "mm",
        "model": str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path),
        "model_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "unit_in_file": model.unit_in_file,
        "layer_height": LAYER_HEIGHT,
        "zmin": zmin,
        "zmax": r(bb[5]),
        "bbox": [r(v) for v in bb],
        "n_solids": len(bodies),
        "n_parts": len(part_count),
        "n_instances": sum(part_count.values()),
        "warnings": model.warnings,
        "step_entities": step_entity_counts(path),
        "solids": solids,
        "layers": out_layers,
        "_timing": {"load_s": t_load, "sections_s": t_sec},
    }


def dump(ref: dict, path: Path) -> None:
    """Compact JSON: header keys one per line, one line per solid and per layer."""
    timing = ref.pop("_timing", None)
    lines = ["{"]
    keys = list(ref.keys())
    for n, k in enumerate(keys):
        v = ref[k]
        comma = "," if n < len(keys) - 1 else ""
        if k in ("solids", "layers"):
            lines.append(f"{json.dumps(k)}:[")
            for m, item in enumerate(v):
                c2 = "," if m < len(v) - 1 else ""
                lines.append(json.dumps(item, separators=(",", ":")) + c2)
            lines.append("]" + comma)
        else:
            lines.append(f"{json.dumps(k)}:{json.dumps(v, separators=(',', ':'))}{comma}")
    lines.append("}")
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    if timing is not None:
        ref["_timing"] = timing


def default_models() -> list[tuple[Path, bool]]:
    fx = sorted((REPO / "models" / "fixtures").glob("*.step"))
    real = sorted(p for p in (REPO / "models" / "real").iterdir() if p.suffix.lower() in (".step", ".stp"))
    stress = sorted((REPO / "models" / "stress").glob("*.step"))
    return [(p, True) for p in fx] + [(p, False) for p in real] + [(p, False) for p in stress]


def is_stress(path: Path) -> bool:
    """models/stress/: random solids from scripts/stress_models.py kept as regression cases; their references
    are made as in scripts/stress_kernel.sh (degenerate planes, 16 grid layers plus the two lowest and highest)."""
    return path.parent.name == "stress" or path.name.startswith("stress_")


def main() -> int:
    global LAYER_HEIGHT, N_GRID_LAYERS
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--out", type=Path, default=REPO / "kernel-tests" / "reference")
    ap.add_argument("--only", default="", help="comma-separated model stems")
    ap.add_argument("--fixture", action="store_true", help="treat the given MODEL files as fixtures (degenerate planes)")
    ap.add_argument("--layer-height", type=float, default=LAYER_HEIGHT, help="grid layer height in mm (default %(default)s)")
    ap.add_argument("--grid", type=int, default=N_GRID_LAYERS, help="grid layers per model, spread over its height; 0: every layer")
    args = ap.parse_args()
    LAYER_HEIGHT = args.layer_height
    N_GRID_LAYERS = args.grid if args.grid > 0 else 10**9
    models = [(p.resolve(), args.fixture or "fixtures" in p.parts) for p in args.models] or default_models()
    if args.only:
        want = set(args.only.split(","))
        models = [(p, f) for p, f in models if p.stem in want]
    args.out.mkdir(parents=True, exist_ok=True)
    failures = 0
    for p, is_fx in models:
        try:
            ref = reference_for(p, is_fx)
        except Exception as ex:  # noqa: BLE001
            print(f"FAIL {p.name}: {type(ex).__name__}: {ex}", file=sys.stderr)
            failures += 1
            continue
        dump(ref, args.out / f"{p.stem}.json")
        nl = sum(lay["n_loops"] for lay in ref["layers"])
        errs = sum(1 for lay in ref["layers"] for s in lay["sections"] if "error" in s)
        opened = sum(1 for lay in ref["layers"] for s in lay["sections"] for lo in s.get("loops", []) if not lo["closed"])
        t = ref["_timing"]
        print(
            f"{p.stem}: {ref['n_solids']} solids, {len(ref['layers'])} layers, {nl} loops, {opened} open, "
            f"{errs} errors, load {t['load_s']:.2f}s, sections {t['sections_s']:.2f}s"
        )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
