#!/usr/bin/env python3
"""Generate the STEP test fixtures with cadquery / OCCT.

Usage: .venv/bin/python scripts/make_fixtures.py [OUT_DIR]   (default: models/fixtures)

Every fixture is built from the parameters in FIXTURES below (also written to OUT_DIR/MANIFEST.json) and
written with OCCT's STEP writer (AP214, pcurves on, precision mode 0). The FILE_NAME time stamp is replaced by
a fixed one, so that a rerun writes the same bytes. All sizes are mm and fit a 200 x 200 x 200 bed; every part
stands on z = 0 unless said otherwise.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

import cadquery as cq
from OCP.IFSelect import IFSelect_ReturnStatus
from OCP.Interface import Interface_Static
from OCP.STEPControl import STEPControl_AsIs

REPO = Path(__file__).resolve().parent.parent
FIXED_STAMP = "2000-01-01T00:00:00"


# ----------------------------------------------------------------------------------------------------------
# writers


def _set_common_write_params(unit: str) -> None:
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetIVal_s("write.surfacecurve.mode", 1)
    Interface_Static.SetIVal_s("write.precision.mode", 0)
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    Interface_Static.SetCVal_s("write.step.unit", unit)


def _normalise_header(path: Path, description: str) -> None:
    """Fix the FILE_NAME time stamp and put the fixture description into FILE_DESCRIPTION."""
    text = path.read_text()
    text = re.sub(
        r"FILE_NAME\('([^']*)','[^']*'",
        lambda m: f"FILE_NAME('{path.stem}','{FIXED_STAMP}'",
        text,
        count=1,
    )
    desc = re.sub(r"[^A-Za-z0-9 ,.;:=()+\-_/]", "", description)[:240]
    text = re.sub(
        r"FILE_DESCRIPTION\(\('[^']*'\)",
        lambda m: f"FILE_DESCRIPTION(('nurbslice fixture: {desc}')",
        text,
        count=1,
    )
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _new_doc():
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    app.InitDocument(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    tool.SetAutoNaming_s(False)
    return doc, tool


def _name(label, name: str) -> None:
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name

    TDataStd_Name.Set_s(label, TCollection_ExtendedString(name))


def _write_doc(doc, path: Path, description: str, unit: str) -> None:
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.XSControl import XSControl_WorkSession

    _set_common_write_params(unit)
    writer = STEPCAFControl_Writer(XSControl_WorkSession(), False)
    writer.SetNameMode(True)
    writer.SetColorMode(False)
    writer.SetLayerMode(False)
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise RuntimeError(f"{path}: STEP transfer failed")
    if writer.Write(str(path)) != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise RuntimeError(f"{path}: STEP write failed")
    _normalise_header(path, description)


def _baked(shape: cq.Shape):
    """The TopoDS shape with any top-level location baked into its geometry (else XCAF writes an extra
    product level for the location)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
    from OCP.TopLoc import TopLoc_Location

    s = shape.wrapped
    if s.Location().IsIdentity():
        return s
    trsf = s.Location().Transformation()
    return BRepBuilderAPI_Transform(s.Located(TopLoc_Location()), trsf, True).Shape()


def write_part(shape: cq.Shape, path: Path, name: str, description: str, unit: str = "MM") -> None:
    """One PRODUCT named `name` holding the shape."""
    doc, tool = _new_doc()
    _name(tool.AddShape(_baked(shape), False), name)
    _write_doc(doc, path, description, unit)


def write_assembly(node, path: Path, description: str) -> None:
    """node = (assembly name, [(instance name, cadquery Location, child)]), child = node or (part name, shape).

    A part object that appears under several instances becomes one PRODUCT with several occurrences."""
    from OCP.TopLoc import TopLoc_Location  # noqa: F401

    doc, tool = _new_doc()
    part_labels: dict[int, object] = {}

    def add(n):
        name, body = n
        if isinstance(body, cq.Shape):
            key = id(body)
            if key not in part_labels:
                lab = tool.AddShape(_baked(body), False)
                _name(lab, name)
                part_labels[key] = lab
            return part_labels[key]
        lab = tool.NewShape()
        _name(lab, name)
        for inst_name, loc, child in body:
            comp = tool.AddComponent(lab, add(child), loc.wrapped)
            _name(comp, inst_name)
        return lab

    add(node)
    tool.UpdateAssemblies()
    _write_doc(doc, path, description, "MM")


