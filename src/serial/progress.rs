//! The progress bar on stderr: line, percent, elapsed, remaining, layer, temperatures. Hidden when
//! stderr is not a terminal or with `--quiet`; notices are then plain stderr lines (unless quiet).

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::serial::host::{Event, Observer};
use crate::serial::reply::Temps;

/// The bar: percent and commands confirmed, elapsed and remaining time, then [`status_message`].
pub const TEMPLATE: &str =
    "{bar:30} {percent:>3}% {pos}/{len} cmds  {elapsed_precise} elapsed, {eta_precise} left  {msg}";

/// The bar's message: file line, layer (of the count when known), hotend and bed temperatures
/// (current / target).
pub fn status_message(
    line: usize,
    layer: Option<i64>,
    layers: Option<i64>,
    temps: &Temps,
) -> String {
    let mut m = format!("line {line}");
    if let Some(l) = layer {
        match layers {
            Some(n) => m.push_str(&format!("  layer {l}/{n}")),
            None => m.push_str(&format!("  layer {l}")),
        }
    }
    if let Some((c, t)) = temps.hotend {
        m.push_str(&format!("  T {c:.0}/{t:.0}"));
    }
    if let Some((c, t)) = temps.bed {
        m.push_str(&format!("  B {c:.0}/{t:.0}"));
    }
    m
}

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
            let bar =
                ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            let style = ProgressStyle::with_template(TEMPLATE)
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
        status_message(self.line, self.layer, self.layers, &self.temps)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn template_shows_percent_elapsed_and_remaining() {
        assert!(
            ProgressStyle::with_template(TEMPLATE).is_ok(),
            "the template must parse"
        );
        for key in [
            "{percent",
            "{pos}",
            "{len}",
            "{elapsed_precise}",
            "{eta_precise}",
            "{msg}",
        ] {
            assert!(TEMPLATE.contains(key), "{key}");
        }
    }

    #[test]
    fn message_shows_line_layer_and_temperatures() {
        let t = Temps {
            hotend: Some((204.6, 210.0)),
            bed: Some((59.9, 60.0)),
        };
        assert_eq!(
            status_message(1234, Some(7), Some(40), &t),
            "line 1234  layer 7/40  T 205/210  B 60/60"
        );
        assert_eq!(
            status_message(3, Some(2), None, &Temps::default()),
            "line 3  layer 2"
        );
        assert_eq!(
            status_message(3, None, Some(9), &Temps::default()),
            "line 3"
        );
    }

    #[test]
    fn view_keeps_the_last_known_temperatures() {
        let mut v = ProgressView::new(10, Some(4), true);
        v.event(&Event::Temps(Temps {
            hotend: Some((100.0, 210.0)),
            bed: Some((60.0, 60.0)),
        }));
        // an auto-report with the hotend only must not erase the bed
        v.event(&Event::Temps(Temps {
            hotend: Some((150.0, 210.0)),
            bed: None,
        }));
        v.event(&Event::Progress {
            done: 5,
            total: 10,
            file_line: 42,
            layer: Some(1),
        });
        assert_eq!(v.message(), "line 42  layer 1/4  T 150/210  B 60/60");
    }
}
