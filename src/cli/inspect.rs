//! `nurbslice inspect`: what a STEP file holds.

use crate::brep::model::Model;
use crate::brep::topology::surface_kind_counts;
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct InspectArgs {
    pub model: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct InstanceInfo {
    path: String,
    part: String,
    /// Rows of the 3x4 matrix [R | t] taking part coordinates to model coordinates (mm).
    transform: [[f64; 4]; 3],
}

#[derive(Serialize)]
struct PartInfo {
    name: String,
    step_id: u64,
    solids: usize,
    faces: usize,
    instances: usize,
    face_types: Vec<(String, usize)>,
}

#[derive(Serialize)]
struct Info {
    file: String,
    schema: String,
    originating_system: String,
    unit_in_file: String,
    mm_per_unit: f64,
    unit: &'static str,
    /// [xmin, ymin, zmin, xmax, ymax, zmax] of the placed solids, mm, exact in all three
    /// directions (edges, vertices and the faces' interior extremes; see slice::tight_z_range).
    bbox: [f64; 6],
    parts: Vec<PartInfo>,
    instances: Vec<InstanceInfo>,
    placed_solids: usize,
    /// Faces of the distinct parts (instances not repeated) against the file's face entities.
    faces_in_file: usize,
    faces_loaded: usize,
    face_types: Vec<(String, usize)>,
    warnings: Vec<String>,
}

fn info(model: &Model) -> Info {
    let slicer = crate::slice::Slicer::new(model);
    let (zmin, zmax) = slicer.z_range();
    // x and y extents exactly as z: each solid turned so that x (then y) points up, and its
    // tight z range taken (edges, vertices and the faces' interior extremes).
    use crate::brep::frame::Transform;
    use truck_base::cgmath64::{Matrix3, Vector3};
    let up = |c0: Vector3, c1: Vector3, c2: Vector3| Transform {
        r: Matrix3::from_cols(c0, c1, c2),
        t: Vector3::new(0.0, 0.0, 0.0),
    };
    let (ex, ey, ez) = (
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
    );
    // (x, y, z) -> (y, z, x) and (x, y, z) -> (z, x, y): rotations taking x, resp. y, to z.
    let x_up = up(ez, ex, ey);
    let y_up = up(ey, ez, ex);
    let ranges: Vec<[f64; 4]> = {
        use rayon::prelude::*;
        slicer
            .solids
            .par_iter()
            .map(|p| {
                let ax = crate::slice::PreparedSolid::new(0, p.solid.transformed(&x_up));
                let ay = crate::slice::PreparedSolid::new(0, p.solid.transformed(&y_up));
                [ax.zmin, ay.zmin, ax.zmax, ay.zmax]
            })
            .collect()
    };
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for r in ranges.iter().filter(|r| r.iter().all(|v| v.is_finite())) {
        x0 = x0.min(r[0]);
        y0 = y0.min(r[1]);
        x1 = x1.max(r[2]);
        y1 = y1.max(r[3]);
    }
    let all_faces = model
        .parts
        .iter()
        .flat_map(|p| p.solids.iter().flat_map(|s| s.faces()));
    Info {
        file: model.source.clone(),
        schema: model.schema.clone(),
        originating_system: model.originating_system.clone(),
        unit_in_file: model.file_unit.clone(),
        mm_per_unit: model.unit_mm,
        unit: "mm",
        bbox: [x0, y0, zmin, x1, y1, zmax],
        parts: model
            .parts
            .iter()
            .enumerate()
            .map(|(i, p)| PartInfo {
                name: p.name.clone(),
                step_id: p.rep_id,
                solids: p.solids.len(),
                faces: p.solids.iter().map(|s| s.face_count()).sum(),
                instances: model.instances_of(i).count(),
                face_types: surface_kind_counts(p.solids.iter().flat_map(|s| s.faces()))
                    .into_iter()
                    .map(|(k, n)| (k.to_string(), n))
                    .collect(),
            })
            .collect(),
        instances: model
            .instances
            .iter()
            .map(|i| {
                let (r, t) = (i.transform.r, i.transform.t);
                InstanceInfo {
                    path: i.path.clone(),
                    part: model.parts[i.part].name.clone(),
                    transform: [
                        [r.x.x, r.y.x, r.z.x, t.x],
                        [r.x.y, r.y.y, r.z.y, t.y],
                        [r.x.z, r.y.z, r.z.z, t.z],
                    ],
                }
            })
            .collect(),
        placed_solids: slicer.solids.len(),
        faces_in_file: model.file_faces,
        faces_loaded: model.loaded_faces,
        face_types: surface_kind_counts(all_faces)
            .into_iter()
            .map(|(k, n)| (k.to_string(), n))
            .collect(),
        warnings: model.warnings.clone(),
    }
}

pub fn run(a: &InspectArgs) -> Result<()> {
    let model = crate::step::load(&a.model)?;
    let i = info(&model);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&i)?);
        return Ok(());
    }
    println!(
        "{}: {} ({}), units {} (x{} to mm)",
        i.file, i.schema, i.originating_system, i.unit_in_file, i.mm_per_unit
    );
    let b = i.bbox;
    println!(
        "bounding box (mm): x {:.4} .. {:.4}, y {:.4} .. {:.4}, z {:.4} .. {:.4}  ({:.3} x {:.3} x {:.3})",
        b[0],
        b[3],
        b[1],
        b[4],
        b[2],
        b[5],
        b[3] - b[0],
        b[4] - b[1],
        b[5] - b[2]
    );
    println!(
        "faces: {} in the file, {} loaded (distinct parts); {}",
        i.faces_in_file,
        i.faces_loaded,
        i.face_types
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!("parts ({}):", i.parts.len());
    for p in &i.parts {
        println!(
            "  {:<40} #{:<8} {} solid(s), {} faces, {} instance(s)",
            if p.name.is_empty() {
                "(unnamed)"
            } else {
                &p.name
            },
            p.step_id,
            p.solids,
            p.faces,
            p.instances
        );
    }
    println!("instances ({}):", i.instances.len());
    for inst in &i.instances {
        let t = inst.transform;
        println!(
            "  {} [{}]: translate ({:.4}, {:.4}, {:.4}), rotation rows ({:.4} {:.4} {:.4}) ({:.4} {:.4} {:.4}) ({:.4} {:.4} {:.4})",
            inst.path,
            inst.part,
            t[0][3],
            t[1][3],
            t[2][3],
            t[0][0],
            t[0][1],
            t[0][2],
            t[1][0],
            t[1][1],
            t[1][2],
            t[2][0],
            t[2][1],
            t[2][2]
        );
    }
    if !i.warnings.is_empty() {
        println!("warnings ({}):", i.warnings.len());
        for w in &i.warnings {
            println!("  {w}");
        }
    }
    Ok(())
}