# ----------------------------------------------------------------------------------------------------------
# fixtures: each builder returns (shape or assembly, parameters dict)


def box():
    p = dict(dx=40.0, dy=30.0, dz=20.0, placement="centred in x,y; z from 0")
    s = cq.Workplane("XY").box(p["dx"], p["dy"], p["dz"], centered=(True, True, False)).val()
    return s, p


def box_holes():
    p = dict(
        dx=50.0,
        dy=40.0,
        dz=16.0,
        vertical_holes=[dict(x=-12.0, y=-8.0, d=8.0), dict(x=14.0, y=10.0, d=5.0)],
        horizontal_hole=dict(axis="x", y=0.0, z=8.0, d=6.0),
    )
    s = cq.Workplane("XY").box(p["dx"], p["dy"], p["dz"], centered=(True, True, False))
    for h in p["vertical_holes"]:
        cyl = cq.Solid.makeCylinder(h["d"] / 2, p["dz"] + 2, cq.Vector(h["x"], h["y"], -1))
        s = s.cut(cyl)
    hh = p["horizontal_hole"]
    cyl = cq.Solid.makeCylinder(
        hh["d"] / 2, p["dx"] + 2, cq.Vector(-p["dx"] / 2 - 1, hh["y"], hh["z"]), cq.Vector(1, 0, 0)
    )
    s = s.cut(cyl)
    return s.val(), p


def cylinder():
    p = dict(radius=10.0, height=25.0, axis="z", base=[0.0, 0.0, 0.0])
    return cq.Solid.makeCylinder(p["radius"], p["height"]), p


def cone():
    p = dict(r_bottom=15.0, r_top=5.0, height=20.0, axis="z", base=[0.0, 0.0, 0.0])
    return cq.Solid.makeCone(p["r_bottom"], p["r_top"], p["height"]), p


def sphere():
    p = dict(radius=12.0, centre=[0.0, 0.0, 12.0])
    s = cq.Solid.makeSphere(p["radius"], cq.Vector(*p["centre"]), angleDegrees1=-90, angleDegrees2=90)
    return s, p


def torus():
    p = dict(major_radius=15.0, minor_radius=5.0, centre=[0.0, 0.0, 5.0], axis="z")
    s = cq.Solid.makeTorus(p["major_radius"], p["minor_radius"], cq.Vector(*p["centre"]), cq.Vector(0, 0, 1))
    return s, p


def fillets_chamfers():
    p = dict(
        dx=40.0,
        dy=30.0,
        dz=15.0,
        vertical_edge_fillet=4.0,
        top_edge_chamfer=1.5,
        centre_hole_d=10.0,
        hole_top_fillet=1.0,
        bottom_edge_fillet=1.0,
    )
    s = (
        cq.Workplane("XY")
        .box(p["dx"], p["dy"], p["dz"], centered=(True, True, False))
        .edges("|Z")
        .fillet(p["vertical_edge_fillet"])
        .faces(">Z")
        .edges()
        .chamfer(p["top_edge_chamfer"])
        .faces(">Z")
        .workplane()
        .hole(p["centre_hole_d"])
        .faces(">Z")
        .edges("%CIRCLE")
        .edges(cq.selectors.RadiusNthSelector(0))
        .fillet(p["hole_top_fillet"])
        .faces("<Z")
        .edges()
        .fillet(p["bottom_edge_fillet"])
    )
    return s.val(), p


def loft():
    p = dict(bottom=dict(kind="rect", dx=30.0, dy=20.0, z=0.0), top=dict(kind="circle", r=10.0, z=25.0), ruled=False)
    s = (
        cq.Workplane("XY")
        .rect(p["bottom"]["dx"], p["bottom"]["dy"])
        .workplane(offset=p["top"]["z"])
        .circle(p["top"]["r"])
        .loft(ruled=p["ruled"])
    )
    return s.val(), p


