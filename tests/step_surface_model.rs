//! Surface models (SHELL_BASED_SURFACE_MODEL of OPEN_SHELLs, as KiCad, FreeCAD and OCCT write
//! parts) are sewn into solids that slice like the solid they were written from.
//!
//! The models are made from the box_holes fixture (a box with two through holes: planes and
//! cylinders with seams) by rewriting its STEP text: its closed shell as one OPEN_SHELL (the
//! faces share their EDGE_CURVEs, as KiCad writes), and as one OPEN_SHELL per face, each face
//! with its own copy of every edge it shares (as FreeCAD writes). Both must give the solid's
//! sections: as many contours, the same net area to 1e-9, at every 0.25 mm.

use nurbslice::slice::{SliceOptions, Slicer};
use std::collections::HashMap;
use std::path::Path;

fn fixture() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/fixtures/box_holes.step");
    std::fs::read_to_string(p).unwrap()
}

/// The DATA section's entities: (id, body after '='), in file order, and the text around them.
fn entities(text: &str) -> (String, Vec<(u64, String)>, String) {
    let start = text.find("DATA;").unwrap() + "DATA;".len();
    let end = text.rfind("ENDSEC;").unwrap();
    let mut out = Vec::new();
    for stmt in text[start..end].split(';') {
        let stmt = stmt.trim();
        if stmt.is_empty() {
            continue;
        }
        let (id, body) = stmt.split_once('=').unwrap();
        let id: u64 = id.trim().trim_start_matches('#').parse().unwrap();
        out.push((id, body.trim().replace('\n', "")));
    }
    (text[..start].to_string(), out, text[end..].to_string())
}

fn assemble(head: &str, ents: &[(u64, String)], tail: &str) -> String {
    let mut s = head.to_string();
    s.push('\n');
    for (id, body) in ents {
        s.push_str(&format!("#{id} = {body};\n"));
    }
    s.push_str(tail);
    s
}

fn refs(body: &str) -> Vec<u64> {
    body.split('#')
        .skip(1)
        .map(|t| {
            t.chars()
                .take_while(|c| c.is_ascii_digit())
                .collect::<String>()
                .parse()
                .unwrap()
        })
        .collect()
}

/// The fixture as a surface model: one OPEN_SHELL of all faces, or one per face with every
/// shared edge's second use pointed at a copy of its EDGE_CURVE. `drop_face` leaves the k-th
/// face out.
fn surface_model(one_shell_per_face: bool, drop_face: Option<usize>) -> String {
    let (head, mut ents, tail) = entities(&fixture());
    let mut next = ents.iter().map(|e| e.0).max().unwrap() + 1;
    let index: HashMap<u64, usize> = ents.iter().enumerate().map(|(i, e)| (e.0, i)).collect();
    let brep = ents
        .iter()
        .position(|e| e.1.starts_with("MANIFOLD_SOLID_BREP"))
        .unwrap();
    let shell = refs(&ents[brep].1)[0];
    let mut faces = refs(&ents[index[&shell]].1);
    if let Some(k) = drop_face {
        faces.remove(k);
    }
    let mut added = Vec::new();
    let shells: Vec<u64> = if one_shell_per_face {
        // Copies of the EDGE_CURVEs that a second ORIENTED_EDGE uses.
        let mut seen: HashMap<u64, usize> = HashMap::new();
        for i in 0..ents.len() {
            if !ents[i].1.starts_with("ORIENTED_EDGE") {
                continue;
            }
            let ec = *refs(&ents[i].1).last().unwrap();
            let n = seen.entry(ec).or_default();
            *n += 1;
            if *n == 2 {
                let copy = ents[index[&ec]].1.clone();
                added.push((next, copy));
                ents[i].1 = ents[i].1.replace(&format!("#{ec},"), &format!("#{next},"));
                next += 1;
            }
        }
        faces
            .iter()
            .map(|f| {
                added.push((next, format!("OPEN_SHELL('',(#{f}))")));
                next += 1;
                next - 1
            })
            .collect()
    } else {
        let list: Vec<String> = faces.iter().map(|f| format!("#{f}")).collect();
        added.push((next, format!("OPEN_SHELL('',({}))", list.join(","))));
        next += 1;
        vec![next - 1]
    };
    let list: Vec<String> = shells.iter().map(|s| format!("#{s}")).collect();
    ents[brep].1 = format!("SHELL_BASED_SURFACE_MODEL('',({}))", list.join(","));
    for e in ents.iter_mut() {
        if e.1.starts_with("ADVANCED_BREP_SHAPE_REPRESENTATION") {
            e.1 = e.1.replacen(
                "ADVANCED_BREP_SHAPE_REPRESENTATION",
                "MANIFOLD_SURFACE_SHAPE_REPRESENTATION",
                1,
            );
        }
    }
    ents.extend(added);
    assemble(&head, &ents, &tail)
}

/// (contour count, net area) of the model's sections every 0.25 mm through its height.
fn sections(text: &str) -> Vec<(usize, f64)> {
    let model = nurbslice::step::load_str(text, "box_holes").unwrap();
    let slicer = Slicer::new(&model);
    let (z0, z1) = slicer.z_range();
    let opts = SliceOptions { tolerance: 1e-3 };
    let n = ((z1 - z0) / 0.25).floor() as usize;
    (0..=n)
        .map(|i| {
            let z = z0 + 0.125 + 0.25 * i as f64;
            let mut count = 0;
            let mut area = 0.0;
            for s in &slicer.solids {
                let c = s.section(z.min(z1), &opts).unwrap();
                count += c.len();
                area += c.iter().map(|c| c.signed_area()).sum::<f64>();
            }
            (count, area)
        })
        .collect()
}

fn assert_same(got: &[(usize, f64)], want: &[(usize, f64)]) {
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.0, w.0, "layer {k}: contours");
        assert!(
            (g.1 - w.1).abs() <= 1e-9 * w.1.abs().max(1.0),
            "layer {k}: area {} != {}",
            g.1,
            w.1
        );
        assert!(w.1 > 1.0, "layer {k}: the solid's section is empty");
    }
}

#[test]
fn one_open_shell_with_shared_edges_slices_as_the_solid() {
    let want = sections(&fixture());
    let text = surface_model(false, None);
    let model = nurbslice::step::load_str(&text, "box_holes").unwrap();
    assert!(
        model
            .warnings
            .iter()
            .any(|w| w.contains("sewn into 1 solid")),
        "{:?}",
        model.warnings
    );
    assert_same(&sections(&text), &want);
}

#[test]
fn one_open_shell_per_face_with_copied_edges_is_sewn_into_the_solid() {
    let want = sections(&fixture());
    let text = surface_model(true, None);
    let model = nurbslice::step::load_str(&text, "box_holes").unwrap();
    let w = model
        .warnings
        .iter()
        .find(|w| w.contains("sewn into 1 solid"))
        .unwrap_or_else(|| panic!("{:?}", model.warnings));
    assert!(!w.contains("(0 edge pairs"), "{w}");
    assert_same(&sections(&text), &want);
}

/// Without one face the shell does not close: no solid, an error naming the file's
/// representation, and the warning is not needed to know it (the load fails).
#[test]
fn a_surface_model_that_does_not_close_is_no_solid() {
    let text = surface_model(true, Some(0));
    let e = nurbslice::step::load_str(&text, "box_holes").unwrap_err();
    assert!(e.to_string().contains("no solid"), "{e}");
}
