//! End to end through the binary: every fixture and real model in models/ slices with the
//! default profile, the G-code passes `nurbslice verify`, and the layer count, the first layer's
//! Z and the placement are right against the OCCT reference extents in kernel-tests/reference.
//! Also: errors and exit codes, `-o -`, atomic output, profiles, batch.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_nurbslice"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("nurbslice-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn models() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in ["models/fixtures", "models/real"] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            let ext = p
                .extension()
                .map(|e| e.to_string_lossy().to_lowercase())
                .unwrap_or_default();
            if ext == "step" || ext == "stp" {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// (zmin, zmax, bbox) of the placed solids from the OCCT reference.
fn reference_extent(model: &Path) -> (f64, f64, [f64; 6]) {
    let stem = model.file_stem().unwrap().to_string_lossy().into_owned();
    let text = std::fs::read_to_string(
        root()
            .join("kernel-tests/reference")
            .join(format!("{stem}.json")),
    )
    .unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let b: Vec<f64> = v["bbox"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    (
        v["zmin"].as_f64().unwrap(),
        v["zmax"].as_f64().unwrap(),
        [b[0], b[1], b[2], b[3], b[4], b[5]],
    )
}

fn header(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|l| {
        l.strip_prefix(&format!(";{key}:"))
            .map(|s| s.trim().to_string())
    })
}

/// `nurbslice slice MODEL -o OUT --quiet --json` with the default profile; parts larger than its
/// 200 mm bed get a bed that fits them. Returns the command and the bed's side.
fn slice_on_a_fitting_bed(
    m: &Path,
    out: &Path,
    zmin: f64,
    zmax: f64,
    bbox: &[f64],
) -> (Command, f64) {
    let side = 200f64.max((bbox[3] - bbox[0]).max(bbox[4] - bbox[1]).ceil() + 20.0);
    let tall = 200f64.max((zmax - zmin).ceil() + 10.0);
    let mut cmd = bin();
    cmd.arg("slice")
        .arg(m)
        .arg("-o")
        .arg(out)
        .args(["--quiet", "--json"]);
    if side > 200.0 || tall > 200.0 {
        cmd.arg("--set")
            .arg(format!("bed_shape=0x0,{side}x0,{side}x{side},0x{side}"))
            .arg("--set")
            .arg(format!("max_print_height={tall}"));
    }
    (cmd, side)
}

#[test]
fn every_model_slices_and_verifies() {
    let mut failures = Vec::new();
    let mut rows = Vec::new();
    for m in models() {
        let name = m.file_stem().unwrap().to_string_lossy().into_owned();
        let out = tmp(&format!("{name}.gcode"));
        let t0 = std::time::Instant::now();
        let (zmin, zmax, bbox) = reference_extent(&m);
        let (mut cmd, side) = slice_on_a_fitting_bed(&m, &out, zmin, zmax, &bbox);
        let r = cmd.output().unwrap();
        if !r.status.success() {
            failures.push(format!(
                "{name}: slice failed: {}",
                String::from_utf8_lossy(&r.stderr).trim()
            ));
            continue;
        }
        let summary: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        // Layer count: planes at 0.075 + 0.15 k below the part's height (default profile).
        let height = zmax - zmin;
        let expected = (0..)
            .take_while(|k| 0.075 + 0.15 * *k as f64 + 1e-9 < height)
            .count();
        let layers: usize = header(&text, "LAYER_COUNT").unwrap().parse().unwrap();
        if layers != expected || summary["layers"].as_u64() != Some(expected as u64) {
            failures.push(format!(
                "{name}: {layers} layers, expected {expected} for height {height:.6}"
            ));
        }
        if text.matches("\n;LAYER:").count() != expected {
            failures.push(format!(
                "{name}: {} ;LAYER: comments, expected {expected}",
                text.matches("\n;LAYER:").count()
            ));
        }
        // First layer at Z = first_layer_height: its ;Z: comment, and its moves when it has any
        // (a part standing on a point, like the tilted cylinder, may have nothing to print there).
        let before0 = text.split("\n;LAYER:0\n").next().unwrap_or("");
        let zc: f64 = before0
            .lines()
            .rev()
            .find_map(|l| l.strip_prefix(";Z:"))
            .and_then(|z| z.trim().parse().ok())
            .unwrap_or(f64::NAN);
        if (zc - 0.15).abs() > 1e-9 {
            failures.push(format!("{name}: first layer ;Z:{zc}, expected 0.15"));
        }
        let layer0 = text
            .split("\n;LAYER:0\n")
            .nth(1)
            .and_then(|t| t.split("\n;LAYER:1\n").next())
            .unwrap_or("");
        if layer0.lines().any(|l| {
            l.starts_with("G1 X")
                || l.starts_with("G2 ")
                || l.starts_with("G3 ")
                || l.starts_with("G5 ")
        }) {
            let first_z: f64 = layer0
                .lines()
                .find_map(|l| {
                    l.strip_prefix("G1 Z")
                        .map(|z| z.split_whitespace().next().unwrap().parse::<f64>().unwrap())
                })
                .unwrap_or(f64::NAN);
            if (first_z - 0.15).abs() > 1e-9 {
                failures.push(format!(
                    "{name}: first layer printed at Z {first_z}, expected 0.15"
                ));
            }
        }
        // Placement: lowest point at z = 0; footprint centred on the 200 x 200 bed.
        let p: Vec<f64> = header(&text, "PLACEMENT")
            .unwrap()
            .split_whitespace()
            .map(|w| w[1..].parse().unwrap())
            .collect();
        if (p[2] + zmin).abs() > 1e-4 {
            failures.push(format!(
                "{name}: placement Z{} but the model's lowest z is {zmin}",
                p[2]
            ));
        }
        let (cx, cy) = (
            0.5 * (bbox[0] + bbox[3]) + p[0],
            0.5 * (bbox[1] + bbox[4]) + p[1],
        );
        if (cx - side / 2.0).abs() > 0.1 || (cy - side / 2.0).abs() > 0.1 {
            failures.push(format!("{name}: model bbox centre placed at ({cx:.4}, {cy:.4}), expected the bed centre ({0}, {0})", side / 2.0));
        }
        let v = bin()
            .arg("verify")
            .arg(&out)
            .arg("--model")
            .arg(&m)
            .arg("--json")
            .output()
            .unwrap();
        if !v.status.success() {
            let rep = String::from_utf8_lossy(&v.stdout);
            let first: String = rep
                .lines()
                .filter(|l| l.contains("\"what\""))
                .take(3)
                .collect::<Vec<_>>()
                .join(" | ");
            failures.push(format!(
                "{name}: verify failed (exit {:?}): {first} {}",
                v.status.code(),
                String::from_utf8_lossy(&v.stderr).trim()
            ));
            continue;
        }
        let rep: serde_json::Value = serde_json::from_slice(&v.stdout).unwrap();
        let dev = rep["wall_deviation_um"].as_f64().unwrap_or(f64::NAN);
        if dev.is_nan() || dev > 1.0 {
            failures.push(format!("{name}: outer wall deviation {dev} um"));
        }
        let c = &summary["commands"];
        rows.push(format!("{name:<48} {layers:>5} layers  wall dev {dev:>7.3} um  flow {:.4}..{:.4}  {:>9} bytes  G1/G2/G3/G5 {}/{}/{}/{}  {:.2} s", rep["flow_min"].as_f64().unwrap_or(f64::NAN), rep["flow_max"].as_f64().unwrap_or(f64::NAN), summary["bytes"], c["g1"], c["g2"], c["g3"], c["g5"], t0.elapsed().as_secs_f64()));
    }
    for r in &rows {
        eprintln!("{r}");
    }
    let _ = std::fs::write(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("models_marlin.txt"),
        rows.join("\n") + "\n",
    );
    // Known failures, with their causes (kernel-tests and the issue notes have the details).
    // Not passes: printed as KNOWN FAIL every run, and a listed model that passes fails the test
    // so the list stays exact.
    // (None at present: every model slices and verifies.)
    const KNOWN: &[(&str, &str)] = &[];
    let mut unexpected = Vec::new();
    let mut known = String::new();
    for f in &failures {
        match KNOWN.iter().find(|k| f.starts_with(&format!("{}:", k.0))) {
            Some(k) => known.push_str(&format!("KNOWN FAIL {f}  [known: {}]\n", k.1)),
            None => unexpected.push(f.clone()),
        }
    }
    // Shown by scripts/test.sh at the end of every run (cargo hides a passing test's output).
    eprint!("{known}");
    let _ = std::fs::write(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("known_failures_cli_e2e.txt"),
        &known,
    );
    for k in KNOWN {
        if !failures.iter().any(|f| f.starts_with(&format!("{}:", k.0))) {
            unexpected.push(format!(
                "{} no longer fails: remove it from the known failures",
                k.0
            ));
        }
    }
    assert!(
        unexpected.is_empty(),
        "{} model(s) failed:\n{}",
        unexpected.len(),
        unexpected.join("\n")
    );
}

#[test]
fn bad_input_is_a_clear_error_and_no_file() {
    let out = tmp("bad.gcode");
    let bad = tmp("bad.step");
    std::fs::write(&bad, "ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=CARTESIAN_POINT('',(0.,0.,0.));\n#2=ADVANCED_FACE('',(#99),#1,.T.);\nENDSEC;\nEND-ISO-10303-21;\n").unwrap();
    let r = bin()
        .arg("slice")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(err.contains("bad.step"), "{err}");
    assert!(!out.exists());
    // A missing file, an unknown setting, a part that is not there.
    let r = bin()
        .args(["slice", "/nonexistent/x.step", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("/nonexistent/x.step"));
    let cyl = root().join("models/fixtures/cylinder.step");
    // `slice` of the cylinder with `args`: exit 1, no output file; its stderr.
    let refused = |args: &[&str]| {
        let r = bin()
            .arg("slice")
            .arg(&cyl)
            .arg("-o")
            .arg(&out)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr).to_string();
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert!(!out.exists(), "{err}");
        err
    };
    let err = refused(&["--set", "layer_heigth=0.2"]);
    assert!(err.contains("did you mean `layer_height`"), "{err}");
    let err = refused(&["--part", "nothing"]);
    assert!(err.contains("no part named `nothing`"), "{err}");
    // Too large for the bed: says by how much.
    let err = refused(&["--set", "bed_shape=0x0,10x0,10x10,0x10"]);
    assert!(
        err.contains("does not fit the bed") && err.contains("mm in x"),
        "{err}"
    );
    // Too tall: said before slicing, with by how much.
    let err = refused(&["--set", "max_print_height=1"]);
    assert!(
        err.contains("does not fit the bed") && err.contains("mm in z (part"),
        "{err}"
    );
    // Usage error.
    assert_eq!(
        bin().args(["slice"]).output().unwrap().status.code(),
        Some(2)
    );
}

#[test]
fn stdout_output_and_json_sections() {
    let cyl = root().join("models/fixtures/cylinder.step");
    let r = bin()
        .arg("slice")
        .arg(&cyl)
        .args(["-o", "-", "--quiet"])
        .output()
        .unwrap();
    assert!(r.status.success());
    let g = String::from_utf8_lossy(&r.stdout);
    assert!(
        g.starts_with(";FLAVOR:Marlin"),
        "{}",
        &g[..g.len().min(200)]
    );
    assert!(g.contains("G2 ") || g.contains("G3 "));
    let r = bin()
        .arg("sections")
        .arg(&cyl)
        .args(["--z", "5", "--json"])
        .output()
        .unwrap();
    assert!(r.status.success());
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["unit"], "mm");
    let c = &v["sections"][0]["contours"];
    assert!(!c.as_array().unwrap().is_empty());
    for contour in c.as_array().unwrap() {
        let segs = contour["segments"].as_array().unwrap();
        // closed, end to end
        let end = |s: &serde_json::Value| {
            if s["kind"] == "cubic" {
                s["points"][3].clone()
            } else {
                s["to"].clone()
            }
        };
        let start = |s: &serde_json::Value| {
            if s["kind"] == "cubic" {
                s["points"][0].clone()
            } else {
                s["from"].clone()
            }
        };
        for i in 0..segs.len() {
            let a = end(&segs[i]);
            let b = start(&segs[(i + 1) % segs.len()]);
            let d = ((a[0].as_f64().unwrap() - b[0].as_f64().unwrap()).powi(2)
                + (a[1].as_f64().unwrap() - b[1].as_f64().unwrap()).powi(2))
            .sqrt();
            assert!(d < 1e-9, "gap {d}");
        }
        assert!(
            segs.iter().all(|s| s["kind"] == "arc"),
            "a cylinder section is arcs"
        );
    }
}