def revolve_spline():
    # profile in the xz plane (x = radius, z = height), revolved 360 deg about z
    pts = [(12.0, 0.0), (16.0, 6.0), (10.0, 14.0), (13.0, 22.0), (8.0, 30.0)]
    p = dict(profile_spline_rz=[list(q) for q in pts], axis="z", angle_deg=360.0, closed_by="lines to the axis")
    wp = (
        cq.Workplane("XZ")
        .moveTo(0, 0)
        .lineTo(*pts[0])
        .spline(pts[1:], includeCurrent=True)
        .lineTo(0, pts[-1][1])
        .close()
    )
    s = wp.revolve(360.0, (0, 0, 0), (0, 1, 0))
    return s.val(), p


def sweep():
    path_pts = [(0.0, 0.0, 0.0), (5.0, 2.0, 12.0), (6.0, 8.0, 24.0), (3.0, 12.0, 36.0)]
    p = dict(
        profile=dict(kind="circle", r=3.0, plane="z=0"),
        note="path curvature radius >= 7.1 mm > profile radius: the tube does not self-intersect",
        path_spline=[list(q) for q in path_pts],
        path_tangents=[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]],
        frenet=False,
        transition="right",
    )
    path = cq.Workplane("XY").spline(path_pts, tangents=[(0, 0, 1), (0, 0, 1)], includeCurrent=False)
    s = cq.Workplane("XY").circle(p["profile"]["r"]).sweep(path, isFrenet=False)
    return s.val(), p


def tilted_cylinder():
    p = dict(radius=8.0, height=30.0, axis_tilt_deg=30.0, tilt_about="x", base_centre=[0.0, 0.0, 0.0])
    a = math.radians(p["axis_tilt_deg"])
    d = cq.Vector(0, -math.sin(a), math.cos(a))
    s = cq.Solid.makeCylinder(p["radius"], p["height"], cq.Vector(0, 0, 0), d)
    return s, p


def void_box():
    p = dict(
        outer=dict(dx=40.0, dy=40.0, dz=30.0, z0=0.0),
        inner_void=dict(dx=24.0, dy=20.0, dz=18.0, z0=6.0),
        note="inner box cut fully inside: one SOLID with two CLOSED_SHELLs (BREP_WITH_VOIDS)",
    )
    o, i = p["outer"], p["inner_void"]
    outer = cq.Solid.makeBox(o["dx"], o["dy"], o["dz"], cq.Vector(-o["dx"] / 2, -o["dy"] / 2, o["z0"]))
    inner = cq.Solid.makeBox(i["dx"], i["dy"], i["dz"], cq.Vector(-i["dx"] / 2, -i["dy"] / 2, i["z0"]))
    s = outer.cut(inner)
    solids = s.Solids()
    assert len(solids) == 1 and len(solids[0].Shells()) == 2, "void_box must be one solid with two shells"
    return solids[0], p


def assembly_nested():
    p = dict(
        structure="products top, base_plate, sub, post, pin; top = (base_plate, sub), sub = (post, pin_a, pin_b); pin_a and pin_b are two instances of product pin",
        base_plate=dict(dx=60.0, dy=40.0, dz=6.0, loc="identity"),
        post=dict(radius=6.0, height=30.0, loc_in_sub="rot y 15 deg about origin"),
        pin=dict(kind="cone frustum", r_bottom=3.0, r_top=1.5, height=12.0),
        pin_instances=[
            dict(name="pin_a", loc_in_sub="move (18,0,0) then rot x 90 deg"),
            dict(name="pin_b", loc_in_sub="move (-18,4,2) then rot y -40 deg"),
        ],
        sub_loc="rot x 20 deg, then rot z 35 deg, then move (10,-5,8)",
    )
    base = ("base_plate", cq.Workplane("XY").box(60.0, 40.0, 6.0, centered=(True, True, False)).val())
    post = ("post", cq.Solid.makeCylinder(6.0, 30.0))
    pin = ("pin", cq.Solid.makeCone(3.0, 1.5, 12.0))

    def rot(axis, deg):
        return cq.Location(cq.Vector(0, 0, 0), cq.Vector(*axis), deg)

    def move(x, y, z):
        return cq.Location(cq.Vector(x, y, z))

    sub = (
        "sub",
        [
            ("post", rot((0, 1, 0), 15.0), post),
            ("pin_a", move(18, 0, 0) * rot((1, 0, 0), 90.0), pin),
            ("pin_b", move(-18, 4, 2) * rot((0, 1, 0), -40.0), pin),
        ],
    )
    top = (
        "top",
        [
            ("base_plate", cq.Location(), base),
            ("sub", move(10, -5, 8) * rot((0, 0, 1), 35.0) * rot((1, 0, 0), 20.0), sub),
        ],
    )
    return top, p


