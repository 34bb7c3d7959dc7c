//! `nurbslice inspect --json` reports the placed model's bounding box exactly in x, y and z:
//! checked on every fixture and real file against OCCT's box stored with the reference sections
//! (kernel-tests/reference/<stem>.json, made by scripts/reference_sections.py), which is OCCT's
//! optimal box less nothing: it carries OCCT's 1e-7 mm confusion tolerance, hence the bound.

use std::path::{Path, PathBuf};
use std::process::Command;

const BOUND: f64 = 1e-6;

fn models() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();
    for dir in ["models/fixtures", "models/real"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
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

#[test]
fn inspect_bbox_matches_occt_in_x_y_and_z() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ms = models();
    assert!(
        ms.len() >= 40,
        "expected the fixtures and real files, found {}",
        ms.len()
    );
    let mut fails = Vec::new();
    for m in &ms {
        let stem = m.file_stem().unwrap().to_string_lossy().to_string();
        let reference: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(root.join(format!("kernel-tests/reference/{stem}.json")))
                .unwrap(),
        )
        .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_nurbslice"))
            .args(["inspect", m.to_str().unwrap(), "--json"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{stem}: inspect failed");
        let ours: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let b: Vec<f64> = ours["bbox"]
            .as_array()
            .unwrap_or_else(|| panic!("{stem}: no bbox in {ours}"))
            .iter()
            .map(|v| v.as_f64().unwrap_or(f64::NAN))
            .collect();
        let rb: Vec<f64> = reference["bbox"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (k, (x, y)) in b.iter().zip(&rb).enumerate() {
            let d = (x - y).abs();
            if d.is_nan() || d > BOUND {
                fails.push(format!(
                    "{stem}: bbox[{k}] {x} against OCCT {y} (off {d:.3e} mm)"
                ));
            }
        }
    }
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}
