//! Progress bars on stderr, hidden when stderr is not a terminal or with `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

#[derive(Clone, Copy)]
pub struct Progress {
    pub visible: bool,
}

impl Progress {
    pub fn new(quiet: bool) -> Progress {
        Progress {
            visible: !quiet && std::io::stderr().is_terminal(),
        }
    }
    /// A bar of `len` steps named `what` (a spinner when `len` is 0).
    pub fn bar(&self, what: &str, len: u64) -> ProgressBar {
        if !self.visible {
            return ProgressBar::hidden();
        }
        let pb = if len == 0 {
            ProgressBar::new_spinner()
        } else {
            ProgressBar::new(len)
        };
        pb.set_draw_target(ProgressDrawTarget::stderr());
        let style = if len == 0 {
            ProgressStyle::with_template("{prefix:>8} {spinner} {elapsed}")
        } else {
            ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} {elapsed}")
        };
        if let Ok(s) = style {
            pb.set_style(s.progress_chars("=> "));
        }
        pb.set_prefix(what.to_string());
        if len == 0 {
            pb.enable_steady_tick(std::time::Duration::from_millis(120));
        }
        pb
    }
}