def inch_part():
    p = dict(
        dx_in=2.0,
        dy_in=1.0,
        dz_in=0.5,
        hole_d_in=0.25,
        hole_at_in=[0.5, 0.0],
        written_unit="INCH",
        note="geometry is built in mm (2 x 1 x 0.5 in = 50.8 x 25.4 x 12.7 mm); the file stores inches",
    )
    mm = 25.4
    s = cq.Workplane("XY").box(p["dx_in"] * mm, p["dy_in"] * mm, p["dz_in"] * mm, centered=(True, True, False))
    s = s.cut(
        cq.Solid.makeCylinder(p["hole_d_in"] * mm / 2, 20 * mm, cq.Vector(p["hole_at_in"][0] * mm, 0, -mm))
    )
    return s.val(), p


def extruded_spline():
    pts = [(20.0, 0.0), (8.0, 14.0), (-10.0, 12.0), (-18.0, -4.0), (-4.0, -16.0), (12.0, -12.0)]
    p = dict(
        profile="closed periodic spline through points (xy), plus one straight chord",
        points=[list(q) for q in pts],
        height=18.0,
        direction="z",
    )
    # one periodic B-spline edge would give a single closed face; use two spline edges + a line so that
    # the side faces are several extrusion faces meeting at vertical seams.
    wp = (
        cq.Workplane("XY")
        .moveTo(*pts[0])
        .spline(pts[1:4], includeCurrent=True)
        .spline(pts[4:], includeCurrent=True)
        .close()
    )
    s = wp.extrude(p["height"])
    return s.val(), p


# ----------------------------------------------------------------------------------------------------------
# harder shapes: what CAD systems write for threads, fillets on splines, tilted quadrics, closed surfaces of
# revolution bounded by a pole only, swept pipes, lofts through ellipses, trimmed spheres, twisted extrusions


def thread():
    p = dict(pitch=2.0, height=8.0, helix_radius=4.0, profile="triangle 0.8 deep, 1.2 wide in plane XZ",
             core=dict(r=4.05, z0=-0.5, height=9.0), note="helical sweep (Frenet) united with a core cylinder")
    helix = cq.Wire.makeHelix(pitch=p["pitch"], height=p["height"], radius=p["helix_radius"])
    prof = cq.Workplane("XZ").center(p["helix_radius"], 0).polyline([(0, -0.6), (0.8, 0), (0, 0.6)]).close()
    th = prof.sweep(cq.Workplane("XY").add(helix), isFrenet=True)
    c = p["core"]
    core = cq.Workplane("XY").circle(c["r"]).extrude(c["height"]).translate((0, 0, c["z0"]))
    return core.union(th).val(), p


def spline_fillet():
    pts = [(0.0, 0.0), (15.0, -5.0), (30.0, 5.0), (25.0, 20.0), (5.0, 18.0)]
    p = dict(periodic_spline=[list(q) for q in pts], height=10.0, top_fillet=2.0,
             note="periodic spline profile extruded, its top edge filleted: a closed B-spline fillet face with a seam")
    s = (cq.Workplane("XY").spline(pts, periodic=True, includeCurrent=False).close().extrude(p["height"])
         .edges(">Z").fillet(p["top_fillet"]))
    return s.val(), p


def tilted_torus_cone():
    p = dict(plate=dict(dx=40.0, dy=40.0, dz=3.0), torus=dict(major=8.0, minor=2.5, centre=[0, 0, 8], axis=[1, 0.3, 2]),
             cone=dict(r1=5.0, r2=1.5, height=10.0, base=[12, 12, 2], axis=[-0.4, 0.2, 1]),
             note="tilted torus (its top is a closed section inside the face, off every edge) and tilted cone united with a plate")
    plate = cq.Workplane("XY").box(40, 40, 3).translate((0, 0, 1.5))
    t, c = p["torus"], p["cone"]
    tor = cq.Solid.makeTorus(t["major"], t["minor"], pnt=cq.Vector(*t["centre"]), dir=cq.Vector(*t["axis"]))
    cone = cq.Solid.makeCone(c["r1"], c["r2"], c["height"], pnt=cq.Vector(*c["base"]), dir=cq.Vector(*c["axis"]))
    return plate.union(cq.Workplane().add(tor)).union(cq.Workplane().add(cone)).val(), p


