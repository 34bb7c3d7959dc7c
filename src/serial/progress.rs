//! The progress bar on stderr: line, percent, elapsed, remaining, layer, temperatures. Hidden when
//! stderr is not a terminal or with `--quiet`; notices are then plain stderr lines (unless quiet).

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::serial::host::{Event, Observer};
use crate::serial::reply::Temps;

pub struct ProgressView {
    bar: Option<ProgressBar>,
    quiet: bool,
    layers: Option<i64>,
    temps: Temps,
    line: usize,
    layer: Option<i64>,
}

impl ProgressView {
    /// `total` file commands; `layers` if known.
    pub fn new(total: usize, layers: Option<i64>, quiet: bool) -> ProgressView {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(
                "{bar:30} {percent:>3}% {pos}/{len} cmds  {elapsed_precise} elapsed, {eta_precise} left  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.enable_steady_tick(Duration::from_millis(500));
            bar
        });
        ProgressView {
            bar,
            quiet,
            layers,
            temps: Temps::default(),
            line: 0,
            layer: None,
        }
    }

    fn message(&self) -> String {
        let mut m = format!("line {}", self.line);
        if let Some(l) = self.layer {
            match self.layers {
                Some(n) => m.push_str(&format!("  layer {l}/{n}")),
                None => m.push_str(&format!("  layer {l}")),
            }
        }
        if let Some((c, t)) = self.temps.hotend {
            m.push_str(&format!("  T {c:.0}/{t:.0}"));
        }
        if let Some((c, t)) = self.temps.bed {
            m.push_str(&format!("  B {c:.0}/{t:.0}"));
        }
        m
    }

    /// Print a line without breaking the bar.
    pub fn println(&self, s: &str) {
        match &self.bar {
            Some(b) => b.println(s),
            None if !self.quiet => eprintln!("{s}"),
            None => {}
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Observer for ProgressView {
    fn event(&mut self, e: &Event) {
        match e {
            Event::Connected { advanced_ok } => self.println(&format!(
                "connected{}",
                if *advanced_ok {
                    " (ADVANCED_OK: several lines in flight)"
                } else {
                    " (one line in flight)"
                }
            )),
            Event::Progress {
                done,
                file_line,
                layer,
                ..
            } => {
                self.line = *file_line;
                self.layer = *layer;
                if let Some(b) = &self.bar {
                    b.set_position(*done as u64);
                    b.set_message(self.message());
                }
            }
            Event::Temps(t) => {
                if t.hotend.is_some() {
                    self.temps.hotend = t.hotend;
                }
                if t.bed.is_some() {
                    self.temps.bed = t.bed;
                }
                if let Some(b) = &self.bar {
                    b.set_message(self.message());
                }
            }
            Event::Notice(s) => self.println(&format!("note: {s}")),
        }
    }
}
