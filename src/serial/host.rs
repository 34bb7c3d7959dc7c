//! The protocol engine: stream a [`Job`] to a Marlin printer over any [`Transport`].
//!
//! **Numbering.** The handshake sends `N<base> M110 N<base>` (checksummed) until an `ok` comes
//! back (retrying every [`HostConfig::connect_retry`], and at once after `start`: a board reset
//! by DTR loses what it received while booting; `start` is never required, native-USB boards do
//! not print it), then proves the numbering took: `N<base> M105` must be refused with
//! `Resend: <base+1>`. Job line `i` is `N<base+1+i>`. Because the base is not 0, a printer that reset
//! mid-print (it expects line 1) can accept none of the job's lines, so nothing is ever replayed.
//!
//! **Flow control.** One line in flight until the firmware shows ADVANCED_OK (`ok N.. P.. B..`)
//! and [`HostConfig::window_after`] lines in a row went through without a sign of a corrupted or
//! lost line; then up to [`HostConfig::window`] lines, as long as the unconfirmed lines fit the
//! firmware's receive buffer ([`HostConfig::rx_budget`] bytes), which is what it can hold while
//! its command buffer is full. Any refused, requested, unchecked or lost line goes back to one
//! line in flight: while the firmware lacks a line it refuses every later one, and a later line
//! in flight garbled into `n...` (see below) would run unchecked ahead of the lines it lacks,
//! which nothing can repair. That risk grows with the square of the error rate; with a window
//! it cannot be zero, so the window is kept for links that show themselves clean.
//!
//! **Confirmation.** Plain `ok`s are counted in order; ADVANCED_OK gives the line number. A
//! `Resend: n` (or `rs n`) says the firmware has every line before `n` and none after: the host
//! goes back to `n` (a retransmitted line the firmware already has is refused by its line-number
//! check, so retransmission never duplicates a command). Repeated requests for the same line from
//! lines that were already in flight are ignored. A request with later lines in flight is first
//! confirmed by a second one (a stale or garbled request would make the host send a line again
//! after later lines ran). Some firmware (Marlin 1.1, Prusa) follow every `Resend:` with a bare
//! `ok` that confirms no line: the handshake learns whether it does (its probe is refused with
//! `Resend:` and, then, `ok`), and that `ok` is not counted. Neither is the `ok` after an
//! `Unknown command` that is a job line (or the probe) whose `N` was garbled into another
//! letter: nothing ran, the firmware's counter did not move, and the line is sent again. `busy`, heater-wait temperature lines and other
//! answers keep the link alive; a silence longer than the timeout ([`HostConfig::timeout`],
//! [`HostConfig::busy_timeout`] once the firmware has shown `busy`) sends an `M105` probe under
//! the handshake's line number: Marlin refuses it with a `Resend:` that says exactly which line it
//! needs (so it never runs, and noise cannot turn it into another command); a firmware that
//! ignores line numbers answers `ok T:`, and then the unconfirmed lines are sent again. After
//! [`HostConfig::max_timeouts`] silences in a row the host gives up.
//!
//! **The protocol's blind spot.** Marlin runs a line that does not start with `N` without any
//! check; one flipped bit turns `N123 G1 ...` into `n123 G1 ...`, which Marlin's case-insensitive
//! parser runs unchecked while its line counter stays put and later asks for line 123 again.
//! Retransmitting it would extrude twice (with relative extrusion). So before sending a line
//! again, unless running it twice is harmless (settings, absolute moves), the host confirms the
//! request with a second, independent answer (the `N<base> M105` probe, which Marlin refuses
//! with a `Resend:` stating the line it needs), then asks `M114` and compares the reported
//! position with the position before and after that line: if the line ran, a harmless `M105` is
//! sent under its number; if it did not, it is sent again; if the position tells neither, the
//! host stops with an error rather than guess. The same confirmation guards the requests that
//! would let the host believe more than it knows (everything sent was taken; a line it had an
//! `ok` for is missing), so a single garbled `Resend:` number can neither skip nor repeat a line.
//!
//! **Endings.** The job's last line is an `M105` sentinel: its acceptance proves every line before
//! it was taken. Ctrl-C (a stop request of level 1) stops feeding, waits for the firmware to confirm
//! what it has, sends the stop sequence, and reports the file line to resume from; level 2 sends
//! `M112`. A printer reset (`start` mid-print, or a request below the numbering base repeated
//! with the same number in answer to a probe: a restarted firmware always asks for the same
//! line, two garbled or stray requests do not agree), the port vanishing, a halted printer, or a line failing [`HostConfig::max_retries`]
//! times stop the print with a [`SendError`] that names the file line to resume from.

// SendError carries the message, the resume hint and the counters; it is built once, when a
// print stops, so its size on the error path does not matter.
#![allow(clippy::result_large_err)]

use std::time::Duration;

use crate::serial::job::{Job, Origin};
use crate::serial::program::command_code;
use crate::serial::reply::{LineReader, Reply, Temps, parse};
use crate::serial::transport::{Clock, Transport};
use crate::serial::wire::numbered;

/// Protocol settings.
#[derive(Clone, Debug)]
pub struct HostConfig {
    /// Most lines in flight once ADVANCED_OK is seen (1 = one at a time, like printrun).
    pub window: usize,
    /// Lines the firmware must confirm in a row, without any sign of a corrupted or lost line,
    /// before more than one is in flight; any such sign goes back to one line at a time. While
    /// the firmware lacks a line (it refuses every later one), a later line in flight whose `N`
    /// a flipped bit turned into `n` runs unchecked, out of order: nothing the host can do
    /// afterwards repairs that. The risk grows with the square of the link's error rate, so
    /// the window is kept for links that show themselves clean.
    pub window_after: usize,
    /// Bytes of unconfirmed lines allowed in flight (Marlin's RX buffer holds 127).
    pub rx_budget: usize,
    /// Silence before probing, when the firmware has not shown `busy`.
    pub timeout: Duration,
    /// Silence before probing once the firmware has shown `busy` (it prints it every 2 s).
    pub busy_timeout: Duration,
    /// Probes without an answer before giving up.
    pub max_timeouts: u32,
    /// Transmissions of one line before giving up.
    pub max_retries: u32,
    /// Time to get the first `ok` after opening.
    pub connect_timeout: Duration,
    /// Interval between M110 attempts while connecting.
    pub connect_retry: Duration,
    /// Stream G5 even if the probe says the printer does not know it.
    pub force_g5: bool,
    /// Print every line sent (`>`) and received (`<`) on stderr.
    pub trace: bool,
}