def tilted_holes():
    p = dict(block=dict(dx=40.0, dy=30.0, dz=15.0),
             hole1=dict(r=3.0, base=[-10, 0, -10], axis=[0.5, 0.2, 1]),
             hole2=dict(r=2.0, base=[10, -20, 7], axis=[0, 1, 0.3]),
             ellipse_pocket=dict(centre=[8, 8], a=5.0, b=3.0, depth=6.0),
             countersink=dict(centre=[-16, -16], d=3.0, csk_d=6.0, angle=90.0))
    blk = cq.Workplane("XY").box(40, 30, 15).translate((0, 0, 7.5))
    for k in ("hole1", "hole2"):
        h = p[k]
        blk = blk.cut(cq.Workplane().add(cq.Solid.makeCylinder(h["r"], 60, pnt=cq.Vector(*h["base"]), dir=cq.Vector(*h["axis"]))))
    blk = blk.faces(">Z").workplane().center(8, 8).ellipse(5, 3).cutBlind(-6)
    blk = blk.faces(">Z").workplane().center(-16, -16).cskHole(3, 6, 90)
    return blk.val(), p


def closed_revolution():
    prof = [(0.0, 0.0), (10.0, 0.01), (14.0, 10.0), (8.0, 20.0), (11.0, 30.0), (0.0, 30.0)]
    p = dict(profile_spline_xz=[list(q) for q in prof], axis="z through the origin, then tilted 25 deg about x, raised 20",
             note="a closed spline revolved: one face, a SURFACE_OF_REVOLUTION bounded only by a VERTEX_LOOP at a pole")
    s = (cq.Workplane("XZ").spline(prof, includeCurrent=False).close().revolve(360, (0, 0, 0), (0, 1, 0)))
    s = s.rotate((0, 0, 0), (1, 0, 0), 25).translate((0, 0, 20))
    return s.val(), p


def spline_pipe():
    pts = [(0, 0, 0), (10, 5, 8), (0, 15, 16), (-8, 5, 24)]
    p = dict(path_spline=[list(q) for q in pts], outer_r=2.0, inner_r=1.2, transition="round")
    path = cq.Workplane("XY").spline(pts, includeCurrent=False)
    s = cq.Workplane("XY").circle(2.0).circle(1.2).sweep(path, transition="round")
    return s.val(), p


def loft_ellipse():
    p = dict(sections=["circle r=8 at z=0", "rect 14 x 8 at z=10", "ellipse 9 x 4 turned 30 deg at z=20"])
    s = (cq.Workplane("XY").circle(8).workplane(offset=10).rect(14, 8)
         .workplane(offset=10).transformed(rotate=(0, 0, 30)).ellipse(9, 4).loft(combine=True))
    return s.val(), p


def sphere_box():
    p = dict(sphere_r=12.0, box=[20.0, 20.0, 30.0], cross_hole=dict(r=4.0, axis="x"), raised=12.0,
             note="sphere trimmed by a box and a cross hole: spherical faces with poles cut off")
    s = cq.Workplane("XY").sphere(12).intersect(cq.Workplane("XY").box(20, 20, 30)).cut(
        cq.Workplane("YZ").circle(4).extrude(30, both=True))
    return s.translate((0, 0, 12)).val(), p


def twist():
    p = dict(rect=[12.0, 6.0], height=15.0, twist_deg=90.0)
    return cq.Workplane("XY").rect(12, 6).twistExtrude(15, 90).val(), p


