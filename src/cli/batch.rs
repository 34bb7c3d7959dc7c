//! `nurbslice batch`: every distinct part of every file to its own G-code, parts and layers in
//! parallel; a summary table and `summary.json`. A part that fails does not stop the others.

use super::output::write_text;
use super::pipeline;
use super::progress::Progress;
use super::slice::{ProfileArgs, Summary, Timings, run_selection};
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct BatchArgs {
    /// STEP files.
    #[arg(required = true)]
    pub models: Vec<PathBuf>,
    /// Directory for the G-code files and summary.json (created if missing).
    #[arg(long)]
    pub out_dir: PathBuf,
    #[command(flatten)]
    pub profile: ProfileArgs,
    /// No progress bars.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize, Debug)]
struct Entry {
    file: String,
    part: String,
    instances: usize,
    ok: bool,
    error: Option<String>,
    summary: Option<Summary>,
}

#[derive(Serialize, Debug)]
struct BatchSummary {
    files: usize,
    parts: usize,
    failed: usize,
    threads: usize,
    wall_seconds: f64,
    entries: Vec<Entry>,
}

/// File-system safe name of a part.
pub fn safe_name(s: &str) -> String {
    let n: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let n = n.trim_matches('.').to_string();
    if n.is_empty() { "part".into() } else { n }
}

pub fn run(a: &BatchArgs) -> Result<bool> {
    let start = Instant::now();
    let progress = Progress::new(a.quiet);
    let profile = a.profile.load()?;
    let s = &profile.settings;
    std::fs::create_dir_all(&a.out_dir)
        .map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", a.out_dir.display()))?;
    // Load every file (in parallel); a file that fails is one failed entry.
    let loaded: Vec<(PathBuf, Result<crate::brep::model::Model, String>, f64)> = a
        .models
        .par_iter()
        .map(|p| {
            let t0 = Instant::now();
            let r = crate::step::load(p).map_err(|e| e.to_string());
            (p.clone(), r, t0.elapsed().as_secs_f64())
        })
        .collect();
    let mut entries: Vec<Entry> = Vec::new();
    let mut jobs: Vec<(usize, usize, String, f64)> = Vec::new(); // (file, part, out name, load s)
    let mut used: HashMap<String, usize> = HashMap::new();
    for (fi, (path, r, load_s)) in loaded.iter().enumerate() {
        match r {
            Err(e) => entries.push(Entry {
                file: path.display().to_string(),
                part: String::new(),
                instances: 0,
                ok: false,
                error: Some(e.clone()),
                summary: None,
            }),
            Ok(m) => {
                if !a.quiet {
                    for w in &m.warnings {
                        eprintln!("warning: {w}");
                    }
                }
                let stem = pipeline::stem(path);
                let parts: Vec<usize> = (0..m.parts.len())
                    .filter(|p| !m.parts[*p].solids.is_empty())
                    .collect();
                if parts.is_empty() {
                    entries.push(Entry {
                        file: path.display().to_string(),
                        part: String::new(),
                        instances: 0,
                        ok: false,
                        error: Some(format!("{}: no solid to slice", path.display())),
                        summary: None,
                    });
                }
                for p in parts {
                    let base = safe_name(if m.parts[p].name.is_empty() {
                        &stem
                    } else {
                        &m.parts[p].name
                    });
                    let k = used.entry(base.clone()).or_insert(0);
                    *k += 1;
                    let name = if *k == 1 { base } else { format!("{base}_{k}") };
                    jobs.push((fi, p, name, *load_s));
                }
            }
        }
    }
    let pb = progress.bar("parts", jobs.len() as u64);
    let quiet = Progress { visible: false };
    let results: Vec<Entry> = jobs
        .par_iter()
        .map(|(fi, p, name, load_s)| {
            let (path, r, _) = &loaded[*fi];
            let m = r.as_ref().expect("loaded");
            let t0 = Instant::now();
            let instances = m.instances_of(*p).count().max(1);
            let out = a.out_dir.join(format!("{name}.gcode"));
            let res = (|| -> Result<Summary> {
                let sel = pipeline::Selection {
                    name: m.parts[*p].name.clone(),
                    slicer: pipeline::part_slicer(m, *p, 0.0),
                };
                let t = Timings {
                    load: *load_s,
                    prepare: t0.elapsed().as_secs_f64(),
                    ..Timings::default()
                };
                let (sum, _) = run_selection(&sel, instances, path, &out, s, None, quiet, t, t0)?;
                Ok(sum)
            })();
            pb.inc(1);
            let part = m.parts[*p].name.clone();
            match res {
                Ok(sum) => Entry {
                    file: path.display().to_string(),
                    part,
                    instances,
                    ok: true,
                    error: None,
                    summary: Some(sum),
                },
                Err(e) => Entry {
                    file: path.display().to_string(),
                    part,
                    instances,
                    ok: false,
                    error: Some(format!("{e:#}")),
                    summary: None,
                },
            }
        })
        .collect();
    pb.finish_and_clear();
    entries.extend(results);
    let failed = entries.iter().filter(|e| !e.ok).count();
    let summary = BatchSummary {
        files: a.models.len(),
        parts: entries.len(),
        failed,
        threads: rayon::current_num_threads(),
        wall_seconds: start.elapsed().as_secs_f64(),
        entries,
    };
    let json = serde_json::to_string_pretty(&summary)?;
    write_text(&a.out_dir.join("summary.json"), &json)?;
    if a.json {
        println!("{json}");
    } else {
        println!("{}", table(&summary, &a.out_dir));
    }
    for e in summary.entries.iter().filter(|e| !e.ok) {
        eprintln!(
            "error: {} {}: {}",
            e.file,
            e.part,
            e.error.as_deref().unwrap_or("")
        );
    }
    Ok(failed == 0)
}

fn table(b: &BatchSummary, dir: &Path) -> String {
    let mut out = format!(
        "{:<36} {:>4} {:>6} {:>10} {:>9} {:>10} {:>8}  {}\n",
        "part", "inst", "layers", "time", "fil. m", "bytes", "wall s", "result"
    );
    for e in &b.entries {
        let name: String = if e.part.is_empty() {
            e.file.clone()
        } else {
            e.part.clone()
        };
        match &e.summary {
            Some(s) => out.push_str(&format!(
                "{:<36} {:>4} {:>6} {:>10} {:>9.2} {:>10} {:>8.2}  {}\n",
                trunc(&name),
                e.instances,
                s.layers,
                s.estimated_time,
                s.filament_m,
                s.bytes,
                s.seconds.total,
                Path::new(&s.output)
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default()
            )),
            None => out.push_str(&format!(
                "{:<36} {:>4} {:>6} {:>10} {:>9} {:>10} {:>8}  FAILED\n",
                trunc(&name),
                e.instances,
                "-",
                "-",
                "-",
                "-",
                "-"
            )),
        }
    }
    out.push_str(&format!(
        "{} parts from {} files, {} failed, {:.2} s on {} threads; summary in {}",
        b.parts,
        b.files,
        b.failed,
        b.wall_seconds,
        b.threads,
        dir.join("summary.json").display()
    ));
    out
}

fn trunc(s: &str) -> String {
    if s.chars().count() <= 36 {
        s.to_string()
    } else {
        s.chars().take(35).collect::<String>() + "~"
    }
}
