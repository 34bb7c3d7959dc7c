#!/usr/bin/env python3
"""Check that STEP files open in OCCT with both readers and that the two agree.

Usage: .venv/bin/python scripts/occt_open_check.py MODEL.step...

For each file: STEPControl_Reader (TransferRoots + OneShape) and STEPCAFControl_Reader (assembly walk with
placements, as scripts/reference_sections.py uses it). Prints solids found by each, the total volume, the
bounding box, the declared length unit and the entity counts of ADVANCED_FACE / MANIFOLD_SOLID_BREP /
BREP_WITH_VOIDS. Exit 1 when a file fails to open or the readers disagree (solid count, volume 1e-9 rel.).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import occt_common as oc  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.TopAbs import TopAbs_SOLID  # noqa: E402
from OCP.TopExp import TopExp_Explorer  # noqa: E402
from reference_sections import step_entity_counts  # noqa: E402


def volume(shape) -> float:
    p = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, p, 1e-9)
    return p.Mass()


def main(argv: list[str]) -> int:
    bad = 0
    print(f"{'file':46s} {'unit':5s} {'faces':>6s} {'plain':>5s} {'xcaf':>5s} {'volume mm3':>16s}  bbox / notes")
    for a in argv[1:]:
        p = Path(a)
        notes = []
        try:
            plain = oc.load_step_plain(p)
            solids_plain = []
            exp = TopExp_Explorer(plain, TopAbs_SOLID)
            while exp.More():
                solids_plain.append(exp.Current())
                exp.Next()
        except Exception as ex:  # noqa: BLE001
            print(f"{p.name:46s} STEPControl_Reader FAILED: {ex}")
            bad += 1
            continue
        try:
            model = oc.load_step(p)
        except Exception as ex:  # noqa: BLE001
            print(f"{p.name:46s} STEPCAFControl_Reader FAILED: {ex}")
            bad += 1
            continue
        v_plain = sum(volume(s) for s in solids_plain)
        v_xcaf = sum(volume(b.shape) for b in model.bodies if b.kind == "solid")
        n_x = sum(1 for b in model.bodies if b.kind == "solid")
        if n_x != len(solids_plain):
            notes.append(f"solid count differs ({len(solids_plain)} vs {n_x})")
        if abs(v_plain - v_xcaf) > 1e-9 * max(abs(v_plain), 1):
            notes.append(f"volume differs ({v_plain} vs {v_xcaf})")
        ok = not notes
        notes += model.warnings
        ent = step_entity_counts(p)
        bb = oc.bbox(plain)
        print(
            f"{p.name[:46]:46s} {model.unit_in_file:5s} {ent.get('ADVANCED_FACE', 0):6d} {len(solids_plain):5d} {n_x:5d} "
            f"{v_xcaf:16.6f}  [{', '.join(f'{v:.3f}' for v in bb)}] {'; '.join(notes)}"
        )
        if not ok:
            bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