def _sewn_solid(faces, tol: float) -> cq.Shape:
    """The solid of the one closed shell that `faces` sew into within `tol`, oriented outward."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing
    from OCP.BRepLib import BRepLib
    from OCP.TopAbs import TopAbs_SHELL
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS, TopoDS_Solid

    sew = BRepBuilderAPI_Sewing(tol)
    for f in faces:
        sew.Add(f)
    sew.Perform()
    shell = TopoDS.Shell_s(TopExp_Explorer(sew.SewedShape(), TopAbs_SHELL).Current())
    solid = TopoDS_Solid()
    BRep_Builder().MakeSolid(solid)
    BRep_Builder().Add(solid, shell)
    BRepLib.OrientClosedSolid_s(solid)
    return cq.Shape.cast(solid)


def _half_lemon(R: float, r: float) -> cq.Shape:
    """The upper half of the inner (lemon) sheet of a spindle torus (major R < minor r) about z through the
    origin, closed by the disc of radius r - R at z = 0: an ogive nose with its tip at z = sqrt(r^2 - R^2)."""
    from OCP.gp import gp_Torus, gp_Ax2, gp_Ax3, gp_Circ, gp_Pln, gp_Pnt, gp_Dir
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire

    c = gp_Pnt(0, 0, 0)
    tip = math.acos(-R / r)  # where R + r cos v = 0: the lemon is v in (tip, 2 pi - tip)
    side = BRepBuilderAPI_MakeFace(gp_Torus(gp_Ax3(c, gp_Dir(0, 0, 1)), R, r), 0, 2 * math.pi, tip, math.pi).Face()
    rim = BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(c, gp_Dir(0, 0, 1)), r - R)).Edge()
    base = BRepBuilderAPI_MakeFace(gp_Pln(c, gp_Dir(0, 0, -1)), BRepBuilderAPI_MakeWire(rim).Wire()).Face()
    return _sewn_solid([side, base], 1e-7)


def ogive():
    p = dict(major_radius=4.0, minor_radius=10.0, axis="z through the origin", base_z=0.0,
             note="half the lemon sheet of a spindle torus on a disc: OCCT writes its surface as a "
                  "SURFACE_OF_REVOLUTION, rewritten to DEGENERATE_TOROIDAL_SURFACE(..,4.,10.,.F.) as Onshape writes it")
    return _half_lemon(p["major_radius"], p["minor_radius"]), p


def ogive_tilted():
    p = dict(major_radius=4.0, minor_radius=10.0, tilt_deg_about_x=30.0, raised=5.0,
             note="the ogive's shape tilted, as OCCT writes it: a SURFACE_OF_REVOLUTION whose profile ends on its "
                  "axis (a pole); the tilted tip sits below the dome's top")
    s = _half_lemon(p["major_radius"], p["minor_radius"]).rotate((0, 0, 0), (1, 0, 0), 30).translate((0, 0, 5))
    return s, p


def degenerate_torus_text(path: Path, R: float, r: float, entity: str = "DEGENERATE_TOROIDAL_SURFACE") -> None:
    """Rewrite the one SURFACE_OF_REVOLUTION of `path` (OCCT's form of a spindle torus) as the
    DEGENERATE_TOROIDAL_SURFACE with select_outer .F. of the same parametrization: axis from its AXIS1_PLACEMENT,
    u = 0 along x (the revolved profile's half plane, at u = 0 the torus point lies across the axis). With
    entity TOROIDAL_SURFACE: the plain torus of major radius R < r instead, whose formula covers both sheets
    (as EUCLID writes a screw's domed head)."""

    t = path.read_text()
    m = re.search(r"#(\d+) = SURFACE_OF_REVOLUTION\('',#\d+,#(\d+)\);", t)
    a = re.search(rf"#{m.group(2)} = AXIS1_PLACEMENT\('',#(\d+),#(\d+)\);", t)
    top = max(int(n) for n in re.findall(r"^#(\d+) =", t, re.M))
    tail = ",.F." if entity == "DEGENERATE_TOROIDAL_SURFACE" else ""
    t = t.replace(m.group(0), f"#{m.group(1)} = {entity}('',#{top + 1},{float(R)!r},{float(r)!r}{tail});")
    t = t.replace("ENDSEC;\nEND-ISO", f"#{top + 1} = AXIS2_PLACEMENT_3D('',#{a.group(1)},#{a.group(2)},#{top + 2});\n"
                  f"#{top + 2} = DIRECTION('',(1.,0.,0.));\nENDSEC;\nEND-ISO")
    path.write_text(t)


def _far_sheets_screw(R: float, r: float) -> cq.Shape:
    """A screw blank about z whose countersink and domed head lie on the far sheets of their surfaces:
    a shank (cylinder r 5, z 0-10), a 45 degree countersink (rho = z - 5, z 10-15) on the nappe beyond the
    apex of a cone whose placement is at the origin pointing down with radius 5 there, a rim (cylinder r 10,
    z 15-17) and a dome from the rim to a tip on the axis on the inner (lemon) sheet of a spindle torus of
    major radius R < minor radius r. A bottom disc closes it."""
    from OCP.gp import gp_Ax2, gp_Ax3, gp_Circ, gp_Cone, gp_Cylinder, gp_Dir, gp_Pln, gp_Pnt, gp_Torus
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire

    up = gp_Dir(0, 0, 1)

    def ax(h, d=up):
        return gp_Ax3(gp_Pnt(0, 0, h), d)

    s45 = math.sin(math.pi / 4)
    v_rim = math.pi - math.acos((10 + R) / r)  # the lemon point at rho = 10, above the torus centre
    zc = 17 - r * math.sin(v_rim)
    v_tip = math.acos(-R / r)
    faces = [
        BRepBuilderAPI_MakeFace(gp_Cylinder(ax(0), 5), 0, 2 * math.pi, 0, 10).Face(),
        BRepBuilderAPI_MakeFace(gp_Cone(ax(0, gp_Dir(0, 0, -1)), math.pi / 4, 5), 0, 2 * math.pi,
                                -15 / s45, -10 / s45).Face(),
        BRepBuilderAPI_MakeFace(gp_Cylinder(ax(15), 10), 0, 2 * math.pi, 0, 2).Face(),
        BRepBuilderAPI_MakeFace(gp_Torus(ax(zc), R, r), 0, 2 * math.pi, v_tip, v_rim).Face(),
        BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(0, 0, 0), gp_Dir(0, 0, -1)), BRepBuilderAPI_MakeWire(
            BRepBuilderAPI_MakeEdge(gp_Circ(gp_Ax2(gp_Pnt(0, 0, 0), up), 5)).Edge()).Wire()).Face(),
    ]
    return _sewn_solid(faces, 1e-6)


def far_sheets_screw():
    p = dict(major_radius=8.25, minor_radius=54.87, shank=[5.0, 10.0], countersink_deg=45.0, rim=[10.0, 2.0],
             note="as a EUCLID screw is written: the countersink's CONICAL_SURFACE (radius 5 at its placement, "
                  "axis down) holds it beyond the apex, and the dome's surface, which OCCT writes as a "
                  "SURFACE_OF_REVOLUTION, is rewritten to TOROIDAL_SURFACE(..,8.25,54.87): major below minor, the "
                  "face on the inner sheet the torus formula also covers; the tip is at z = 19.5")
    return _far_sheets_screw(p["major_radius"], p["minor_radius"]), p


def placed_part():
    p = dict(
        local_size=[12.0, 30.0, 20.0],
        hole_radius=3.0,
        hole_at_local_yz=[8.0, 10.0],
        step_cut_local=[[0.0, 18.0, 0.0], [6.0, 30.0, 10.0]],
        placement=dict(origin=[12.0, -7.0, 3.0], axis=[1.0, 0.0, 0.0], ref_direction=[0.0, 0.0, -1.0]),
        note="a block with a hole along local x and a stepped corner, its coordinates written in a frame of its "
             "own: an AXIS2_PLACEMENT_3D among the items of its ADVANCED_BREP_SHAPE_REPRESENTATION that no "
             "ITEM_DEFINED_TRANSFORMATION uses (as SolidWorks writes a part exported in a coordinate system of "
             "its own). OCCT (read.step.root.transformation) places the root shape by it: local z is world x, "
             "local x world -z, the hole vertical",
    )
    dx, dy, dz = p["local_size"]
    s = cq.Workplane("XY").box(dx, dy, dz, centered=False)
    (a, b) = p["step_cut_local"]
    s = s.cut(cq.Workplane("XY").box(b[0] - a[0], b[1] - a[1], b[2] - a[2], centered=False).translate(tuple(a)))
    hy, hz = p["hole_at_local_yz"]
    s = s.cut(cq.Solid.makeCylinder(p["hole_radius"], dx + 2, cq.Vector(-1, hy, hz), cq.Vector(1, 0, 0)))
    return s.val(), p


def placed_text(path: Path, origin, axis, ref) -> None:
    """Put the representation of the one part of `path` in the frame (origin, axis, ref): a new
    AXIS2_PLACEMENT_3D replaces the identity one OCCT writes among the ADVANCED_BREP_SHAPE_REPRESENTATION's
    items (the geometry's coordinates are unchanged, so they are now coordinates in that frame)."""

    t = path.read_text()
    m = re.search(r"(#\d+ = ADVANCED_BREP_SHAPE_REPRESENTATION\('',\()(#\d+),(#\d+)(\),#\d+\);)", t)
    axis_item = [g for g in (m.group(2), m.group(3)) if re.search(rf"^{g} = AXIS2_PLACEMENT_3D", t, re.M)][0]
    top = max(int(n) for n in re.findall(r"^#(\d+) =", t, re.M))
    fmt = lambda v: ",".join(f"{c:.1f}" for c in v)  # noqa: E731
    new = (f"#{top + 1} = AXIS2_PLACEMENT_3D('',#{top + 2},#{top + 3},#{top + 4});\n"
           f"#{top + 2} = CARTESIAN_POINT('',({fmt(origin)}));\n#{top + 3} = DIRECTION('',({fmt(axis)}));\n"
           f"#{top + 4} = DIRECTION('',({fmt(ref)}));\n")
    t = t.replace(m.group(0), m.group(0).replace(axis_item, f"#{top + 1}", 1))
    t = t.replace("ENDSEC;\nEND-ISO", new + "ENDSEC;\nEND-ISO")
    path.write_text(t)


FIXTURES = {
    "box": (box, "part"),
    "box_holes": (box_holes, "part"),
    "cylinder": (cylinder, "part"),
    "cone": (cone, "part"),
    "sphere": (sphere, "part"),
    "torus": (torus, "part"),
    "fillets_chamfers": (fillets_chamfers, "part"),
    "loft": (loft, "part"),
    "revolve_spline": (revolve_spline, "part"),
    "sweep": (sweep, "part"),
    "tilted_cylinder": (tilted_cylinder, "part"),
    "void_box": (void_box, "part"),
    "assembly_nested": (assembly_nested, "assembly"),
    "inch_part": (inch_part, "inch"),
    "extruded_spline": (extruded_spline, "part"),
    "thread": (thread, "part"),
    "spline_fillet": (spline_fillet, "part"),
    "tilted_torus_cone": (tilted_torus_cone, "part"),
    "tilted_holes": (tilted_holes, "part"),
    "closed_revolution": (closed_revolution, "part"),
    "spline_pipe": (spline_pipe, "part"),
    "loft_ellipse": (loft_ellipse, "part"),
    "sphere_box": (sphere_box, "part"),
    "twist": (twist, "part"),
    "ogive": (ogive, "lemon"),
    "ogive_tilted": (ogive_tilted, "part"),
    "placed_part": (placed_part, "placed"),
    "far_sheets_screw": (far_sheets_screw, "spindle"),
}


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else REPO / "models" / "fixtures"
    out.mkdir(parents=True, exist_ok=True)
    manifest = {}
    for name, (builder, kind) in FIXTURES.items():
        obj, params = builder()
        path = out / f"{name}.step"
        desc = f"{name} {json.dumps(params, sort_keys=True)}"
        if kind == "assembly":
            write_assembly(obj, path, desc)
        else:
            if not obj.isValid():
                raise RuntimeError(f"{name}: built shape is not valid")
            write_part(obj, path, name, desc, unit="INCH" if kind == "inch" else "MM")
            if kind == "lemon":
                degenerate_torus_text(path, params["major_radius"], params["minor_radius"])
            if kind == "spindle":
                degenerate_torus_text(path, params["major_radius"], params["minor_radius"], "TOROIDAL_SURFACE")
            if kind == "placed":
                pl = params["placement"]
                placed_text(path, pl["origin"], pl["axis"], pl["ref_direction"])
        manifest[name] = dict(file=path.name, kind=kind, unit_in_file="INCH" if kind == "inch" else "MM", params=params)
        print(f"wrote {path}")
    (out / "MANIFEST.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