impl Default for HostConfig {
    fn default() -> Self {
        HostConfig {
            window: 8,
            window_after: 64,
            rx_budget: 127,
            timeout: Duration::from_secs(30),
            busy_timeout: Duration::from_secs(6),
            max_timeouts: 5,
            max_retries: 25,
            connect_timeout: Duration::from_secs(20),
            connect_retry: Duration::from_secs(2),
            force_g5: false,
            trace: false,
        }
    }
}

/// Where to resume after a stop.
#[derive(Clone, Debug, PartialEq)]
pub struct ResumeHint {
    /// File line of the first command the printer did not confirm (`--from-line` value).
    pub line: usize,
    /// Last file line sent but unconfirmed: lines from `line` to this may have run.
    pub sent_until: Option<usize>,
}

/// Why streaming stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum ErrorKind {
    /// No answer while connecting.
    Connect,
    /// The printer does not run G5 (BEZIER_CURVE_SUPPORT off).
    G5Unsupported,
    /// The printer stopped answering.
    NoAnswer,
    /// The printer restarted mid-print.
    Reset,
    /// The port failed.
    Link,
    /// The printer halted (kill, thermal protection, M112).
    Halted,
    /// A line kept failing.
    Retries,
    /// A garbled line may have run and the printer's position cannot tell.
    Ambiguous,
    /// A second Ctrl-C: M112 sent.
    Emergency,
    /// Ctrl-C while connecting.
    Interrupted,
}

/// A stop with a message naming the file line, and where to resume.
#[derive(Clone, Debug, PartialEq)]
pub struct SendError {
    pub kind: ErrorKind,
    pub message: String,
    pub resume: Option<ResumeHint>,
    pub stats: Stats,
}

impl std::fmt::Display for SendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)?;
        if let Some(r) = &self.resume {
            write!(f, "\nresume with --from-line {}", r.line)?;
            if let Some(u) = r.sent_until
                && u >= r.line
            {
                write!(
                    f,
                    " (lines {} to {u} were sent but not confirmed: check whether they ran)",
                    r.line
                )?;
            }
        }
        Ok(())
    }
}

/// Counters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub transmissions: usize,
    pub resend_requests: usize,
    pub timeouts: usize,
    pub stray_oks: usize,
    pub unknown_commands: usize,
    /// Job lines that ran unchecked and were replaced by `M105` under their number: (index,
    /// original text).
    pub replaced: Vec<(usize, String)>,
    pub advanced_ok: bool,
    pub elapsed: Duration,
}

/// How a run ended without error.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Every line confirmed.
    Completed,
    /// Ctrl-C: the stop sequence ran; resume from this file line (None: nothing was left).
    Stopped { resume_line: Option<usize> },
}

/// Result of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub outcome: Outcome,
    pub stats: Stats,
    pub warnings: Vec<String>,
}

/// What the host reports while it works.
#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    Connected {
        advanced_ok: bool,
    },
    /// File commands confirmed so far, of total; the file line and layer of the last one.
    Progress {
        done: usize,
        total: usize,
        file_line: usize,
        layer: Option<i64>,
    },
    Temps(Temps),
    /// Something worth telling the user.
    Notice(String),
}

/// Receives [`Event`]s.
pub trait Observer {
    fn event(&mut self, _e: &Event) {}
}

/// An observer that ignores everything.
pub struct Quiet;
impl Observer for Quiet {}

#[derive(Clone, Debug, PartialEq)]
enum Recovery {
    Idle,
    /// Re-sent the newest line to learn where the firmware is; `target` is the suspicious
    /// request, `reset` whether it pointed below the numbering base.
    Poke {
        target: usize,
        reset: bool,
    },
    /// Asked M114 to find out whether line `r` ran.
    Locate {
        r: usize,
        seen_position: bool,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Streaming,
    Draining,
    Stopping,
}

/// The host. Create with [`Host::new`], then [`Host::run`].
pub struct Host<'a, T: Transport> {
    link: T,
    clock: &'a dyn Clock,
    cfg: HostConfig,
    reader: LineReader,
    base: i64,
    advanced: bool,
    busy_seen: bool,
    // protocol state over job lines
    next: usize,
    high: usize,
    okd: usize,
    floor: usize,
    retries: Vec<u32>,
    /// prefix sums of wire lengths
    lens: Vec<usize>,
    ignore: Option<(usize, usize)>,
    recovery: Recovery,
    suspect: bool,
    swallow_ok: usize,
    probes: usize,
    /// The number of a request below the numbering base not yet confirmed by a second one.
    reset_suspect: Option<i64>,
    last_activity: Duration,
    timeouts_in_row: u32,
    limit: usize,
    phase: Phase,
    g5_unknown: bool,
    unknown_g5_seen: usize,
    stats: Stats,
    warnings: Vec<String>,
    reported_done: usize,
    started: Duration,
    resume_after_stop: Option<usize>,
    reconnect: bool,
    /// number of file lines among the first i job lines
    file_prefix: Vec<usize>,
    pokes: u32,
    inconclusive: u32,
    /// A protocol `Error:... Last Line: n` came and its `Resend:` has not (yet) been read.
    error_unanswered: bool,
    /// The firmware follows every `Resend:` with a bare `ok` (Marlin 1.1, Prusa): learnt at the
    /// handshake, where nothing else can explain an `ok` right after the probe's `Resend:`.
    ok_after_resend: bool,
    /// The last line read was one the firmware follows with an `ok` that confirms no job line:
    /// a `Resend:` (when `ok_after_resend`), or the `Unknown command` a job line garbled in
    /// its `N` turned into. A bare `ok` now is that tail.
    tail_ok_due: bool,
    /// Lines read during the handshake after it was done, handled first when streaming starts.
    pending: Vec<String>,
    /// The `Last Line: n` of the `Error:` just read: the `Resend:` that follows asks for n + 1.
    error_last_line: Option<i64>,
    /// Lines confirmed since the last sign of a corrupted or lost line (see
    /// [`HostConfig::window_after`]).
    clean: usize,
}