#[test]
fn batch_slices_every_distinct_part_once() {
    let dir = tmp("batch");
    let _ = std::fs::remove_dir_all(&dir);
    let asm = root().join("models/fixtures/assembly_nested.step");
    let r = bin()
        .arg("batch")
        .arg(&asm)
        .arg("--out-dir")
        .arg(&dir)
        .args(["--quiet", "--json"])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["parts"], 3);
    assert_eq!(v["failed"], 0);
    let entries = v["entries"].as_array().unwrap();
    let pin = entries.iter().find(|e| e["part"] == "pin").unwrap();
    assert_eq!(pin["instances"], 2);
    for e in entries {
        let f = e["summary"]["output"].as_str().unwrap();
        assert!(Path::new(f).exists());
    }
    // A failing file does not stop the others; the exit code says so.
    let bad = tmp("batch_bad.step");
    std::fs::write(&bad, "not a step file").unwrap();
    let r = bin()
        .arg("batch")
        .arg(&bad)
        .arg(&asm)
        .arg("--out-dir")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(1));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["failed"], 1);
    assert_eq!(v["parts"], 4);
}

#[test]
fn shipped_profiles_load_and_pick_their_dialects() {
    for (p, dialect) in [
        ("profiles/marlin_g5.toml", "marlin"),
        ("profiles/marlin_stock_arcs.toml", "arcs"),
        ("profiles/klipper.toml", "arcs"),
    ] {
        let r = bin()
            .args(["profile", "show", "--profile"])
            .arg(root().join(p))
            .output()
            .unwrap();
        assert!(
            r.status.success(),
            "{p}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let t = String::from_utf8_lossy(&r.stdout);
        assert!(t.contains(&format!("dialect = \"{dialect}\"")), "{p}: {t}");
    }
    // The arcs profile writes no G5 on a free-form part.
    let m = root().join("models/fixtures/extruded_spline.step");
    let out = tmp("spline_arcs.gcode");
    let r = bin()
        .arg("slice")
        .arg(&m)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .arg("--profile")
        .arg(root().join("profiles/marlin_stock_arcs.toml"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let g = std::fs::read_to_string(&out).unwrap();
    assert!(!g.lines().any(|l| l.starts_with("G5 ")));
    assert!(
        g.lines()
            .any(|l| l.starts_with("G2 ") || l.starts_with("G3 "))
    );
}

/// The other two dialects on every model: `arcs` (G2/G3, no G5) and `lines` (G1 only) pass
/// `nurbslice verify` with the outer wall within 1 um of the exact offset (the tolerance) in the
/// G-code itself; bytes and command counts are kept in target/tmp/models_<dialect>.txt.
#[test]
fn every_model_verifies_in_the_arcs_and_lines_dialects() {
    let mut failures = Vec::new();
    for dialect in ["arcs", "lines"] {
        let mut rows = Vec::new();
        for m in models() {
            let name = m.file_stem().unwrap().to_string_lossy().into_owned();
            let out = tmp(&format!("{name}.{dialect}.gcode"));
            let (zmin, zmax, bbox) = reference_extent(&m);
            let (mut cmd, _) = slice_on_a_fitting_bed(&m, &out, zmin, zmax, &bbox);
            cmd.arg("--set").arg(format!("dialect={dialect}"));
            let r = cmd.output().unwrap();
            if !r.status.success() {
                failures.push(format!(
                    "{name} ({dialect}): slice failed: {}",
                    String::from_utf8_lossy(&r.stderr).trim()
                ));
                continue;
            }
            let summary: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
            let c = &summary["commands"];
            if c["g5"].as_u64() != Some(0)
                || (dialect == "lines"
                    && (c["g2"].as_u64() != Some(0) || c["g3"].as_u64() != Some(0)))
            {
                failures.push(format!(
                    "{name} ({dialect}): commands the dialect does not allow: {c}"
                ));
            }
            let v = bin()
                .arg("verify")
                .arg(&out)
                .arg("--model")
                .arg(&m)
                .arg("--json")
                .output()
                .unwrap();
            let rep: serde_json::Value = serde_json::from_slice(&v.stdout).unwrap_or_default();
            let dev = rep["wall_deviation_um"].as_f64().unwrap_or(f64::NAN);
            if !v.status.success() || dev.is_nan() || dev > 1.0 {
                failures.push(format!(
                    "{name} ({dialect}): verify exit {:?}, outer wall {dev} um, {} violations",
                    v.status.code(),
                    rep["violation_count"]
                ));
            }
            rows.push(format!(
                "{name:<48} {dialect:<5} wall dev {dev:>7.3} um  flow {:.4}..{:.4}  {:>9} bytes  G1/G2/G3 {}/{}/{}",
                rep["flow_min"].as_f64().unwrap_or(f64::NAN),
                rep["flow_max"].as_f64().unwrap_or(f64::NAN),
                summary["bytes"],
                c["g1"],
                c["g2"],
                c["g3"]
            ));
            let _ = std::fs::remove_file(&out);
        }
        let _ = std::fs::write(
            std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("models_{dialect}.txt")),
            rows.join("\n") + "\n",
        );
    }
    // Known failures (not passes: printed as KNOWN FAIL, and a listed one that passes fails).
    const KNOWN: &[(&str, &str)] = &[];
    let mut unexpected = Vec::new();
    let mut known = String::new();
    for f in &failures {
        match KNOWN.iter().find(|k| f.starts_with(&format!("{}:", k.0))) {
            Some(k) => known.push_str(&format!("KNOWN FAIL {f}  [known: {}]\n", k.1)),
            None => unexpected.push(f.clone()),
        }
    }
    for k in KNOWN {
        if !failures.iter().any(|f| f.starts_with(&format!("{}:", k.0))) {
            unexpected.push(format!(
                "{} no longer fails: remove it from the known failures",
                k.0
            ));
        }
    }
    eprint!("{known}");
    let _ = std::fs::write(
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("known_failures_cli_e2e_dialects.txt"),
        &known,
    );
    assert!(unexpected.is_empty(), "{}", unexpected.join("\n"));
}
