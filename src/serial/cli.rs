//! `nurbslice send`: stream a G-code file to a Marlin printer.

use std::path::PathBuf;
use std::time::Duration;

use crate::serial::host::{ErrorKind, Host, HostConfig, Outcome};
use crate::serial::job::{DEFAULT_STOP, Job, JobOptions, split_sequence};
use crate::serial::program::Program;
use crate::serial::progress::ProgressView;
use crate::serial::transport::{RealClock, open_serial};

/// Arguments of `nurbslice send`.
#[derive(clap::Args, Debug, Clone)]
pub struct SendArgs {
    /// G-code file to print.
    pub file: PathBuf,
    /// Serial port (e.g. /dev/ttyUSB0, /dev/ttyACM0).
    #[arg(long, short = 'p', required_unless_present = "dry_run")]
    pub port: Option<String>,
    /// Baud rate (250000 is Marlin's default; many vendor builds use 115200).
    #[arg(long, short = 'b', default_value_t = 250_000)]
    pub baud: u32,
    /// Start at this file line (1-based): re-heat, restore X Y Z, E, modes, fan and feed rate
    /// from the file up to that line, then continue. The line to use is printed after a stop.
    #[arg(long, value_name = "N")]
    pub from_line: Option<usize>,
    /// Check and number the file and print the exact lines that would be sent; open no port.
    #[arg(long)]
    pub dry_run: bool,
    /// Send G5 moves even if the printer does not know G5 (they would be skipped).
    #[arg(long)]
    pub force: bool,
    /// Most lines in flight when the firmware reports ADVANCED_OK (1 = one at a time).
    #[arg(long, default_value_t = 8)]
    pub window: usize,
    /// Seconds of silence before probing the printer (M105); 6 s once it has shown `busy`.
    #[arg(long, default_value_t = 30.0)]
    pub timeout: f64,
    /// Unanswered probes before giving up.
    #[arg(long, default_value_t = 5)]
    pub max_timeouts: u32,
    /// No progress bar or notes (errors are still printed).
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Commands sent after Ctrl-C once the printer finished its buffer, separated by `|`.
    #[arg(long, default_value = DEFAULT_STOP, value_name = "SEQ")]
    pub stop_gcode: String,
    /// Commands sent first when resuming with --from-line, separated by `|` (e.g. "G28 X Y"
    /// after a power cycle; by default the printer is assumed to still know its position).
    #[arg(long, default_value = "", value_name = "SEQ")]
    pub resume_prelude: String,
    /// Z clearance above the highest printed Z when moving back into position, mm.
    #[arg(long, default_value_t = 2.0, value_name = "MM")]
    pub resume_lift: f64,
    /// Seconds to wait for the printer's first answer after opening the port.
    #[arg(long, default_value_t = 20.0)]
    pub connect_timeout: f64,
    /// Print every line sent and received on stderr.
    #[arg(long)]
    pub trace: bool,
}

fn secs(v: f64, fallback: f64) -> Duration {
    Duration::from_secs_f64(
        if v.is_finite() && v > 0.0 {
            v
        } else {
            fallback
        }
        .min(86_400.0),
    )
}

impl SendArgs {
    /// Job options from the arguments.
    pub fn job_options(&self, g5_probe: bool) -> JobOptions {
        JobOptions {
            g5_probe,
            from_line: self.from_line,
            resume_prelude: split_sequence(&self.resume_prelude),
            resume_lift: if self.resume_lift.is_finite() {
                self.resume_lift.clamp(0.0, 100.0)
            } else {
                2.0
            },
            stop_gcode: split_sequence(&self.stop_gcode),
            ..JobOptions::default()
        }
    }

    /// Host settings from the arguments.
    pub fn host_config(&self) -> HostConfig {
        HostConfig {
            window: self.window.max(1),
            timeout: secs(self.timeout, 30.0),
            max_timeouts: self.max_timeouts.max(1),
            connect_timeout: secs(self.connect_timeout, 20.0),
            force_g5: self.force,
            trace: self.trace,
            ..HostConfig::default()
        }
    }
}

/// Run `send`; returns the process exit code: 0 done, 1 stopped by an error, 2 bad file or
/// arguments, 3 refused (G5 unsupported), 130 stopped by Ctrl-C.
pub fn run(args: &SendArgs) -> i32 {
    let program = match Program::from_file(&args.file) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let job_opts = args.job_options(!args.force && program.g5_count > 0);
    let mut job = match Job::new(&program, &job_opts) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    if !args.quiet {
        for w in &program.warnings {
            eprintln!("note: {w}");
        }
    }
    if args.dry_run {
        use std::io::Write;
        let stdout = std::io::stdout();
        let mut out = std::io::BufWriter::new(stdout.lock());
        let m110 =
            crate::serial::wire::numbered(job.line_base, &format!("M110 N{}", job.line_base));
        let _ = writeln!(out, "{m110}");
        for i in 0..job.lines.len() {
            let _ = out.write_all(job.wire(i).as_bytes());
        }
        let _ = out.flush();
        if !args.quiet {
            eprintln!(
                "{}: {} commands from line {} ({} lines sent with the handshake, probe, prelude \
                 and sentinel); every line fits Marlin's 95 characters{}",
                job.name,
                job.file_commands,
                job.start_line,
                job.lines.len() + 1,
                if job.g5_count > 0 {
                    format!(
                        "; {} G5 moves: the printer will be checked for G5 support before sending",
                        job.g5_count
                    )
                } else {
                    String::new()
                }
            );
        }
        return 0;
    }
    let Some(port) = args.port.as_deref() else {
        eprintln!("error: --port is required (or use --dry-run)");
        return 2;
    };
    let link = match open_serial(port, args.baud) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return 1;
        }
    };
    crate::serial::signal::install();
    let clock = RealClock::new();
    let mut view = ProgressView::new(job.file_commands, job.layer_count, args.quiet);
    let mut host = Host::new(link, &clock, args.host_config());
    let result = host.run(&mut job, &crate::serial::signal::presses, &mut view);
    view.finish();
    let resume_cmd = |line: usize| {
        format!(
            "nurbslice send {} --port {port} --baud {} --from-line {line}",
            args.file.display(),
            args.baud
        )
    };
    match result {
        Ok(s) => match s.outcome {
            Outcome::Completed => {
                if !args.quiet {
                    eprintln!(
                        "done: {} commands in {:.1} s ({} resend requests, {} timeouts)",
                        job.file_commands,
                        s.stats.elapsed.as_secs_f64(),
                        s.stats.resend_requests,
                        s.stats.timeouts
                    );
                }
                0
            }
            Outcome::Stopped { resume_line } => {
                match resume_line {
                    Some(l) => eprintln!(
                        "stopped after Ctrl-C; the printer finished its buffer and ran the stop \
                         sequence.\nresume from file line {l}:\n  {}",
                        resume_cmd(l)
                    ),
                    None => eprintln!("stopped after Ctrl-C; every command had already been sent"),
                }
                130
            }
        },
        Err(e) => {
            eprintln!("error: {}", e.message);
            if let Some(r) = &e.resume {
                eprintln!(
                    "resume from file line {}:\n  {}",
                    r.line,
                    resume_cmd(r.line)
                );
                if let Some(u) = r.sent_until
                    && u >= r.line
                {
                    eprintln!(
                        "(file lines {} to {u} were sent but not confirmed: they may have run)",
                        r.line
                    );
                }
            }
            match e.kind {
                ErrorKind::G5Unsupported => 3,
                ErrorKind::Interrupted => 130,
                _ => 1,
            }
        }
    }
}
