//! `nurbslice preview`: one layer of a model as SVG (exact contours and planned toolpaths).

use super::output::write_text;
use super::pipeline;
use super::progress::Progress;
use super::slice::ProfileArgs;
use anyhow::{Result, bail};
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct PreviewArgs {
    pub model: PathBuf,
    /// Layer number (0-based) as `slice` would print it.
    #[arg(long)]
    pub layer: usize,
    /// Output SVG file.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub profile: ProfileArgs,
    /// Only this part, in its own coordinates.
    #[arg(long)]
    pub part: Option<String>,
    /// Contours only, no toolpaths.
    #[arg(long)]
    pub contours_only: bool,
}

pub fn run(a: &PreviewArgs) -> Result<()> {
    let profile = a.profile.load()?;
    let s = &profile.settings;
    let model = crate::step::load(&a.model)?;
    let stem = pipeline::stem(&a.model);
    let sel = pipeline::select(&model, a.part.as_deref(), 0.0, &stem)?;
    let quiet = Progress { visible: false };
    let sliced = pipeline::slice_layers(&sel, s, quiet)?;
    if a.layer >= sliced.layers.len() {
        bail!(
            "--layer {}: the model has {} layers (0 .. {})",
            a.layer,
            sliced.layers.len(),
            sliced.layers.len().saturating_sub(1)
        );
    }
    let l = &sliced.layers[a.layer];
    let paths = if a.contours_only {
        None
    } else {
        Some(crate::toolpath::plan_layer(&sliced.layers, a.layer, s)?)
    };
    let title = format!(
        "{} layer {} (model z {:.4} mm)",
        sel.name,
        a.layer,
        l.z - 0.5 * l.height
    );
    write_text(
        &a.output,
        &crate::preview::layer_svg(&l.regions, paths.as_ref(), &title),
    )
}
