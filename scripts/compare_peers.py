#!/usr/bin/env python3
"""nurbslice against PrusaSlicer, CuraEngine and Slic3r on the same models with matched settings.

Usage (normally through scripts/compare_peers.sh, which installs the peers and builds nurbslice):
  .venv/bin/python scripts/compare_peers.py [MODEL.step ...] [--runs 3] [--threads 2]
      [--bin target/release/nurbslice] [--cura-resources DIR] [--out docs/comparison.md]

Without models: every STEP file in models/fixtures. Per model:
  - the STEP is meshed to STL (scripts/mesh_stl.py, BRepMesh, 0.005 mm linear deflection: PrusaSlicer's
    own STEP default) for the mesh-only peers (CuraEngine, Slic3r); PrusaSlicer and nurbslice read the STEP;
  - every slicer runs --runs times under /usr/bin/time -v; wall time (perf_counter around the process)
    and peak RSS are the medians; all use both cores (PrusaSlicer and CuraEngine by default, Slic3r -j N,
    nurbslice --threads N);
  - G-code bytes, lines and commands (G0/G1/G2/G3/G5, others) are counted on the file as written;
  - the outer wall is scored by `nurbslice verify --model MODEL.step --json` for everyone alike: the
    largest |distance(sample, exact section) - w/2| over the outer-wall moves (`;TYPE:External perimeter`,
    `;TYPE:WALL-OUTER`). Peers' files get a verify copy (never measured) with a `;PLACEMENT:` line, the
    model -> machine translation: bed centre (100, 100) minus the centre of the model's XY box, and -zmin
    (all three peers centre the object's box on the bed and drop it onto it; checked on box fixtures).
    Slic3r 1.3 writes no feature or layer tags: it is run a second time with --gcode-comments, and its
    copy gets `;LAYER:`/`;Z:`/`;HEIGHT:` at each "move to next layer" and `;TYPE:`/`;WIDTH:` per
    perimeter loop, the width from the loop's own E per mm; the narrower loops of a layer (the external
    perimeter width) are its outer walls. CuraEngine writes no `;WIDTH:`: verify gets --line-width 0.4.
Writes docs/comparison.md (tables), docs/comparison_deviation_vs_size.png, docs/comparison_hole.svg and
out/peers/results.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PEERS = Path(os.environ.get("PEERS_DIR", "/work/shared/peers"))
BED_CENTRE = (100.0, 100.0)
H = 0.15
NOZZLE = 0.4

# Our side, matched to ../shared/peers/prusa.ini (PrusaSlicer key names).
OUR_SET = [
    "layer_height=0.15",
    "first_layer_height=0.15",
    "perimeters=2",
    "fill_density=0.2",
    "top_solid_layers=4",
    "bottom_solid_layers=4",
    "nozzle_diameter=0.4",
    "filament_diameter=1.75",
    "temperature=210",
    "first_layer_temperature=210",
    "bed_temperature=60",
    "first_layer_bed_temperature=60",
    "bed_shape=0x0,200x0,200x200,0x200",
]

NOTES_HEADING = "## Notes (hand-written; kept when the script regenerates this file)"
SLICERS = ["nurbslice", "PrusaSlicer", "CuraEngine", "Slic3r"]


# ---------------------------------------------------------------- running and measuring


def timed(cmd: list[str], log: Path, env: dict | None = None) -> dict:
    """Run cmd under /usr/bin/time -v; wall seconds, peak RSS (MB), exit code."""
    tfile = log.with_suffix(".time")
    full = ["/usr/bin/time", "-v", "-o", str(tfile)] + cmd
    t = time.perf_counter()
    with open(log, "w") as lf:
        p = subprocess.run(full, stdout=lf, stderr=subprocess.STDOUT, env=env)
    wall = time.perf_counter() - t
    rss = None
    for line in tfile.read_text(errors="replace").splitlines():
        if "Maximum resident set size" in line:
            rss = int(line.split(":")[1]) / 1024.0
    return {"wall_s": wall, "rss_mb": rss, "rc": p.returncode}


def measure(cmd: list[str], out: Path, log: Path, runs: int, env: dict | None = None) -> dict:
    rs = []
    for _ in range(runs):
        if out.exists():
            out.unlink()
        r = timed(cmd, log, env)
        if r["rc"] != 0 or not out.exists():
            tail = [l for l in log.read_text(errors="replace").splitlines() if l.strip() and "[trace]" not in l]
            return {"error": f"exit {r['rc']}: {' / '.join(tail[-2:])[-300:]}", "cmd": cmd}
        rs.append(r)
    return {
        "wall_s": statistics.median(r["wall_s"] for r in rs),
        "rss_mb": statistics.median(r["rss_mb"] for r in rs if r["rss_mb"] is not None),
        "wall_runs_s": [r["wall_s"] for r in rs],
        "cmd": cmd,
    }


CMD_RE = re.compile(r"^\s*(?:N\d+\s+)?([GMT])(\d+)")


def gcode_stats(path: Path) -> dict:
    c = {"G0": 0, "G1": 0, "G2": 0, "G3": 0, "G5": 0, "other": 0}
    lines = 0
    with open(path, "rb") as f:
        data = f.read()
    for raw in data.split(b"\n"):
        lines += 1
        s = raw.split(b";", 1)[0].strip()
        if not s:
            continue
        m = CMD_RE.match(s.decode("ascii", "replace"))
        if m and m.group(1) == "G" and f"G{int(m.group(2))}" in c:
            c[f"G{int(m.group(2))}"] += 1
        else:
            c["other"] += 1
    c["commands"] = sum(c.values())
    return {"bytes": len(data), "lines": lines, "counts": c}


# ---------------------------------------------------------------- geometry helpers


def stl_bbox(path: Path) -> list[float]:
    data = path.read_bytes()
    n = struct.unpack_from("<I", data, 80)[0]
    lo = [math.inf] * 3
    hi = [-math.inf] * 3
    for i in range(n):
        off = 84 + 50 * i + 12
        v = struct.unpack_from("<9f", data, off)
        for k in range(3):
            for j in range(3):
                x = v[3 * k + j]
                lo[j] = min(lo[j], x)
                hi[j] = max(hi[j], x)
    return lo + hi


def exact_bbox(step: Path, py: str) -> list[float]:
    code = (
        "import sys; sys.path.insert(0, 'scripts'); import occt_common as oc\n"
        "from OCP.BRep import BRep_Builder\nfrom OCP.TopoDS import TopoDS_Compound\n"
        "m = oc.load_step(__import__('pathlib').Path(sys.argv[1]))\n"
        "c = TopoDS_Compound(); b = BRep_Builder(); b.MakeCompound(c)\n"
        "[b.Add(c, x.shape) for x in m.bodies]\nprint(*oc.bbox(c))\n"
    )
    out = subprocess.run([py, "-c", code, str(step)], capture_output=True, text=True, cwd=REPO, check=True)
    return [float(x) for x in out.stdout.split()]


def placement_from_bbox(bb: list[float]) -> list[float]:
    return [BED_CENTRE[0] - 0.5 * (bb[0] + bb[3]), BED_CENTRE[1] - 0.5 * (bb[1] + bb[4]), -bb[2]]


# ---------------------------------------------------------------- verify copies


def copy_with_placement(src: Path, dst: Path, pl: list[float]) -> None:
    head = f";PLACEMENT:X{pl[0]:.6f} Y{pl[1]:.6f} Z{pl[2]:.6f}\n".encode()
    dst.write_bytes(head + src.read_bytes())


WORD_RE = re.compile(r"([XYZEF])([-+]?\d*\.?\d+)")


def tag_slic3r(src: Path, dst: Path, pl: list[float], filament: float = 1.75) -> dict:
    """Slic3r 1.3 (--gcode-comments) -> layer, feature and width tags the verifier reads."""
    lines = src.read_text().splitlines()
    fil_area = math.pi * (filament / 2) ** 2
    # Pass 1: positions, E deltas, layers, perimeter loops.
    x = y = z = 0.0
    e = 0.0
    layer_z = []  # (line index, z)
    loops = []  # [start, end, e, len, layer]
    cur = None
    for i, l in enumerate(lines):
        code, _, com = l.partition(";")
        com = com.strip()
        w = dict(WORD_RE.findall(code))
        if code.startswith("G92") and "E" in w:
            e = float(w["E"])
            continue
        if not (code.startswith("G1") or code.startswith("G0")):
            continue
        nx, ny, nz = float(w.get("X", x)), float(w.get("Y", y)), float(w.get("Z", z))
        de = float(w["E"]) - e if "E" in w else 0.0
        if "E" in w:
            e = float(w["E"])
        if com.startswith("move to next layer"):
            layer_z.append((i, nz))
        if com == "perimeter" and de > 0:
            if cur is None:
                cur = [i, i, 0.0, 0.0, len(layer_z) - 1]
            cur[1] = i
            cur[2] += de
            cur[3] += math.hypot(nx - x, ny - y)
        elif cur is not None:
            loops.append(cur)
            cur = None
        x, y, z = nx, ny, nz
    if cur is not None:
        loops.append(cur)
    # Heights and loop widths (inverse of Slic3r's flow: area = (w - h) h + pi h^2 / 4).
    heights = {}
    prev = 0.0
    for k, (_, lz) in enumerate(layer_z):
        heights[k] = lz - prev
        prev = lz
    by_layer: dict[int, list] = {}
    for lp in loops:
        h = heights.get(lp[4], H)
        area = lp[2] * fil_area / lp[3] if lp[3] > 0 else 0.0
        lp.append(area / h + h - math.pi * h / 4 if h > 0 else 0.0)
        by_layer.setdefault(lp[4], []).append(lp)
    ambiguous = 0
    outer_at = {}
    for k, lps in by_layer.items():
        ws = [lp[5] for lp in lps if lp[3] > 1.0]  # long loops only for the split
        lo, hi = (min(ws), max(ws)) if ws else (0, 0)
        if hi > 1.1 * lo:
            cut = 0.5 * (lo + hi)
            for lp in lps:
                outer_at[lp[0]] = (lp[5] < cut, lp[5])
        else:
            ambiguous += 1
            for lp in lps:
                outer_at[lp[0]] = (False, lp[5])
    # Pass 2: write the copy.
    layer_at = {i: (k, lz) for k, (i, lz) in enumerate(layer_z)}
    out = [f";PLACEMENT:X{pl[0]:.6f} Y{pl[1]:.6f} Z{pl[2]:.6f}"]
    cur_type = None
    for i, l in enumerate(lines):
        if i in layer_at:
            k, lz = layer_at[i]
            out += [f";LAYER:{k}", f";Z:{lz:.4f}", f";HEIGHT:{heights[k]:.4f}"]
        if i in outer_at:
            is_outer, wid = outer_at[i]
            t = "WALL-OUTER" if is_outer else "WALL-INNER"
            out += [f";TYPE:{t}", f";WIDTH:{wid:.4f}"]
            cur_type = t
        else:
            code, _, com = l.partition(";")
            if com.strip() != "perimeter" and " E" in code and cur_type != "FILL":
                out.append(";TYPE:FILL")  # infill, solid infill, bridge infill, gap fill, ...
                cur_type = "FILL"
        out.append(l)
    dst.write_text("\n".join(out) + "\n")
    return {"layers": len(layer_z), "loops": len(loops), "layers_without_width_split": ambiguous}


def run_verify(verify: list[str], gcode: Path, step: Path, log: Path, extra: list[str]) -> dict:
    cmd = verify + [str(gcode), "--model", str(step), "--json"] + extra
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    log.write_text(p.stderr)
    if p.returncode not in (0, 1):
        return {"error": f"verify exit {p.returncode}: {p.stderr.strip()[-300:]}"}
    try:
        rep = json.loads(p.stdout)
    except json.JSONDecodeError as ex:
        return {"error": f"verify output not JSON: {ex}: {p.stdout[:200]}"}
    per = [lr["wall_deviation_um"] for lr in rep.get("layers", []) if lr.get("wall_deviation_um") is not None]
    scored = sorted(per)
    return {
        "wall_max_um": rep.get("wall_deviation_um"),
        "wall_median_layer_um": statistics.median(scored) if scored else None,
        "wall_p90_layer_um": scored[int(0.9 * (len(scored) - 1))] if scored else None,
        "layers_scored": len(scored),
        "layers": len(rep.get("layers", [])),
        "samples": sum(lr.get("samples", 0) for lr in rep.get("layers", [])),
        "notes": rep.get("notes", []),
        "verify_s": dt,
    }


def verify_peer(verify, make_copy, cp: Path, step: Path, log: Path, pl: list[float], extra: list[str]) -> dict:
    """Verify a peer's copy at the box placement. A slicer may drop (near-)empty first layers and lower
    the print by whole layers (CuraEngine does on tilted_cylinder), which the box cannot tell: when the
    median layer deviation exceeds 30 um, placements shifted by -2..2 layers in z are tried as well and
    the one with the smallest median kept (the shift is reported)."""
    make_copy(pl)
    best = (run_verify(verify, cp, step, log, extra), 0)
    med = best[0].get("wall_median_layer_um")
    if med is not None and med > 30:
        for k in (-2, -1, 1, 2):
            make_copy([pl[0], pl[1], pl[2] + k * H])
            v = run_verify(verify, cp, step, log, extra)
            vm = v.get("wall_median_layer_um")
            if vm is not None and vm < best[0]["wall_median_layer_um"]:
                best = (v, k)
        make_copy([pl[0], pl[1], pl[2] + best[1] * H])
    return {"verify": best[0], "placement": [pl[0], pl[1], pl[2] + best[1] * H], "z_shift_layers": best[1]}


# ---------------------------------------------------------------- report


def short(msg: str) -> str:
    """An error message without file paths, for a table cell."""
    msg = re.sub(r"\S+\.(?:step|stp|STEP|STP|stl|gcode): ", "", msg).replace("nurbslice: error: ", "")
    return msg.replace("|", "/")


def f(x, d=2):
    if x is None:
        return "-"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{d}f}"


def ratio(a, b):
    return a / b if (a is not None and b) else None


def gmean(v):
    v = [x for x in v if x is not None and x > 0]
    return statistics.geometric_mean(v) if v else None


def plot(results: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5))
    marks = {"nurbslice": "o", "PrusaSlicer": "s", "CuraEngine": "^", "Slic3r": "D"}
    for s in SLICERS:
        xs, ys = [], []
        for r in results:
            d = r["slicers"].get(s, {})
            if "error" in d or d.get("verify", {}).get("wall_max_um") is None:
                continue
            xs.append(d["gcode"]["bytes"] / 1e6)
            ys.append(max(d["verify"]["wall_max_um"], 1e-3))
        if xs:
            ax.scatter(xs, ys, marker=marks[s], label=s, s=36, alpha=0.8)
    ax.axhline(1.0, color="grey", ls="--", lw=0.8)
    ax.text(0.01, 1.12, "1 um target", color="grey", fontsize=8, transform=ax.get_yaxis_transform())
    ax.text(0.01, 1.2e-3, "below 0.001 um: drawn at 0.001 um", color="grey", fontsize=7, transform=ax.get_yaxis_transform())
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("G-code size, MB")
    ax.set_ylabel("largest outer-wall deviation from the exact section, um")
    ax.set_title("Outer-wall deviation vs G-code size (one point per fixture)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


ARC_WORD = re.compile(r"([XYZEFIJ])([-+]?\d*\.?\d+)")


def layer_outer_paths(gcode: Path, z_target: float, pl: list[float] | None) -> tuple[list, list]:
    """Outer-wall moves of the layer whose print z is z_target: (kind, from, to, extra) in machine XY."""
    x = y = z = 0.0
    feature = None
    moves = []
    rel = False
    for l in open(gcode, errors="replace"):
        if l.startswith(";TYPE:"):
            feature = l[6:].strip()
            continue
        code = l.partition(";")[0].strip()
        if not code:
            continue
        if code.startswith("G91"):
            rel = True
        if code.startswith("G90"):
            rel = False
        m = re.match(r"G([0-3]|5)\b", code)
        if not m or rel:
            continue
        w = dict(ARC_WORD.findall(code))
        g = int(m.group(1))
        nx, ny, nz = float(w.get("X", x)), float(w.get("Y", y)), float(w.get("Z", z))
        if (
            abs(z - z_target) < 1e-4
            and feature in ("External perimeter", "WALL-OUTER")
            and "E" in w
            and float(w["E"]) > 0
        ):
            moves.append((g, (x, y), (nx, ny), (float(w.get("I", 0)), float(w.get("J", 0)))))
        x, y, z = nx, ny, nz
    return moves


def move_points(g, a, b, ij, n=24):
    """Points along a move (a line, or a G2/G3 arc with centre a + ij), ends included."""
    if g not in (2, 3):
        return [(a[0] + (b[0] - a[0]) * t / n, a[1] + (b[1] - a[1]) * t / n) for t in range(n + 1)]
    c = (a[0] + ij[0], a[1] + ij[1])
    r = math.hypot(ij[0], ij[1])
    a0 = math.atan2(a[1] - c[1], a[0] - c[0])
    a1 = math.atan2(b[1] - c[1], b[0] - c[0])
    sweep = (a1 - a0) % (2 * math.pi) if g == 3 else -((a0 - a1) % (2 * math.pi))
    if abs(sweep) < 1e-9:
        sweep = 2 * math.pi if g == 3 else -2 * math.pi
    m = max(n, int(abs(sweep) / (2 * math.pi) * 720))
    return [(c[0] + r * math.cos(a0 + sweep * t / m), c[1] + r * math.sin(a0 + sweep * t / m)) for t in range(m + 1)]


def hole_svg(panels: list[tuple[str, list]], radius_exact, w, half, svg: Path, title: str, k: float = 100.0) -> None:
    """Per slicer, two squares: the outer wall around a hole at true scale, and its radial error
    (distance from the hole centre minus the exact centreline radius) magnified k times."""
    size = 380
    sc = size / (2 * half)
    R0 = radius_exact + w / 2
    width = max(size * 2 + 60, 700)

    def P(p):
        return (size / 2 + p[0] * sc, size / 2 - p[1] * sc)

    def E(p):  # radial error magnified
        rho = math.hypot(p[0], p[1])
        if rho == 0:
            return P(p)
        rr = R0 + k * (rho - R0)
        return P((p[0] / rho * rr, p[1] / rho * rr))

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{len(panels) * (size + 60) + 80}" '
        f'font-family="sans-serif" font-size="13">',
        '<rect width="100%" height="100%" fill="white"/>',
        f'<text x="20" y="22">{title}</text>',
    ]
    for row, (name, moves) in enumerate(panels):
        oy = 40 + row * (size + 60)
        n_lin = sum(1 for m in moves if m[0] not in (2, 3))
        n_arc = len(moves) - n_lin
        errs = [math.hypot(*q) - R0 for m in moves for q in move_points(*m)]
        emax = max((abs(e) for e in errs), default=0.0) * 1000
        for col, (label, T) in enumerate((("true scale", P), (f"radial error x{k:g}", E))):
            ox = 20 + col * (size + 20)
            parts.append(f'<g transform="translate({ox},{oy})">')
            parts.append(f'<rect width="{size}" height="{size}" fill="white" stroke="#ccc"/>')
            if col == 0:
                parts.append(f'<circle cx="{size / 2}" cy="{size / 2}" r="{radius_exact * sc}" fill="#eef" stroke="#99c"/>')
            else:
                for dr, dash in ((0.01, "2 3"), (-0.01, "2 3")):
                    parts.append(
                        f'<circle cx="{size / 2}" cy="{size / 2}" r="{(R0 + k * dr) * sc}" fill="none" '
                        f'stroke="#aaa" stroke-width="0.8" stroke-dasharray="{dash}"/>'
                    )
            parts.append(
                f'<circle cx="{size / 2}" cy="{size / 2}" r="{R0 * sc}" fill="none" stroke="#3a3" '
                f'stroke-width="0.9" stroke-dasharray="5 3"/>'
            )
            d = []
            ends = []
            for m in moves:
                pts = [T(q) for q in move_points(*m)]
                d.append("M" + " L".join(f"{x:.2f},{y:.2f}" for x, y in pts))
                ends += [pts[0], pts[-1]]
            parts.append(f'<path d="{" ".join(d)}" fill="none" stroke="#c33" stroke-width="1.4"/>')
            for x, y in set((round(x, 1), round(y, 1)) for x, y in ends):
                parts.append(f'<circle cx="{x}" cy="{y}" r="1.8" fill="#222"/>')
            parts.append(f'<text x="6" y="18" fill="#555">{label}</text>')
            parts.append("</g>")
        parts.append(
            f'<text x="20" y="{oy + size + 20}">{name}: {n_lin} G1 + {n_arc} G2/G3 outer-wall moves around the '
            f"hole; radial error up to {emax:.1f} um</text>"
        )
    parts.extend((
        f'<text x="20" y="{len(panels) * (size + 60) + 60}" font-size="11" fill="#555">blue: exact hole; green '
        f"dashed: exact wall centreline (hole radius + w/2 = {R0:.3f} mm); grey dotted: +-10 um;</text>",
        f'<text x="20" y="{len(panels) * (size + 60) + 74}" font-size="11" fill="#555">red: the outer wall as '
        "written (moves with both ends within 0.1 mm of the centreline); dots: move end points</text>",
    ))
    parts.append("</svg>")
    svg.write_text("\n".join(parts) + "\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--bin", type=Path, default=REPO / "target" / "release" / "nurbslice")
    ap.add_argument("--cura-resources", type=Path, default=REPO / "out" / "peers" / "cura-deb" / "usr/share/cura/resources")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "comparison.md")
    ap.add_argument(
        "--verify-cmd",
        default=None,
        help="the verify command (default: BIN verify; examples/peer_verify has the same interface)",
    )
    ap.add_argument("--report-only", action="store_true", help="rewrite the docs from out/peers/results.json")
    ap.add_argument("--skip", default="", help="comma-separated slicers to leave out")
    args = ap.parse_args()
    py = sys.executable
    verify = args.verify_cmd.split() if args.verify_cmd else [str(args.bin), "verify"]
    models = [m.resolve() for m in args.models] or sorted((REPO / "models" / "fixtures").glob("*.step"))
    work = REPO / "out" / "peers"
    for d in ("stl", "gcode", "logs", "verify"):
        (work / d).mkdir(parents=True, exist_ok=True)
    if args.report_only:
        write_report(json.loads((work / "results.json").read_text()), args, work)
        return 0
    skip = set(s for s in args.skip.split(",") if s)
    R = args.cura_resources
    cura_env = dict(os.environ, CURA_ENGINE_SEARCH_PATH=f"{PEERS}:{R}/definitions:{R}/extruders")
    results = []
    for step in models:
        name = step.stem
        print(f"== {name}", file=sys.stderr, flush=True)
        res = {"model": str(step.relative_to(REPO)) if step.is_relative_to(REPO) else str(step), "slicers": {},
               "run_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "loadavg": os.getloadavg()}
        stl = work / "stl" / f"{name}.stl"
        t = time.perf_counter()
        mp = subprocess.run([py, "scripts/mesh_stl.py", str(step), str(stl)], capture_output=True, text=True, cwd=REPO)
        res["mesh_s"] = time.perf_counter() - t
        if mp.returncode != 0:
            res["mesh_error"] = mp.stderr.strip()[-300:]
        bb_exact = exact_bbox(step, py)
        res["bbox_exact"] = bb_exact
        pl_exact = placement_from_bbox(bb_exact)
        pl_stl = None
        if stl.exists() and "mesh_error" not in res:
            bb_stl = stl_bbox(stl)
            res["bbox_stl"] = bb_stl
            pl_stl = placement_from_bbox(bb_stl)
            res["placement_uncertainty_um"] = 1000 * max(abs(a - b) for a, b in zip(pl_exact, pl_stl))
        g = work / "gcode"
        lg = work / "logs"
        vf = work / "verify"
        jobs = {
            "nurbslice": (
                [str(args.bin), "slice", str(step), "-o", str(g / f"{name}.nurbslice.gcode"), "--quiet",
                 "--threads", str(args.threads)] + sum((["--set", s] for s in OUR_SET), []),
                g / f"{name}.nurbslice.gcode", None),
            "PrusaSlicer": (
                ["prusa-slicer", "--load", str(PEERS / "prusa.ini"), "--export-gcode", "-o",
                 str(g / f"{name}.prusa.gcode"), str(step)],
                g / f"{name}.prusa.gcode", None),
            "CuraEngine": (
                ["CuraEngine", "slice", "-j", str(PEERS / "peers_marlin.def.json"), "-l", str(stl),
                 "-s", "center_object=true", "-o", str(g / f"{name}.cura.gcode")],
                g / f"{name}.cura.gcode", cura_env),
            "Slic3r": (
                ["slic3r", "--no-gui", "--load", str(PEERS / "slic3r.ini"), "-j", str(args.threads), "-o",
                 str(g / f"{name}.slic3r.gcode"), str(stl)],
                g / f"{name}.slic3r.gcode", None),
        }
        for s, (cmd, out, env) in jobs.items():
            if s in skip:
                continue
            if s in ("CuraEngine", "Slic3r") and pl_stl is None:
                res["slicers"][s] = {"error": "no STL"}
                continue
            m = measure(cmd, out, lg / f"{name}.{s}.log", args.runs, env)
            if "error" in m:
                res["slicers"][s] = m
                print(f"   {s}: {m['error'][:200]}", file=sys.stderr, flush=True)
                continue
            m["gcode"] = gcode_stats(out)
            vlog = lg / f"{name}.{s}.verify.log"
            if s == "nurbslice":
                m["verify"] = run_verify(verify, out, step, vlog, [])
            elif s == "PrusaSlicer":
                cp = vf / out.name
                m.update(verify_peer(verify, lambda pl: copy_with_placement(out, cp, pl), cp, step, vlog, pl_exact, []))
            elif s == "CuraEngine":
                cp = vf / out.name
                m.update(verify_peer(verify, lambda pl: copy_with_placement(out, cp, pl), cp, step, vlog, pl_stl,
                                     ["--line-width", "0.4"]))
            elif s == "Slic3r":
                commented = vf / f"{name}.slic3r.commented.gcode"
                c2 = cmd[:-3] + ["--gcode-comments", "-o", str(commented), str(stl)]
                p = subprocess.run(c2, capture_output=True, text=True)
                if p.returncode != 0:
                    m["verify"] = {"error": f"slic3r --gcode-comments exit {p.returncode}"}
                else:
                    cp = vf / out.name
                    tags = {}
                    m.update(verify_peer(verify, lambda pl: tags.update(tag_slic3r(commented, cp, pl)), cp, step,
                                         vlog, pl_stl, []))
                    m["tagging"] = tags
            res["slicers"][s] = m
            v = m.get("verify", {})
            print(
                f"   {s:12s} {m['wall_s']:7.3f} s {m['rss_mb']:7.1f} MB {m['gcode']['bytes']:10d} B "
                f"{m['gcode']['counts']['commands']:8d} cmds  wall dev {v.get('wall_max_um')} um {v.get('error', '')}",
                file=sys.stderr,
                flush=True,
            )
        results.append(res)
        (work / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    write_report(results, args, work)
    return 0


def write_report(results: list[dict], args, work: Path) -> None:
    docs = args.out.parent
    docs.mkdir(parents=True, exist_ok=True)
    vers = {}
    for cmd, key in ((["prusa-slicer", "--help"], "PrusaSlicer"), (["slic3r", "--version"], "Slic3r")):
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
            vers[key] = (p.stdout or p.stderr).strip().splitlines()[0][:60]
        except Exception:  # noqa: BLE001
            vers[key] = "?"
    try:
        dpkg = subprocess.run(["dpkg-query", "-W", "prusa-slicer", "cura-engine", "slic3r"], capture_output=True, text=True)
        vers["packages"] = ", ".join(" ".join(l.split()) for l in dpkg.stdout.splitlines())
    except Exception:  # noqa: BLE001
        pass
    loads = ", ".join("%.1f" % x["loadavg"][0] for x in results if "loadavg" in x)
    L = [
        "# nurbslice vs PrusaSlicer, CuraEngine, Slic3r",
        "",
        f"Generated by `scripts/compare_peers.sh`, run started {results[0].get('run_utc', '?') if results else '?'}; "
        f"{os.cpu_count()} CPUs (shared with other jobs, load average at the models' starts "
        f"{loads or '?'}: times are noisy), median of {args.runs} runs, "
        f"{args.threads} threads where the slicer takes a number. Packages: {vers.get('packages', '?')}.",
        "Settings: ../shared/peers profiles (Marlin, 0.4 nozzle, 1.75 filament, 0.15 mm layers incl. first, "
        "2 walls, 20 % infill, 4 top/bottom, no skirt/brim/support); nurbslice with the same keys via --set "
        f"({' '.join(OUR_SET)}).",
        "Inputs: nurbslice and PrusaSlicer read the STEP; CuraEngine and Slic3r read an STL meshed from it "
        "(BRepMesh, 0.005 mm linear deflection; meshing time not included in their times).",
        "Deviation: `nurbslice verify --model` on every slicer's G-code alike: the largest "
        "|distance(outer-wall sample, exact section) - w/2| in um (the exact section is nurbslice's own, which kernel-tests checks against OCCT's), over all layers (max), and the "
        "median over layers of each layer's largest. Peers' placement (model -> machine) from the model's "
        "box centred on the bed (100, 100); 'pl. unc.' is how far the exact and the meshed box centres differ "
        "(a bound on the placement error the peers' numbers may carry).",
        "",
        "## Per model",
        "",
        "| model | slicer | wall s | peak RSS MB | G-code KB | G1 | G2+G3 | G5 | commands | wall dev max um | median layer um |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        name = Path(r["model"]).stem
        for s in SLICERS:
            d = r["slicers"].get(s)
            if d is None:
                continue
            if "error" in d:
                L.append(f"| {name} | {s} | FAILED: {short(d['error'])[:140]} | | | | | | | | |")
                continue
            c = d["gcode"]["counts"]
            v = d.get("verify", {})
            vm = v.get("wall_max_um") if "error" not in v else None
            L.append(
                f"| {name} | {s} | {f(d['wall_s'])} | {f(d['rss_mb'], 0)} | {f(d['gcode']['bytes'] / 1024, 0)} | "
                f"{c['G1']} | {c['G2'] + c['G3']} | {c['G5']} | {c['commands']} | "
                f"{f(vm, 2) if 'error' not in v else 'verify failed'} | {f(v.get('wall_median_layer_um'), 2)} |"
            )
    L += [
        "",
        "## nurbslice / PrusaSlicer (same STEP, both on 2 cores)",
        "",
        "Targets: time <= 0.5, peak RSS <= 1.0, bytes <= 0.5, commands <= 0.5; outer-wall deviation <= 1 um "
        "(absolute, ours).",
        "",
        "| model | time | RSS | bytes | commands | ours dev um | PrusaSlicer dev um | pl. unc. um | targets met |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    agg = {"time": [], "rss": [], "bytes": [], "cmds": []}
    devs = []
    met_counts = {"time": 0, "rss": 0, "bytes": 0, "cmds": 0, "dev": 0}
    n_pairs = 0
    misses = []
    for r in results:
        name = Path(r["model"]).stem
        a = r["slicers"].get("nurbslice", {})
        b = r["slicers"].get("PrusaSlicer", {})
        if "error" in a or "error" in b or not a or not b:
            why = a.get("error") or b.get("error") or "not run"
            L.append(f"| {name} | no pair: {short(why)[:140]} | | | | | | | |")
            continue
        n_pairs += 1
        rt = ratio(a["wall_s"], b["wall_s"])
        rr = ratio(a["rss_mb"], b["rss_mb"])
        rb = ratio(a["gcode"]["bytes"], b["gcode"]["bytes"])
        rc = ratio(a["gcode"]["counts"]["commands"], b["gcode"]["counts"]["commands"])
        da = a.get("verify", {}).get("wall_max_um")
        db = b.get("verify", {}).get("wall_max_um")
        agg["time"].append(rt)
        agg["rss"].append(rr)
        agg["bytes"].append(rb)
        agg["cmds"].append(rc)
        devs.append(da)
        met = []
        for k, v, lim in (("time", rt, 0.5), ("rss", rr, 1.0), ("bytes", rb, 0.5), ("cmds", rc, 0.5), ("dev", da, 1.0)):
            if v is not None and v <= lim:
                met_counts[k] += 1
                met.append(k)
            else:
                misses.append(f"{name}: {k} {f(v, 3)} (target <= {lim:g})")
        L.append(
            f"| {name} | {f(rt)} | {f(rr)} | {f(rb)} | {f(rc)} | {f(da, 3)} | {f(db, 1)} | "
            f"{f(r.get('placement_uncertainty_um'), 2)} | {len(met)}/5 |"
        )
    L += [
        "",
        f"Geometric means over {n_pairs} models: time {f(gmean(agg['time']))}, RSS {f(gmean(agg['rss']))}, "
        f"bytes {f(gmean(agg['bytes']))}, commands {f(gmean(agg['cmds']))}; our largest outer-wall deviation "
        f"{f(max((d for d in devs if d is not None), default=None), 3)} um.",
        f"Models meeting each target: time {met_counts['time']}/{n_pairs}, RSS {met_counts['rss']}/{n_pairs}, "
        f"bytes {met_counts['bytes']}/{n_pairs}, commands {met_counts['cmds']}/{n_pairs}, deviation "
        f"{met_counts['dev']}/{n_pairs}.",
        "",
        "Misses: " + ("; ".join(misses) if misses else "none") + ".",
        "",
        "## Deviation vs G-code size",
        "",
        "![deviation vs size](comparison_deviation_vs_size.png)",
        "",
        "## One hole, one layer",
        "",
        "![hole](comparison_hole.svg)",
        "",
    ]
    plot(results, docs / "comparison_deviation_vs_size.png")
    hole_note = make_hole_svg(results, work, docs / "comparison_hole.svg")
    L.append(hole_note)
    L.append("")
    # A hand-written section at the end survives regeneration.
    keep = ""
    if args.out.exists():
        prev = args.out.read_text()
        i = prev.find(NOTES_HEADING)
        if i >= 0:
            keep = prev[i:]
    L.append(keep or f"{NOTES_HEADING}\n\n(none yet)\n")
    args.out.write_text("\n".join(L) + "\n")
    print("\n".join(L))


def make_hole_svg(results, work: Path, svg: Path) -> str:
    """box_holes: the 8 mm vertical hole at (-12, -8), layer at print z 3.0 (a 0.15 multiple)."""
    r = next((x for x in results if Path(x["model"]).stem == "box_holes"), None)
    if r is None:
        return "(box_holes not in this run: no hole preview)"
    panels = []
    z_print = 3.0
    centre_model = (-12.0, -8.0)
    w = 0.45
    for s, tag in (("PrusaSlicer", "prusa"), ("nurbslice", "nurbslice")):
        d = r["slicers"].get(s, {})
        gc = work / "gcode" / f"box_holes.{tag}.gcode"
        if "error" in d or not gc.exists():
            continue
        pl = d.get("placement")
        if pl is None:  # ours: from its ;PLACEMENT:
            for l in open(gc):
                if l.startswith(";PLACEMENT:"):
                    vals = dict(re.findall(r"([XYZ])([-\d.]+)", l))
                    pl = [float(vals["X"]), float(vals["Y"]), float(vals["Z"])]
                    break
        if pl is None:
            continue
        c = (centre_model[0] + pl[0], centre_model[1] + pl[1])
        moves = layer_outer_paths(gc, z_print + pl[2] if abs(pl[2]) > 1e-9 else z_print, pl)
        # The loop around the hole: both ends within 0.1 mm of the exact centreline circle.
        moves = [
            m for m in moves
            if all(abs(math.hypot(q[0] - c[0], q[1] - c[1]) - 4.225) < 0.1 for q in (m[1], m[2]))
        ]
        panels.append((s, moves, c))
    if not panels:
        return "(no G-code for the hole preview)"
    # Both panels centred on their own hole centre (each slicer's placement).
    hole_svg(
        [(n, [(g, (a[0] - c[0], a[1] - c[1]), (b[0] - c[0], b[1] - c[1]), ij) for g, a, b, ij in mv]) for n, mv, c in panels],
        4.0,
        w,
        5.5,
        svg,
        f"box_holes, 8 mm hole, layer at print z {z_print} mm: outer wall around the hole",
    )
    return (
        "Left: PrusaSlicer (the STEP meshed, then chords at gcode_resolution 0.0125 mm); right: nurbslice "
        "(exact arcs). Each panel is centred on the hole as that slicer placed it."
    )


if __name__ == "__main__":
    sys.exit(main())
