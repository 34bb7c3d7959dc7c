#!/usr/bin/env python3
"""Mesh a STEP file with OCCT's BRepMesh and write a binary STL (for the mesh-only peer slicers).

Usage: .venv/bin/python scripts/mesh_stl.py MODEL.step OUT.stl [--deflection D] [--angular A]

--deflection: linear deflection in mm (max distance mesh <-> surface), default 0.005 (absolute, not
relative). --angular: angular deflection in radians, default 0.1. All placed solids of the file (assembly
placements applied, lengths in mm) go into one STL. The STL is written to a temp file and renamed.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import occt_common as oc  # noqa: E402
from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepMesh import BRepMesh_IncrementalMesh  # noqa: E402
from OCP.StlAPI import StlAPI_Writer  # noqa: E402
from OCP.TopAbs import TopAbs_FACE  # noqa: E402
from OCP.TopExp import TopExp_Explorer  # noqa: E402
from OCP.TopLoc import TopLoc_Location  # noqa: E402
from OCP.TopoDS import TopoDS, TopoDS_Compound  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--deflection", type=float, default=0.005)
    ap.add_argument("--angular", type=float, default=0.1)
    args = ap.parse_args()
    model = oc.load_step(args.model)
    if not model.bodies:
        print(f"{args.model}: no solid", file=sys.stderr)
        return 1
    comp = TopoDS_Compound()
    bld = BRep_Builder()
    bld.MakeCompound(comp)
    for b in model.bodies:
        bld.Add(comp, b.shape)
    mesh = BRepMesh_IncrementalMesh(comp, args.deflection, False, args.angular, False)
    mesh.Perform()
    if not mesh.IsDone():
        print(f"{args.model}: BRepMesh failed", file=sys.stderr)
        return 1
    n_tri, missing = 0, 0
    exp = TopExp_Explorer(comp, TopAbs_FACE)
    while exp.More():
        tri = BRep_Tool.Triangulation_s(TopoDS.Face_s(exp.Current()), TopLoc_Location())
        if tri is None:
            missing += 1
        else:
            n_tri += tri.NbTriangles()
        exp.Next()
    if missing:
        print(f"{args.model}: {missing} faces have no triangulation", file=sys.stderr)
        return 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    w = StlAPI_Writer()
    w.ASCIIMode = False
    if not w.Write(comp, str(tmp)):
        print(f"{args.out}: STL write failed", file=sys.stderr)
        return 1
    os.replace(tmp, args.out)
    print(f"{args.out}: {n_tri} triangles, {len(model.bodies)} solids, deflection {args.deflection} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
