//! The command line: `inspect`, `sections`, `slice`, `batch`, `preview`, `profile show`,
//! `verify`, `send`. Errors go to stderr with a non-zero exit code; results to stdout (or the
//! `-o` file, written atomically).

pub mod batch;
pub mod inspect;
pub mod output;
pub mod pipeline;
pub mod preview;
pub mod progress;
pub mod sections;
pub mod slice;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "nurbslice",
    version,
    about = "A slicer that never tessellates: exact STEP sections to G-code with arcs (G2/G3) and Beziers (G5)"
)]
struct Cli {
    /// Worker threads for layers and parts (default: all cores).
    #[arg(long, global = true, value_name = "N")]
    threads: Option<usize>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Parts, instances, units, bounding box, faces by surface type, warnings.
    Inspect(inspect::InspectArgs),
    /// Exact section contours at given heights.
    Sections(sections::SectionsArgs),
    /// Slice a model to G-code.
    Slice(slice::SliceArgs),
    /// Slice every distinct part of several files, each to its own G-code.
    Batch(batch::BatchArgs),
    /// One layer's contours and toolpaths as SVG.
    Preview(preview::PreviewArgs),
    /// Printer profiles.
    Profile {
        #[command(subcommand)]
        cmd: ProfileCmd,
    },
    /// Check a G-code file against the exact sections of its model.
    Verify(VerifyCmd),
    /// Stream a G-code file to a Marlin printer over USB serial.
    Send(crate::serial::cli::SendArgs),
}

#[derive(Subcommand, Debug)]
enum ProfileCmd {
    /// The effective settings, each with its source.
    Show {
        #[command(flatten)]
        profile: slice::ProfileArgs,
    },
}

#[derive(clap::Args, Debug)]
struct VerifyCmd {
    #[command(flatten)]
    args: crate::gcode::cli::VerifyArgs,
    /// The STEP model the G-code was sliced from.
    #[arg(long)]
    model: PathBuf,
    /// The part the G-code was sliced from with `slice --part` or `batch` (own coordinates).
    #[arg(long)]
    part: Option<String>,
    /// The --rotate-z the G-code was sliced with, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    rotate_z: f64,
    /// Tolerance of the reference sections, mm.
    #[arg(long, default_value_t = crate::DEFAULT_TOLERANCE)]
    tolerance: f64,
}

fn report(e: &anyhow::Error) {
    eprintln!("nurbslice: error: {e:#}");
}

/// Entry point of the `nurbslice` binary; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("nurbslice: error: --threads must be at least 1");
            return 2;
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("nurbslice: error: --threads {n}: {e}");
            return 2;
        }
    }
    let r: anyhow::Result<i32> = match &cli.cmd {
        Cmd::Inspect(a) => inspect::run(a).map(|_| 0),
        Cmd::Sections(a) => sections::run(a).map(|_| 0),
        Cmd::Slice(a) => slice::run(a).map(|_| 0),
        Cmd::Batch(a) => batch::run(a).map(|ok| if ok { 0 } else { 1 }),
        Cmd::Preview(a) => preview::run(a).map(|_| 0),
        Cmd::Profile {
            cmd: ProfileCmd::Show { profile },
        } => profile.load().map(|p| {
            print!("{}", crate::config::show(&p));
            0
        }),
        Cmd::Verify(v) => run_verify(v),
        Cmd::Send(a) => Ok(crate::serial::cli::run(a)),
    };
    match r {
        Ok(code) => code,
        Err(e) => {
            report(&e);
            1
        }
    }
}

/// From a G-code file's settings dump: the merge gap (else the default), and the layer heights
/// when both are there.
fn dumped_settings(gcode: &std::path::Path) -> (f64, Option<(f64, f64)>) {
    let text = std::fs::read(gcode)
        .map(|d| String::from_utf8_lossy(&d).into_owned())
        .unwrap_or_default();
    let value = |key: &str| {
        let prefix = format!("; {key} = ");
        text.lines().rev().find_map(|l| {
            l.strip_prefix(prefix.as_str())
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|g| g.is_finite() && *g >= 0.0)
        })
    };
    let gap = value("merge_gap").unwrap_or(crate::config::DEFAULT_MERGE_GAP);
    let heights = value("first_layer_height")
        .zip(value("layer_height"))
        .filter(|(f, l)| *f > 0.0 && *l > 0.0);
    (gap, heights)
}

fn run_verify(v: &VerifyCmd) -> anyhow::Result<i32> {
    let model = crate::step::load(&v.model)?;
    let stem = pipeline::stem(&v.model);
    let sel = pipeline::select(&model, v.part.as_deref(), v.rotate_z, &stem)?;
    let tol = v.tolerance;
    // The material is the sections merged by the rule the slicer used: its merge gap from the
    // file's settings dump (the default when the file has none).
    let (gap, heights) = dumped_settings(&v.args.gcode);
    // Cut at the very plane the slicer cut: the plane from the G-code's ;Z: is the same height
    // up to rounding (1e-13), and where two parts' boundaries coincide only to the fitting
    // tolerance the union can come out differently for planes that close.
    let planes: Vec<f64> = heights
        .map(|(first, layer)| {
            let s = crate::config::Settings {
                first_layer_height: first,
                layer_height: layer,
                ..Default::default()
            };
            let (zmin, zmax) = sel.slicer.z_range();
            pipeline::layer_planes(zmax - zmin, &s)
                .into_iter()
                .map(|(plane, _, _)| zmin + plane)
                .collect()
        })
        .unwrap_or_default();
    let snap = |z: f64| {
        let i = planes.partition_point(|p| *p < z);
        [i.wrapping_sub(1), i]
            .into_iter()
            .filter_map(|k| planes.get(k).copied())
            .filter(|p| (p - z).abs() < 1e-6)
            .min_by(|a, b| (a - z).abs().total_cmp(&(b - z).abs()))
            .unwrap_or(z)
    };
    let failure = std::sync::Mutex::new(None::<String>);
    let reference = |z: f64| match pipeline::regions_at(&sel.slicer, snap(z), tol, gap) {
        Ok(r) => r,
        Err(e) => {
            if let Ok(mut f) = failure.lock() {
                f.get_or_insert(e.to_string());
            }
            Vec::new()
        }
    };
    let code = crate::gcode::cli::run_verify(&v.args, &reference);
    if let Some(e) = failure.lock().ok().and_then(|f| f.clone()) {
        eprintln!("nurbslice: error: reference section failed: {e}");
        return Ok(code.max(2));
    }
    Ok(code)
}
