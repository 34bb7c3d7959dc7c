"""Shared OCCT helpers for the reference scripts: loading a STEP file into located bodies with names.

Only used by the scripts in this folder (run with the venv python made by scripts/setup_python.sh).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path

from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.IFSelect import IFSelect_ReturnStatus
from OCP.Interface import Interface_Static
from OCP.STEPCAFControl import STEPCAFControl_Reader
from OCP.STEPControl import STEPControl_Reader
from OCP.TCollection import TCollection_ExtendedString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.XCAFApp import XCAFApp_Application
from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ShapeTool


def generator_info() -> dict:
    return {
        "cadquery": version("cadquery"),
        "cadquery-ocp": version("cadquery-ocp"),
        "occt": ".".join(version("cadquery-ocp").split(".")[:3]),
    }


@dataclass
class Body:
    """One placed solid (or, where a part has no solid, one free shell) in model coordinates (mm)."""

    shape: TopoDS_Shape  # located
    kind: str  # "solid" | "shell"
    part: str  # PRODUCT name of the part (XCAF label name)
    instance: str  # path of instance names from the top, joined by "/"
    part_key: str  # identifies the part definition (XCAF label entry)
    index_in_part: int  # index of this solid inside its part's shape
    n_shells: int = 1


@dataclass
class Model:
    path: Path
    bodies: list[Body] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    unit_in_file: str = ""


def _label_name(label: TDF_Label) -> str:
    # IsAttribute first: FindAttribute on a label without a name crashed (segfault) in a process that had
    # imported cadquery before.
    if label.IsNull() or not label.IsAttribute(TDataStd_Name.GetID_s()):
        return ""
    attr = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
        return str(attr.Get().ToExtString())
    return ""


def _label_entry(label: TDF_Label) -> str:
    from OCP.TCollection import TCollection_AsciiString
    from OCP.TDF import TDF_Tool

    s = TCollection_AsciiString()
    TDF_Tool.Entry_s(label, s)
    return s.ToCString()


def file_length_unit(path: Path) -> str:
    """The length unit(s) the file declares, as OCCT reads them (STEPControl_Reader.FileUnits), normalised
    to MM, CM, M, INCH, FOOT, ... ("+"-joined when representation contexts differ)."""
    from OCP.TColStd import TColStd_SequenceOfAsciiString

    rd = STEPControl_Reader()
    if rd.ReadFile(str(path)) != IFSelect_ReturnStatus.IFSelect_RetDone:
        return "unknown"
    lengths, angles, solid_angles = (TColStd_SequenceOfAsciiString() for _ in range(3))
    rd.FileUnits(lengths, angles, solid_angles)
    names = {"MILLIMETRE": "MM", "METRE": "M", "CENTIMETRE": "CM", "MICROMETRE": "UM", "INCH": "INCH", "FOOT": "FOOT"}
    out = []
    for i in range(1, lengths.Length() + 1):
        n = lengths.Value(i).ToCString().upper()
        n = names.get(n, n)
        if n not in out:
            out.append(n)
    return "+".join(out) if out else "unknown"


def load_step(path: Path) -> Model:
    """Read with STEPCAFControl_Reader and walk the assembly tree, applying placements.

    OCCT converts lengths to the session unit (xstep.cascade.unit = MM), so every coordinate is mm."""
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    # No invented names ("SOLID", "=>[0:1:1:2]"): only what the file says. (A process-wide flag: set it
    # every time, make_fixtures also touches it.)
    XCAFDoc_ShapeTool.SetAutoNaming_s(False)
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("XmlXCAF"))
    app.InitDocument(doc)
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(False)
    reader.SetLayerMode(False)
    status = reader.ReadFile(str(path))
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise RuntimeError(f"{path}: STEPCAFControl_Reader.ReadFile failed ({status})")
    if not reader.Transfer(doc):
        raise RuntimeError(f"{path}: STEPCAFControl_Reader.Transfer failed")
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    model = Model(path=path, unit_in_file=file_length_unit(path))

    def walk(label: TDF_Label, loc: TopLoc_Location, inst_path: list[str], owner: str, index: int = 1) -> None:
        """owner: name of the nearest named assembly above (a part without a name of its own takes it);
        an unnamed component appears in the instance path as '#<its 1-based index>'."""
        if tool.IsReference_s(label):
            ref = TDF_Label()
            tool.GetReferredShape_s(label, ref)
            step = _label_name(label) or _label_name(ref) or f"#{index}"
            walk(ref, loc * tool.GetLocation_s(label), inst_path + [step], owner)
            return
        if tool.IsAssembly_s(label):
            comps = TDF_LabelSequence()
            tool.GetComponents_s(label, comps, False)
            for i in range(1, comps.Length() + 1):
                walk(comps.Value(i), loc, inst_path, _label_name(label) or owner, i)
            return
        shape = tool.GetShape_s(label)
        if shape.IsNull():
            model.warnings.append(f"part '{_label_name(label) or owner}' has a null shape")
            return
        placed = shape.Moved(loc)
        part = _label_name(label) or owner
        key = _label_entry(label)
        inst = "/".join(inst_path) if inst_path else part
        n = 0
        exp = TopExp_Explorer(placed, TopAbs_SOLID)
        while exp.More():
            solid = TopoDS.Solid_s(exp.Current())
            shells = TopExp_Explorer(solid, TopAbs_SHELL)
            ns = 0
            while shells.More():
                ns += 1
                shells.Next()
            model.bodies.append(Body(solid, "solid", part, inst, key, n, ns))
            n += 1
            exp.Next()
        exp = TopExp_Explorer(placed, TopAbs_SHELL, TopAbs_SOLID)
        while exp.More():
            model.bodies.append(Body(exp.Current(), "shell", part, inst, key, n))
            model.warnings.append(f"part '{part}' instance '{inst}': free shell outside any solid")
            n += 1
            exp.Next()
        exp = TopExp_Explorer(placed, TopAbs_FACE, TopAbs_SHELL)
        nf = 0
        while exp.More():
            nf += 1
            exp.Next()
        if nf:
            model.warnings.append(f"part '{part}' instance '{inst}': {nf} free faces outside any shell (ignored)")
        if n == 0 and nf == 0:
            model.warnings.append(f"part '{part}' instance '{inst}': no solid, shell or face")

    roots = TDF_LabelSequence()
    tool.GetFreeShapes(roots)
    for i in range(1, roots.Length() + 1):
        walk(roots.Value(i), TopLoc_Location(), [], "", i)
    return model


def load_step_plain(path: Path) -> TopoDS_Shape:
    """STEPControl_Reader's OneShape (all roots, placements applied), for cross-checks and meshing."""
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    reader = STEPControl_Reader()
    status = reader.ReadFile(str(path))
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise RuntimeError(f"{path}: STEPControl_Reader.ReadFile failed ({status})")
    reader.TransferRoots()
    return reader.OneShape()


def bbox(shape: TopoDS_Shape) -> list[float]:
    """Tight axis-aligned box [xmin, ymin, zmin, xmax, ymax, zmax] (exact geometry, no triangulation)."""
    b = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, b, False, False)
    if b.IsVoid():
        return []
    return list(b.Get())