/// True when `cmd`, the command of an `Unknown command` answer, is the line `N<n> <text>` with
/// its `N` garbled into another letter (Marlin echoes the whole line up to the `*`).
fn garbled_numbered(cmd: &str, n: i64, text: &str) -> bool {
    cmd.strip_suffix(text)
        .map(|p| p.trim_end())
        .and_then(|p| p.strip_prefix(|c: char| c != 'N' && c != 'n'))
        .is_some_and(|digits| digits == n.to_string())
}

fn pos_close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.0051
}

impl<'a, T: Transport> Host<'a, T> {
    pub fn new(link: T, clock: &'a dyn Clock, cfg: HostConfig) -> Host<'a, T> {
        Host {
            link,
            clock,
            cfg,
            reader: LineReader::new(),
            base: 0,
            advanced: false,
            busy_seen: false,
            next: 0,
            high: 0,
            okd: 0,
            floor: 0,
            retries: Vec::new(),
            lens: Vec::new(),
            ignore: None,
            recovery: Recovery::Idle,
            suspect: false,
            swallow_ok: 0,
            probes: 0,
            reset_suspect: None,
            last_activity: Duration::ZERO,
            timeouts_in_row: 0,
            limit: 0,
            phase: Phase::Streaming,
            g5_unknown: false,
            unknown_g5_seen: 0,
            stats: Stats::default(),
            warnings: Vec::new(),
            reported_done: 0,
            started: Duration::ZERO,
            resume_after_stop: None,
            reconnect: false,
            file_prefix: Vec::new(),
            pokes: 0,
            inconclusive: 0,
            error_unanswered: false,
            ok_after_resend: false,
            tail_ok_due: false,
            pending: Vec::new(),
            error_last_line: None,
            clean: 0,
        }
    }

    /// Give the transport back (for tests that inspect the emulator).
    pub fn into_link(self) -> T {
        self.link
    }

    pub fn link_mut(&mut self) -> &mut T {
        &mut self.link
    }

    fn confirmed(&self) -> usize {
        self.okd.max(self.floor)
    }

    fn fail(&self, job: &Job, kind: ErrorKind, what: String) -> SendError {
        // A `Resend:` proves that the firmware received the lines before it, an `ok` that it ran
        // them. A reset loses what was received but not yet run (its queue), so after a reset
        // only the lines it answered `ok` for count.
        let c = if kind == ErrorKind::Reset {
            self.okd
        } else {
            self.confirmed()
        }
        .min(job.lines.len());
        let line = job.file_line_from(c);
        let where_ = match line {
            Some(l) => format!("{}:{l}: ", job.name),
            None => format!("{}: ", job.name),
        };
        let sent_until = job.lines[c..self.high.max(c).min(job.lines.len())]
            .iter()
            .rev()
            .find_map(|l| l.file_line);
        let mut stats = self.stats.clone();
        stats.elapsed = self.clock.now().saturating_sub(self.started);
        SendError {
            kind,
            message: format!("{where_}{what}"),
            resume: line.map(|l| ResumeHint {
                line: l,
                sent_until,
            }),
            stats,
        }
    }

    fn write(&mut self, job: &Job, data: &[u8]) -> Result<(), SendError> {
        if self.cfg.trace {
            eprintln!(
                "{:>10.3} > {}",
                self.clock.now().as_secs_f64(),
                String::from_utf8_lossy(data).trim_end()
            );
        }
        self.link.write_all(data).map_err(|e| {
            self.fail(
                job,
                ErrorKind::Link,
                format!("the serial link failed: {e}; the printer may still run the lines it had"),
            )
        })
    }

    fn read_lines(&mut self, job: &Job, timeout: Duration) -> Result<Vec<String>, SendError> {
        let mut buf = [0u8; 4096];
        let n = self.link.read(&mut buf, timeout).map_err(|e| {
            self.fail(
                job,
                ErrorKind::Link,
                format!("the serial link failed: {e}; the printer may still run the lines it had"),
            )
        })?;
        let mut lines = Vec::new();
        self.reader.feed(&buf[..n], &mut lines);
        if self.cfg.trace {
            for l in &lines {
                eprintln!("{:>10.3} < {l}", self.clock.now().as_secs_f64());
            }
        }
        Ok(lines)
    }

    /// Handshake: `N<base> M110 N<base>` until an `ok`, then check that the numbering took:
    /// the probe `N<base> M105` must be refused with `Resend: <base+1>` (a firmware that ignores
    /// line numbers runs it and answers `ok T:`). Anything else sends M110 again.
    fn connect(&mut self, job: &Job, stop: &dyn Fn() -> u32) -> Result<(), SendError> {
        let m110 = format!("{}\n", numbered(self.base, &format!("M110 N{}", self.base)));
        let probe = format!("{}\n", numbered(self.base, "M105"));
        let mut t0 = self.clock.now();
        let mut last_send = t0;
        let mut verifying = false;
        // the probe is sent twice when the first refusal shows no `ok` after it: that `ok`
        // may have been lost, and mistaking such firmware for one without it costs a line
        let mut probes_refused = 0;
        let mut heard: Vec<String> = Vec::new();
        self.write(job, m110.as_bytes())?;
        loop {
            if stop() > 0 {
                return Err(self.fail(
                    job,
                    ErrorKind::Interrupted,
                    "interrupted while connecting; nothing was sent".into(),
                ));
            }
            let now = self.clock.now();
            if now.saturating_sub(t0) > self.cfg.connect_timeout {
                let seen = if heard.is_empty() {
                    "nothing at all".to_string()
                } else {
                    format!("only {:?}", heard)
                };
                return Err(SendError {
                    kind: ErrorKind::Connect,
                    message: format!(
                        "{}: the printer did not answer M110 within {:.0} s (it sent {seen}); \
                         check the port, the baud rate and that the printer is on. Nothing was sent.",
                        job.name,
                        self.cfg.connect_timeout.as_secs_f64()
                    ),
                    resume: None,
                    stats: self.stats.clone(),
                });
            }
            let wait = (last_send + self.cfg.connect_retry)
                .saturating_sub(now)
                .min(Duration::from_millis(100))
                .max(Duration::from_millis(1));
            let mut again = false;
            let lines = self.read_lines(job, wait)?;
            for (k, l) in lines.iter().enumerate() {
                if heard.len() < 5 {
                    heard.push(l.chars().take(40).collect());
                }
                match parse(l) {
                    Reply::Ok { n, p, b, temps } => {
                        if n.is_some() || p.is_some() || b.is_some() {
                            self.advanced = true;
                        }
                        if verifying && temps.is_some() {
                            return Ok(()); // the probe ran: no line-number checking
                        }
                        if !verifying && temps.is_none() {
                            verifying = true;
                            self.write(job, probe.as_bytes())?;
                            last_send = self.clock.now();
                        }
                    }
                    Reply::Resend(m) => {
                        if verifying && m == self.base + 1 {
                            if probes_refused == 0 {
                                self.ok_after_resend = false;
                                self.pending.clear();
                            }
                            probes_refused += 1;
                            self.learn_ok_after_resend(job, &lines[k + 1..])?;
                            if self.ok_after_resend || probes_refused >= 2 {
                                return Ok(());
                            }
                            self.write(job, probe.as_bytes())?;
                            last_send = self.clock.now();
                            break;
                        }
                        again = true;
                    }
                    Reply::Start => again = true,
                    Reply::Busy => {
                        // alive and working on something: wait for it
                        t0 = self.clock.now();
                        last_send = t0;
                    }
                    _ => {}
                }
            }
            let now = self.clock.now();
            if again || now.saturating_sub(last_send) >= self.cfg.connect_retry {
                verifying = false;
                self.write(job, m110.as_bytes())?;
                last_send = now;
            }
        }
    }

    /// The probe was refused with `Resend:` and nothing else is in flight: a bare `ok` right
    /// after it is the one some firmware add to every `Resend:` (then every later `Resend:`
    /// carries one that confirms no line). `rest` is what followed in the same read; without
    /// it, wait briefly for the next line (50 ms: both come in one write, and USB-serial
    /// adapters deliver within their 16 ms latency timer). Lines that are not that `ok` are kept
    /// for streaming.
    fn learn_ok_after_resend(&mut self, job: &Job, rest: &[String]) -> Result<(), SendError> {
        let mut rest = rest.to_vec();
        let deadline = self.clock.now() + Duration::from_millis(50);
        while rest.is_empty() {
            let now = self.clock.now();
            if now >= deadline {
                break;
            }
            rest = self.read_lines(job, deadline.saturating_sub(now))?;
        }
        let bare_ok = |l: &String| {
            matches!(
                parse(l),
                Reply::Ok {
                    n: None,
                    temps: None,
                    ..
                }
            )
        };
        let tail = rest.first().is_some_and(bare_ok);
        self.ok_after_resend |= tail;
        self.pending.extend(rest.split_off(usize::from(tail)));
        Ok(())
    }

    fn bytes_between(&self, from: usize, to_inclusive: usize) -> usize {
        self.lens[to_inclusive + 1] - self.lens[from]
    }

    fn rebuild_lens(&mut self, job: &Job) {
        self.lens.clear();
        self.lens.push(0);
        self.file_prefix.clear();
        self.file_prefix.push(0);
        let mut acc = 0;
        let mut files = 0;
        for i in 0..job.lines.len() {
            acc += job.wire(i).len();
            self.lens.push(acc);
            files += usize::from(job.lines[i].origin == Origin::File);
            self.file_prefix.push(files);
        }
        self.retries.resize(job.lines.len(), 0);
    }

    fn can_send(&self) -> bool {
        if self.recovery != Recovery::Idle || self.next >= self.limit {
            return false;
        }
        let c = self.confirmed();
        let in_flight = self.next.saturating_sub(c);
        // The window opens only on a link that has shown itself clean (see
        // [`HostConfig::window_after`]).
        let trusted = self.clean >= self.cfg.window_after;
        let window = if self.advanced && trusted {
            self.cfg.window.max(1)
        } else {
            1
        };
        if in_flight >= window {
            return false;
        }
        in_flight == 0 || self.bytes_between(c, self.next) <= self.cfg.rx_budget
    }

    fn transmit(&mut self, job: &Job, i: usize) -> Result<(), SendError> {
        self.retries[i] += 1;
        if self.retries[i] > self.cfg.max_retries {
            let what = format!(
                "line {} was sent {} times without being accepted (checksum or line errors): \
                 the link is too noisy; check the cable and the baud rate",
                job.n_of(i),
                self.cfg.max_retries
            );
            return Err(self.fail(job, ErrorKind::Retries, what));
        }
        let w = job.wire(i);
        self.write(job, w.as_bytes())?;
        self.stats.transmissions += 1;
        Ok(())
    }

    fn report_progress(&mut self, job: &Job, obs: &mut dyn Observer) {
        let c = self.confirmed().min(job.lines.len());
        if c == self.reported_done {
            return;
        }
        self.reported_done = c;
        let done = self.file_prefix[c];
        if let Some(l) = job.lines[..c]
            .iter()
            .rev()
            .find(|l| l.origin == Origin::File)
        {
            obs.event(&Event::Progress {
                done,
                total: job.file_commands,
                file_line: l.file_line.unwrap_or(0),
                layer: l.layer,
            });
        }
    }

    fn notice(&mut self, obs: &mut dyn Observer, s: String) {
        obs.event(&Event::Notice(s.clone()));
        if self.warnings.len() < 100 {
            self.warnings.push(s);
        }
    }

    /// Stream `job`. `stop` returns the number of stop requests (Ctrl-C presses) so far.
    pub fn run(
        &mut self,
        job: &mut Job,
        stop: &dyn Fn() -> u32,
        obs: &mut dyn Observer,
    ) -> Result<Summary, SendError> {
        self.started = self.clock.now();
        self.base = job.line_base;
        self.rebuild_lens(job);
        self.connect(job, stop)?;
        self.stats.advanced_ok = self.advanced;
        obs.event(&Event::Connected {
            advanced_ok: self.advanced,
        });
        let probing = job.lines.first().map(|l| l.origin) == Some(Origin::G5Probe);
        self.limit = if probing { 1 } else { job.lines.len() };
        self.last_activity = self.clock.now();
        loop {
            // Stop requests.
            let s = stop();
            if s >= 2 {
                let _ = self.link.write_all(b"M112\n");
                return Err(self.fail(
                    job,
                    ErrorKind::Emergency,
                    "second Ctrl-C: emergency stop (M112) sent; the printer is halted and has \
                     lost its position: home it before resuming"
                        .into(),
                ));
            }
            if s >= 1 && self.phase == Phase::Streaming {
                self.phase = Phase::Draining;
                self.limit = self.high;
                self.notice(
                    obs,
                    "stopping: waiting for the printer to confirm the lines it has".into(),
                );
            }
            // Progress of phases.
            let c = self.confirmed();
            if probing && self.limit == 1 && c >= 1 && self.phase == Phase::Streaming {
                if self.g5_unknown && !self.cfg.force_g5 {
                    return Err(SendError {
                        kind: ErrorKind::G5Unsupported,
                        message: format!(
                            "{}: the file has {} G5 (cubic Bezier) moves but this printer does not \
                             run G5: Marlin answered `Unknown command` to a parameterless G5, which \
                             means BEZIER_CURVE_SUPPORT is off and every G5 move would be silently \
                             skipped. Slice with the `arcs` dialect (curves as G2/G3 arcs, which \
                             every Marlin runs), or enable BEZIER_CURVE_SUPPORT in the firmware, or \
                             pass --force to send anyway. Nothing from the file was sent.",
                            job.name, job.g5_count
                        ),
                        resume: None,
                        stats: self.stats.clone(),
                    });
                }
                self.limit = job.lines.len();
            }
            if c >= job.lines.len() && self.high >= job.lines.len() {
                match self.phase {
                    Phase::Streaming => {
                        self.report_progress(job, obs);
                        return Ok(self.summary(Outcome::Completed));
                    }
                    Phase::Stopping => {
                        let resume_line = self.resume_after_stop;
                        return Ok(self.summary(Outcome::Stopped { resume_line }));
                    }
                    Phase::Draining => {}
                }
            }
            if self.phase == Phase::Draining && c >= self.limit && self.recovery == Recovery::Idle {
                let upto = self.limit;
                self.resume_after_stop = job.file_line_from(upto);
                job.truncate_and_stop(upto);
                self.rebuild_lens(job);
                self.phase = Phase::Stopping;
                self.limit = job.lines.len();
                self.notice(obs, "sending the stop sequence".into());
                continue;
            }
            if self.reconnect && self.high == 0 {
                self.reconnect = false;
                self.connect(job, stop)?;
            }
            // Send what flow control allows.
            self.next = self.next.max(self.confirmed().min(self.high));
            while self.can_send() {
                let i = self.next;
                self.transmit(job, i)?;
                self.next = i + 1;
                self.high = self.high.max(self.next);
            }
            // Read.
            let wait = Duration::from_millis(100);
            let mut lines = std::mem::take(&mut self.pending);
            lines.extend(self.read_lines(job, wait)?);
            for l in lines {
                self.handle(job, &l, obs)?;
            }
            self.report_progress(job, obs);
            // Timeouts.
            let outstanding =
                self.high > self.confirmed() || self.recovery != Recovery::Idle || self.probes > 0;
            if outstanding {
                let limit = if self.busy_seen {
                    self.cfg.busy_timeout
                } else {
                    self.cfg.timeout
                };
                let now = self.clock.now();
                if now.saturating_sub(self.last_activity) > limit {
                    self.on_timeout(job, obs)?;
                }
            } else {
                self.last_activity = self.clock.now();
            }
        }
    }

    fn summary(&self, outcome: Outcome) -> Summary {
        let mut stats = self.stats.clone();
        stats.elapsed = self.clock.now().saturating_sub(self.started);
        Summary {
            outcome,
            stats,
            warnings: self.warnings.clone(),
        }
    }

    fn on_timeout(&mut self, job: &Job, obs: &mut dyn Observer) -> Result<(), SendError> {
        self.stats.timeouts += 1;
        self.noisy();
        self.timeouts_in_row += 1;
        if self.timeouts_in_row > self.cfg.max_timeouts {
            let what = format!(
                "the printer stopped answering: no reply to {} probes (M105) after waiting {:.0} s \
                 each",
                self.cfg.max_timeouts,
                if self.busy_seen {
                    self.cfg.busy_timeout
                } else {
                    self.cfg.timeout
                }
                .as_secs_f64()
            );
            return Err(self.fail(job, ErrorKind::NoAnswer, what));
        }
        let c = self.confirmed().min(job.lines.len().saturating_sub(1));
        let at = job
            .lines
            .get(c)
            .and_then(|l| l.file_line)
            .map(|l| format!(" at file line {l}"))
            .unwrap_or_default();
        self.notice(
            obs,
            format!("no answer from the printer{at}: probing with M105"),
        );
        self.ignore = None;
        match self.recovery.clone() {
            Recovery::Idle => {
                // `M105` under the handshake's number: Marlin refuses it (not last line + 1)
                // and answers with `Resend:`, which states exactly what it has; it never runs,
                // and a flipped bit cannot turn it into another command. A firmware that
                // ignores line numbers runs it and answers `ok T:`.
                self.probes = (self.probes + 1).min(8);
                let probe = format!("{}\n", numbered(self.base, "M105"));
                self.write(job, probe.as_bytes())?;
            }
            Recovery::Poke { .. } => self.poke(job)?,
            Recovery::Locate { .. } => self.write(job, b"M114\n")?,
        }
        self.last_activity = self.clock.now();
        Ok(())
    }

    /// The printer answered a probe: send the unconfirmed lines again.
    fn probe_answered(&mut self, job: &Job) -> Result<(), SendError> {
        match self.recovery.clone() {
            Recovery::Idle => {
                self.next = self.confirmed().min(self.high);
                self.ignore = None;
            }
            Recovery::Poke { .. } => self.poke(job)?,
            Recovery::Locate { .. } => {
                self.write(job, b"M114\n")?;
            }
        }
        Ok(())
    }

    fn activity(&mut self) {
        self.last_activity = self.clock.now();
    }

    /// A line was corrupted or lost on the way (the firmware refused one, asked for one, ran
    /// one unchecked, or went silent): back to one line in flight.
    fn noisy(&mut self) {
        self.clean = 0;
    }

    fn progress_made(&mut self, before: usize) {
        if self.confirmed() > before {
            self.clean += self.confirmed() - before;
            self.timeouts_in_row = 0;
            self.reset_suspect = None;
            self.pokes = 0;
            self.inconclusive = 0;
        }
    }

    /// Ask the firmware where it is in the numbering, without any risk: `M105` under the
    /// handshake's number, which Marlin refuses (it is never last line + 1) with a `Resend:`.
    fn poke(&mut self, job: &Job) -> Result<(), SendError> {
        self.pokes += 1;
        if self.pokes > self.cfg.max_retries {
            return Err(self.fail(
                job,
                ErrorKind::Retries,
                format!(
                    "the printer's answers about which line it needs keep contradicting each \
                     other ({} checks): the link is too noisy; check the cable and the baud rate",
                    self.cfg.max_retries
                ),
            ));
        }
        let probe = format!("{}\n", numbered(self.base, "M105"));
        self.write(job, probe.as_bytes())
    }

    fn handle(
        &mut self,
        job: &mut Job,
        line: &str,
        obs: &mut dyn Observer,
    ) -> Result<(), SendError> {
        let before = self.confirmed();
        let r = parse(line);
        let tail_ok_due = std::mem::take(&mut self.tail_ok_due);
        let error_last_line = std::mem::take(&mut self.error_last_line);
        match r {
            Reply::Ok {
                n: None,
                temps: None,
                ..
            } if tail_ok_due => {
                // the tail of the line before (a `Resend:` from firmware that add an `ok` to
                // it, or an `Unknown command` that was a garbled line): it confirms no line
                self.activity();
                self.stats.stray_oks += 1;
            }
            Reply::Ok { n, temps, .. } => {
                self.activity();
                if let Some(t) = temps {
                    obs.event(&Event::Temps(t));
                }
                let after_lost_resend = std::mem::take(&mut self.error_unanswered)
                    && !self.advanced
                    && n.is_none()
                    && temps.is_none();
                if after_lost_resend
                    && matches!(self.recovery, Recovery::Idle | Recovery::Poke { .. })
                {
                    // Marlin answers a refused line with `Error:`, `Resend:` and, in some
                    // versions, `ok`. The `Resend:` was lost or garbled, so this bare `ok` may be
                    // the one that follows it rather than one for the line in flight: counting
                    // it could confirm a line that never ran. Ask where the firmware is instead
                    // (a dropped `ok` costs nothing: the answer says what it has).
                    self.stats.stray_oks += 1;
                    if let Recovery::Idle = self.recovery {
                        self.recovery = Recovery::Poke {
                            target: usize::MAX,
                            reset: false,
                        };
                    }
                    self.poke(job)?;
                } else {
                    self.on_ok(job, n, temps.is_some())?;
                }
            }
            Reply::Resend(m) => {
                self.activity();
                self.error_unanswered = false;
                self.tail_ok_due = self.ok_after_resend;
                self.noisy();
                self.stats.resend_requests += 1;
                // Marlin prints `Error:... Last Line: n` and then `Resend: n+1`: when the two
                // disagree one of them arrived garbled
                let agrees = error_last_line.is_none_or(|l| l + 1 == m);
                self.on_resend(job, m, agrees, obs)?;
            }
            Reply::Error { text, fatal } => {
                self.activity();
                if fatal {
                    return Err(self.fail(
                        job,
                        ErrorKind::Halted,
                        format!("the printer reported `{text}` and has stopped"),
                    ));
                }
                if let Some(i) = text.find("Last Line:") {
                    self.noisy();
                    self.error_unanswered = true;
                    self.error_last_line = text[i + "Last Line:".len()..].trim().parse().ok();
                } else if text.contains("Last Line") {
                    self.noisy();
                    self.error_unanswered = true;
                } else {
                    self.notice(obs, format!("printer: {text}"));
                }
            }
            Reply::Busy => {
                self.activity();
                self.busy_seen = true;
            }
            Reply::Start => {
                if self.high == 0 {
                    self.reconnect = true;
                } else {
                    return Err(self.fail(
                        job,
                        ErrorKind::Reset,
                        "the printer restarted while printing (it printed `start`): its queue, \
                         position and heaters are lost; nothing more was sent"
                            .into(),
                    ));
                }
            }
            Reply::Wait => {
                self.activity();
                if self.high > self.confirmed() && self.recovery == Recovery::Idle {
                    self.next = self.confirmed().min(self.high);
                }
            }
            Reply::Temperature { temps, waiting } => {
                obs.event(&Event::Temps(temps));
                let c = self.confirmed();
                let heat_wait_in_flight =
                    c < self.high && job.lines.get(c).is_some_and(|l| l.heat_wait);
                if waiting || heat_wait_in_flight {
                    self.activity();
                }
            }
            Reply::Unknown(cmd) => {
                self.activity();
                if let Some(i) = self.garbled_in_flight(job, &cmd) {
                    // A job line whose `N` was garbled into another letter: the firmware took it
                    // as an unnumbered command it does not know, so it ran nothing and its line
                    // counter did not move. The `ok` after this confirms nothing; the line is
                    // still wanted (one line in flight: send it again now; with a window the
                    // firmware asks for it, refusing the lines after it).
                    self.tail_ok_due = true;
                    self.noisy();
                    if !self.advanced && self.recovery == Recovery::Idle && i >= self.confirmed() {
                        self.next = i;
                    }
                    return Ok(());
                }
                if garbled_numbered(&cmd, self.base, "M105") {
                    // our probe, its `N` garbled: nothing ran and nothing moved; the `ok` after
                    // this confirms nothing (the next silence probes again)
                    self.tail_ok_due = true;
                    self.noisy();
                    return Ok(());
                }
                self.stats.unknown_commands += 1;
                let g5 = command_code(&cmd) == Some(('G', 5));
                let c = self.confirmed();
                let probe_in_flight = job.lines.first().map(|l| l.origin) == Some(Origin::G5Probe)
                    && c == 0
                    && self.high >= 1;
                if g5 && probe_in_flight {
                    self.g5_unknown = true;
                } else if g5 {
                    self.unknown_g5_seen += 1;
                    if self.unknown_g5_seen == 1 {
                        self.notice(
                            obs,
                            "the printer does not know G5: it skips every Bezier move (sent \
                             because of --force)"
                                .into(),
                        );
                    }
                } else if self.stats.unknown_commands <= 20 {
                    self.notice(
                        obs,
                        format!("the printer does not know `{cmd}` and skipped it"),
                    );
                }
            }
            Reply::Position(p) => {
                self.activity();
                if let Recovery::Locate {
                    r,
                    seen_position: false,
                } = self.recovery.clone()
                {
                    self.recovery = Recovery::Locate {
                        r,
                        seen_position: true,
                    };
                    self.swallow_ok += 1;
                    self.decide(job, r, p, obs)?;
                }
            }
            Reply::Action(a) => {
                let a_l = a.to_ascii_lowercase();
                if a_l.starts_with("cancel") {
                    self.notice(obs, "the printer asked to cancel (//action:cancel)".into());
                    if self.phase == Phase::Streaming {
                        self.phase = Phase::Draining;
                        self.limit = self.high;
                    }
                } else {
                    self.notice(obs, format!("printer action: {a}"));
                }
            }
            Reply::Other(t) => {
                if let Some(msg) = t.strip_prefix("echo:") {
                    let msg = msg.trim();
                    if !msg.is_empty() && !msg.starts_with("busy") {
                        self.activity();
                    }
                }
            }
        }
        self.progress_made(before);
        Ok(())
    }

    /// The in-flight job line that `cmd` (the text of an `Unknown command` answer) is, with its
    /// leading `N` garbled into something else. Marlin echoes what follows the line number
    /// skip, up to the `*`: for such a line that is the whole line with the broken letter.
    /// Any job line sent so far counts: a copy sent again of a line already confirmed (after a
    /// stale request) can arrive garbled too, and its `ok` confirms nothing either.
    fn garbled_in_flight(&self, job: &Job, cmd: &str) -> Option<usize> {
        let mut chars = cmd.chars();
        chars.next()?;
        let digits: String = chars.take_while(|c| c.is_ascii_digit()).collect();
        let i = usize::try_from(digits.parse::<i64>().ok()? - self.base - 1).ok()?;
        (i < self.high.min(job.lines.len())
            && garbled_numbered(cmd, job.n_of(i), &job.lines[i].text))
        .then_some(i)
    }

    fn on_ok(&mut self, job: &Job, n: Option<i64>, temps: bool) -> Result<(), SendError> {
        let next_is_m105 = |okd: usize| {
            job.lines
                .get(okd)
                .is_some_and(|l| command_code(&l.text) == Some(('M', 105)))
        };
        if temps {
            // An M105 answer ("ok T:..."): it carries no line number even with ADVANCED_OK.
            if self.okd < self.next && next_is_m105(self.okd) {
                self.okd += 1;
                if self.advanced {
                    self.floor = self.floor.max(self.okd);
                }
            } else if self.probes > 0 {
                self.probes -= 1;
                self.probe_answered(job)?;
            } else {
                self.stats.stray_oks += 1;
            }
            return Ok(());
        }
        if self.swallow_ok > 0 && n.is_none() {
            // the answer to M114 (its position line, then ok)
            self.swallow_ok -= 1;
            return Ok(());
        }
        if self.advanced {
            match n {
                Some(n) => {
                    let count = n - self.base;
                    // M105 answers `ok T:` without a number: an `ok N` for an M105 line is garbled
                    let m105 = count >= 1 && next_is_m105((count - 1) as usize);
                    if count >= 1 && (count as u64) <= self.next as u64 && !m105 {
                        let count = count as usize;
                        self.okd = self.okd.max(count);
                        self.floor = self.floor.max(count);
                        if let Recovery::Poke { .. } = self.recovery
                            && self.confirmed() >= self.high
                        {
                            self.recovery = Recovery::Idle;
                        }
                    } else if count != 0 {
                        self.stats.stray_oks += 1;
                    }
                }
                None => {
                    // An ok for a line that did not start with N: nobody sent one. The firmware
                    // may have run a garbled line unchecked.
                    self.stats.stray_oks += 1;
                    self.suspect = true;
                    self.noisy();
                }
            }
            return Ok(());
        }
        if let Recovery::Locate {
            seen_position: false,
            ..
        } = self.recovery
        {
            // The line in flight was refused (that is why its position is being checked), so no
            // job line is owed an `ok`: this is M114's, which arrived garbled (a one-bit neighbour
            // such as M110 or M115 ran instead) or whose position line was lost. M114 is asked
            // again on the next silence.
            self.stats.stray_oks += 1;
            return Ok(());
        }
        // (During a poke a plain ok may be owed for an earlier line: only a Resend ends it.)
        // M105 answers `ok T:...`, never a bare `ok`: a bare one while M105 is the next line
        // to confirm is a stray (duplicated, or the `ok` some firmware add after `Resend`). So
        // the final M105 sentinel cannot be confirmed by a stray.
        if self.okd < self.next && !next_is_m105(self.okd) {
            self.okd += 1;
        } else {
            self.stats.stray_oks += 1;
        }
        Ok(())
    }

    fn on_resend(
        &mut self,
        job: &Job,
        m: i64,
        agrees: bool,
        obs: &mut dyn Observer,
    ) -> Result<(), SendError> {
        let count = m - self.base - 1; // index of the requested line
        if count < 0 && !agrees {
            // below the numbering, and its `Error:` says otherwise: garbled, no sign of a reset;
            // ask again
            self.recovery = Recovery::Poke {
                target: 0,
                reset: true,
            };
            return self.poke(job);
        }
        if count < 0 {
            // Below the numbering: the firmware forgot our M110. Reset, or a garbled number (or
            // a stray request for a recent line, early in the job). A restarted firmware asks
            // for the same line every time (the one after its last, 0 after booting), so the
            // reset is declared only when the answer to a probe repeats the same number: two
            // garbled or stray requests do not agree.
            if self.reset_suspect == Some(m)
                && matches!(self.recovery, Recovery::Poke { reset: true, .. })
            {
                return Err(self.fail(
                    job,
                    ErrorKind::Reset,
                    format!(
                        "the printer asks for line {m}, below this job's numbering (it starts at \
                         {}): it has restarted and lost its queue, position and heaters; nothing \
                         more was sent",
                        self.base + 1
                    ),
                ));
            }
            self.reset_suspect = Some(m);
            self.recovery = Recovery::Poke {
                target: 0,
                reset: true,
            };
            return self.poke(job);
        }
        let r = count as usize;
        if r > self.high {
            return Ok(()); // a line never sent: garbled
        }
        if let Recovery::Locate { .. } = self.recovery {
            return Ok(()); // answers to lines in flight before M114
        }
        if let Some((im, left)) = self.ignore
            && im == r
            && left > 0
        {
            self.ignore = Some((im, left - 1));
            return Ok(());
        }
        // A request is acted on at once only when a garbled one would do no harm: going back
        // to a line the firmware may already have (it refuses it again) that is harmless to run
        // twice. A request that claims everything sent was taken (r == high), that asks for a
        // line the firmware acknowledged (r < okd), or that leads to a position check, is first
        // confirmed by a second, independent answer: the one to re-sending the newest line.
        let confirmed =
            matches!(self.recovery, Recovery::Poke { target, reset: false } if target == r);
        self.recovery = Recovery::Idle;
        if confirmed {
            self.reset_suspect = None;
            if r == self.high {
                self.floor = self.high;
                self.okd = self.okd.min(self.high);
                return Ok(());
            }
            return self.send_again_from(job, r, obs);
        }
        // Lines after `r` in flight (a window): if this request is stale (it answers a probe
        // sent before them, or the firmware printed it unasked) or garbled, the firmware may
        // have taken them already; going back would send `r` again after lines that followed
        // it ran, where a copy garbled into `n` would run out of order, even a line harmless to
        // repeat at once. A genuine refusal is soon confirmed: the firmware refuses every line
        // after `r` in flight with the same request.
        let later_in_flight = r + 1 < self.high;
        let needs_confirmation = r == self.high || r < self.okd || later_in_flight;
        if needs_confirmation {
            self.recovery = Recovery::Poke {
                target: r,
                reset: false,
            };
            return self.poke(job);
        }
        self.reset_suspect = None;
        self.send_again_from(job, r, obs)
    }

    /// Go back to line `r`. A garbled copy of it may have run unchecked (see the module
    /// documentation): when running it twice is harmless just send it again, otherwise ask the
    /// printer's position first.
    fn send_again_from(
        &mut self,
        job: &Job,
        r: usize,
        obs: &mut dyn Observer,
    ) -> Result<(), SendError> {
        if job.lines[r].repeat_harmless {
            self.rewind(r);
            Ok(())
        } else {
            self.locate(job, r, obs)
        }
    }

    fn rewind(&mut self, r: usize) {
        self.floor = r;
        self.okd = self.okd.min(r);
        self.next = r;
        self.ignore = Some((r, self.high.saturating_sub(r + 1)));
        self.reset_suspect = None;
    }

    fn locate(&mut self, job: &Job, r: usize, obs: &mut dyn Observer) -> Result<(), SendError> {
        self.notice(
            obs,
            format!(
                "the printer asks again for line {}: checking its position (M114) to learn \
                 whether a garbled copy of it ran, since running it twice would not be harmless",
                job.n_of(r)
            ),
        );
        self.recovery = Recovery::Locate {
            r,
            seen_position: false,
        };
        self.write(job, b"M114\n")
    }

    fn decide(
        &mut self,
        job: &mut Job,
        r: usize,
        p: [f64; 4],
        obs: &mut dyn Observer,
    ) -> Result<(), SendError> {
        let before = if r == 0 {
            [None; 4]
        } else {
            job.lines[r - 1].pos_after
        };
        let after = job.lines[r].pos_after;
        let moves = (0..4).any(|k| match (before[k], after[k]) {
            (Some(b), Some(a)) => !pos_close(a, b),
            (None, None) => false,
            _ => true,
        });
        let ran = if !moves {
            // The position cannot tell (and the line is not harmless to repeat).
            None
        } else {
            let known = (0..4).all(|k| before[k].is_some() == after[k].is_some());
            let matches =
                |q: [Option<f64>; 4]| (0..4).all(|k| q[k].is_none_or(|v| pos_close(v, p[k])));
            match (known, matches(before), matches(after)) {
                (true, true, false) => Some(false),
                (true, false, true) => Some(true),
                _ => None,
            }
        };
        self.suspect = false;
        self.recovery = Recovery::Idle;
        match ran {
            Some(true) => {
                let was = std::mem::replace(&mut job.lines[r].text, "M105".to_string());
                self.rebuild_lens(job);
                self.stats.replaced.push((r, was));
                let fl = job.lines[r].file_line;
                self.notice(
                    obs,
                    format!(
                        "line {}{} ran unchecked (it arrived garbled without its line number); \
                         sending a harmless M105 under its number instead of running it twice",
                        job.n_of(r),
                        fl.map(|l| format!(" (file line {l})")).unwrap_or_default()
                    ),
                );
                self.rewind(r);
                self.ignore = None;
                Ok(())
            }
            Some(false) => {
                self.rewind(r);
                self.ignore = None;
                Ok(())
            }
            None => {
                // Neither before nor after the line: the request was stale (the firmware has
                // since gone further) or garbled. Ignore it; if the firmware really lacks the
                // line it will ask again. Stop only if that keeps happening, or if the position
                // can never tell (the line does not move).
                self.inconclusive += 1;
                if moves && self.inconclusive < 3 {
                    self.notice(
                        obs,
                        format!(
                            "the printer's position does not match line {}: ignoring that request",
                            job.n_of(r)
                        ),
                    );
                    return Ok(());
                }
                self.floor = r;
                self.okd = self.okd.min(r);
                Err(self.fail(
                    job,
                    ErrorKind::Ambiguous,
                    format!(
                        "the printer asks again for line {}, and its position (X{} Y{} Z{} E{}) \
                         does not tell whether a garbled copy of it ran: stopping rather than \
                         risk running it twice",
                        job.n_of(r),
                        p[0],
                        p[1],
                        p[2],
                        p[3]
                    ),
                ))
            }
        }
    }
}
