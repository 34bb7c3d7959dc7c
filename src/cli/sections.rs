//! `nurbslice sections`: exact contours per z in model coordinates.

use crate::geom2d::Segment;
use crate::slice::{SliceOptions, Slicer};
use anyhow::{Result, bail};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct SectionsArgs {
    pub model: PathBuf,
    /// Heights, mm (model coordinates), comma separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        conflicts_with = "layer_height",
        required_unless_present = "layer_height"
    )]
    pub z: Vec<f64>,
    /// Every layer: z = zmin + H (k + 1/2), k = 0, 1, ... below zmax.
    #[arg(long, value_name = "H")]
    pub layer_height: Option<f64>,
    /// Largest deviation of fitted curves from the exact section, mm (lines and arcs are exact).
    #[arg(long, default_value_t = crate::DEFAULT_TOLERANCE)]
    pub tolerance: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum Seg {
    Line {
        from: [f64; 2],
        to: [f64; 2],
    },
    Arc {
        from: [f64; 2],
        to: [f64; 2],
        center: [f64; 2],
        ccw: bool,
        radius: f64,
        sweep: f64,
    },
    Cubic {
        points: [[f64; 2]; 4],
    },
}

fn seg(s: &Segment) -> Seg {
    let p = |p: crate::geom2d::Point| [p.x, p.y];
    match s {
        Segment::Line(l) => Seg::Line {
            from: p(l.from),
            to: p(l.to),
        },
        Segment::Arc(a) => Seg::Arc {
            from: p(a.from()),
            to: p(a.to()),
            center: p(a.center),
            ccw: a.sweep > 0.0,
            radius: a.radius,
            sweep: a.sweep,
        },
        Segment::Cubic(c) => Seg::Cubic {
            points: [p(c.p[0]), p(c.p[1]), p(c.p[2]), p(c.p[3])],
        },
    }
}

#[derive(Serialize)]
struct JContour {
    part: String,
    instance: String,
    solid: u64,
    hole: bool,
    area: f64,
    segments: Vec<Seg>,
}

#[derive(Serialize)]
struct JSection {
    z: f64,
    contours: Vec<JContour>,
}

#[derive(Serialize)]
struct JTiming {
    load_s: f64,
    prepare_s: f64,
    slice_s: f64,
    layers: usize,
    threads: usize,
}

#[derive(Serialize)]
struct Out {
    unit: &'static str,
    tolerance: f64,
    timing: JTiming,
    sections: Vec<JSection>,
}

pub fn run(a: &SectionsArgs) -> Result<()> {
    if !(a.tolerance.is_finite() && (1e-6..=0.1).contains(&a.tolerance)) {
        bail!(
            "--tolerance {} is out of range [0.000001, 0.1] mm",
            a.tolerance
        );
    }
    let t0 = Instant::now();
    let model = crate::step::load(&a.model)?;
    let load_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let slicer = Slicer::new(&model);
    if a.layer_height.is_some() || a.z.len() >= 8 {
        slicer.prepare_faces();
    }
    let prepare_s = t1.elapsed().as_secs_f64();
    let zs: Vec<f64> = match a.layer_height {
        Some(h) => {
            if !(h.is_finite() && h > 0.0) {
                bail!("--layer-height must be a positive number of mm");
            }
            let (lo, hi) = slicer.z_range();
            let mut v = Vec::new();
            let mut k = 0.0;
            while lo + h * (k + 0.5) < hi && v.len() < 1_000_000 {
                v.push(lo + h * (k + 0.5));
                k += 1.0;
            }
            v
        }
        None => a.z.clone(),
    };
    if let Some(z) = zs.iter().find(|z| !z.is_finite()) {
        bail!("--z {z} is not a finite height");
    }
    let opts = SliceOptions {
        tolerance: a.tolerance,
    };
    let t2 = Instant::now();
    let secs: Vec<_> = zs
        .par_iter()
        .map(|&z| slicer.section(z, &opts))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.model.display()))?;
    let slice_s = t2.elapsed().as_secs_f64();
    let name_of = |inst: usize| -> (String, String) {
        let i = &model.instances[inst];
        (model.parts[i.part].name.clone(), i.path.clone())
    };
    let sections: Vec<JSection> = zs
        .iter()
        .zip(&secs)
        .map(|(&z, ss)| JSection {
            z,
            contours: ss
                .iter()
                .flat_map(|s| {
                    let (part, instance) = name_of(s.instance);
                    s.contours.iter().map(move |c| JContour {
                        part: part.clone(),
                        instance: instance.clone(),
                        solid: s.solid,
                        hole: c.signed_area() < 0.0,
                        area: c.signed_area(),
                        segments: c.segments.iter().map(seg).collect(),
                    })
                })
                .collect(),
        })
        .collect();
    if a.json {
        let out = Out {
            unit: "mm",
            tolerance: a.tolerance,
            timing: JTiming {
                load_s,
                prepare_s,
                slice_s,
                layers: zs.len(),
                threads: rayon::current_num_threads(),
            },
            sections,
        };
        println!("{}", serde_json::to_string(&out)?);
    } else {
        for s in &sections {
            let (mut l, mut ar, mut cu) = (0, 0, 0);
            for c in &s.contours {
                for g in &c.segments {
                    match g {
                        Seg::Line { .. } => l += 1,
                        Seg::Arc { .. } => ar += 1,
                        Seg::Cubic { .. } => cu += 1,
                    }
                }
            }
            let area: f64 = s.contours.iter().map(|c| c.area).sum();
            println!(
                "z {:.6}: {} contours ({} holes), net area {:.6} mm2; {} lines, {} arcs, {} cubics",
                s.z,
                s.contours.len(),
                s.contours.iter().filter(|c| c.hole).count(),
                area,
                l,
                ar,
                cu
            );
        }
        eprintln!(
            "load {load_s:.3} s, prepare {prepare_s:.3} s, slice {slice_s:.3} s for {} layers on {} threads",
            zs.len(),
            rayon::current_num_threads()
        );
    }
    Ok(())
}
