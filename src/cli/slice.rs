//! `nurbslice slice`: one model (or one part of it) to one G-code file.

use super::output::write_output;
use super::pipeline::{self, Selection};
use super::progress::Progress;
use crate::config::{Profile, Settings};
use crate::gcode::{Counts, GcodeStats, Job, write_gcode};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct SliceArgs {
    /// STEP file (AP203, AP214, AP242).
    pub model: PathBuf,
    /// Output G-code file; `-` writes it to standard output.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub profile: ProfileArgs,
    /// Slice only this part, in its own coordinates (default: every part as the assembly places it).
    #[arg(long)]
    pub part: Option<String>,
    /// Centre the part's footprint here (bed coordinates, mm) instead of the bed centre.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy)]
    pub at: Option<[f64; 2]>,
    /// Rotate the model about the z axis first, degrees counter-clockwise.
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "DEG",
        allow_hyphen_values = true
    )]
    pub rotate_z: f64,
    /// No progress bars.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Print the closing summary as JSON (on stdout; on stderr when the G-code goes to stdout).
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args, Debug, Clone, Default)]
pub struct ProfileArgs {
    /// Printer profile (TOML); default: the built-in generic Marlin printer.
    #[arg(long)]
    pub profile: Option<PathBuf>,
    /// Override a setting, e.g. --set layer_height=0.2 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl ProfileArgs {
    pub fn load(&self) -> Result<Profile> {
        Ok(crate::config::load_profile(
            self.profile.as_deref(),
            &self.set,
        )?)
    }
}

pub fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let (x, y) = s.split_once(',').ok_or("expected X,Y")?;
    let x: f64 = x
        .trim()
        .parse()
        .map_err(|_| format!("`{x}` is not a number"))?;
    let y: f64 = y
        .trim()
        .parse()
        .map_err(|_| format!("`{y}` is not a number"))?;
    if !(x.is_finite() && y.is_finite()) {
        return Err("not finite".into());
    }
    Ok([x, y])
}

/// The closing summary of one sliced part.
#[derive(Serialize, Debug, Clone)]
pub struct Summary {
    pub model: String,
    pub part: String,
    pub output: String,
    pub instances: usize,
    pub layers: usize,
    pub first_layer_z: f64,
    pub estimated_seconds: f64,
    pub estimated_time: String,
    pub filament_m: f64,
    pub filament_g: f64,
    pub bytes: usize,
    pub lines: usize,
    pub commands: Counts,
    pub placement: [f64; 3],
    pub dialect: String,
    pub has_g5: bool,
    pub seconds: Timings,
}

#[derive(Serialize, Debug, Clone, Default)]
pub struct Timings {
    pub load: f64,
    pub prepare: f64,
    pub slice: f64,
    pub plan: f64,
    pub write: f64,
    pub total: f64,
}

pub fn hms(s: f64) -> String {
    let t = s.max(0.0).round() as u64;
    format!("{}h{:02}m{:02}s", t / 3600, (t / 60) % 60, t % 60)
}

impl Summary {
    pub fn text(&self) -> String {
        let c = &self.commands;
        format!(
            "{}: {} -> {}\n  layers {} (first at z {:.3} mm), print time {}, filament {:.2} m / {:.1} g\n  {} bytes, {} lines; G1 {}, G2 {}, G3 {}, G5 {}, G0 {}, other {}\n  placement X{:.4} Y{:.4} Z{:.4}; wall time {:.2} s (load {:.2}, prepare {:.2}, slice {:.2}, plan {:.2}, write {:.2})",
            self.model,
            self.part,
            self.output,
            self.layers,
            self.first_layer_z,
            self.estimated_time,
            self.filament_m,
            self.filament_g,
            self.bytes,
            self.lines,
            c.g1,
            c.g2,
            c.g3,
            c.g5,
            c.g0,
            c.other,
            self.placement[0],
            self.placement[1],
            self.placement[2],
            self.seconds.total,
            self.seconds.load,
            self.seconds.prepare,
            self.seconds.slice,
            self.seconds.plan,
            self.seconds.write
        )
    }
}

/// Slice, place, plan and write one selection; `t` carries load/prepare times already spent.
#[allow(clippy::too_many_arguments)]
pub fn run_selection(
    sel: &Selection,
    instances: usize,
    model_path: &Path,
    output: &Path,
    s: &Settings,
    at: Option<[f64; 2]>,
    progress: Progress,
    mut t: Timings,
    start: Instant,
) -> Result<(Summary, GcodeStats)> {
    let t0 = Instant::now();
    let sliced = pipeline::slice_layers(sel, s, progress)?;
    t.slice = t0.elapsed().as_secs_f64();
    let placement = pipeline::placement(&sliced, s, at)?;
    let t0 = Instant::now();
    let paths = pipeline::plan(&sliced.layers, s, progress)?;
    t.plan = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let job = Job::new(sel.name.clone(), placement);
    let pb = progress.bar("write", 0);
    let stats = write_output(output, |w| write_gcode(&paths, s, &job, w))?;
    pb.finish_and_clear();
    t.write = t0.elapsed().as_secs_f64();
    t.total = start.elapsed().as_secs_f64();
    let summary = Summary {
        model: model_path.display().to_string(),
        part: sel.name.clone(),
        output: output.display().to_string(),
        instances,
        layers: stats.layers,
        first_layer_z: sliced
            .layers
            .first()
            .map(|l| l.z + placement[2])
            .unwrap_or(0.0),
        estimated_seconds: stats.estimated_seconds,
        estimated_time: hms(stats.estimated_seconds),
        filament_m: stats.filament_mm / 1000.0,
        filament_g: stats.filament_grams,
        bytes: stats.bytes,
        lines: stats.lines,
        commands: stats.counts,
        placement: placement.map(|v| if v == 0.0 { 0.0 } else { v }),
        dialect: format!("{:?}", s.dialect).to_lowercase(),
        has_g5: stats.has_g5,
        seconds: t,
    };
    Ok((summary, stats))
}

pub fn run(a: &SliceArgs) -> Result<()> {
    let start = Instant::now();
    let progress = Progress::new(a.quiet);
    let profile = a.profile.load()?;
    let s = &profile.settings;
    let pb = progress.bar("load", 0);
    let model = crate::step::load(&a.model)?;
    pb.finish_and_clear();
    let mut t = Timings {
        load: start.elapsed().as_secs_f64(),
        ..Timings::default()
    };
    if !a.quiet {
        for w in &model.warnings {
            eprintln!("warning: {w}");
        }
    }
    let t0 = Instant::now();
    let pb = progress.bar("prepare", 0);
    let stem = pipeline::stem(&a.model);
    let sel = pipeline::select(&model, a.part.as_deref(), a.rotate_z, &stem)?;
    pb.finish_and_clear();
    t.prepare = t0.elapsed().as_secs_f64();
    let instances = match &a.part {
        None => model.instances.len(),
        Some(n) => pipeline::find_part(&model, n)
            .map(|p| model.instances_of(p).count())
            .unwrap_or(1),
    };
    let (summary, stats) = run_selection(
        &sel, instances, &a.model, &a.output, s, a.at, progress, t, start,
    )
    .with_context(|| a.model.display().to_string())?;
    if let Some(w) = &stats.warning {
        eprintln!("{w}");
    }
    let to_stdout = a.output.as_os_str() == "-";
    if a.json {
        let j = serde_json::to_string_pretty(&summary)?;
        if to_stdout {
            eprintln!("{j}")
        } else {
            println!("{j}")
        }
    } else if !a.quiet || !to_stdout {
        eprintln!("{}", summary.text());
    }
    Ok(())
}
