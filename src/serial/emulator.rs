//! A Marlin 2.1 model for tests and benchmarks: what a printer does with the bytes a host sends.
//!
//! The serial side re-implements the behaviour of Marlin/src/gcode/queue.cpp (read, not copied):
//! comments from `;`, backslash escapes, backspace, the 95-character line buffer; a line starting
//! with `N` must carry last line + 1 (checked first; `M110` lines are exempt) and an XOR checksum
//! after its last `*`; on an error it prints `Error:<reason>, Last Line: n`, throws away every byte
//! already received, and asks `Resend: n+1`; lines without `N` are queued unchecked. The command
//! buffer holds [`MarlinConfig::bufsize`] commands (4) including the one running, and serial input
//! is read only between commands, into a receive buffer of [`MarlinConfig::rx_capacity`] bytes
//! that drops what overflows (as an ATmega's does). The parser follows
//! Marlin/src/gcode/parser.cpp: it skips `N<digits>` (in either case when
//! GCODE_CASE_INSENSITIVE is on, the default), and cuts at the first `*`.
//!
//! Commands take time: [`MarlinConfig::exec_time`] each, moves go through a planner of
//! [`MarlinConfig::planner_blocks`] blocks when [`MarlinConfig::motion`] is on, M109/M190 heat at
//! [`MarlinConfig::heat_rate`] and then wait [`MarlinConfig::residency`] printing temperatures
//! every second, G28 takes [`MarlinConfig::home_time`]. A command running longer than
//! [`MarlinConfig::busy_interval`] prints `echo:busy: processing` at that interval.
//!
//! The model is driven by its owner: [`Marlin::receive`] bytes as they arrive, [`Marlin::advance`]
//! time, [`Marlin::take_output`] what it printed. [`Marlin::next_event`] says when it next needs
//! time to pass, so a simulation can jump. Every command it ran is in [`Marlin::executed`].

use std::collections::VecDeque;
use std::time::Duration;

/// Build options of the modelled firmware.
#[derive(Clone, Debug)]
pub struct MarlinConfig {
    /// ADVANCED_OK: `ok N<line> P<planner free> B<buffer free>`.
    pub advanced_ok: bool,
    /// BEZIER_CURVE_SUPPORT: G5 known. Off in Marlin's default configuration.
    pub bezier: bool,
    /// Older firmware (Marlin 1.1, Prusa MK3) follow `Resend:` with `ok`.
    pub ok_after_resend: bool,
    /// GCODE_CASE_INSENSITIVE (on by default in Marlin 2.1).
    pub case_insensitive: bool,
    /// BUFSIZE.
    pub bufsize: usize,
    /// Receive buffer, bytes (RX_BUFFER_SIZE 128 holds 127).
    pub rx_capacity: usize,
    /// Time to run any command.
    pub exec_time: Duration,
    /// From reset to `start`; bytes arriving meanwhile are lost (bootloader).
    pub boot_time: Duration,
    /// DEFAULT_KEEPALIVE_INTERVAL.
    pub busy_interval: Duration,
    /// Heating rate, °C/s (cooling is a quarter of it).
    pub heat_rate: f64,
    /// TEMP_RESIDENCY_TIME: time M109/M190 wait once the target is reached.
    pub residency: Duration,
    /// Time G28 / G29 take.
    pub home_time: Duration,
    /// Moves take their physical time through a planner (else they only take `exec_time`).
    pub motion: bool,
    /// BLOCK_BUFFER_SIZE.
    pub planner_blocks: usize,
    /// Default feed rate, mm/min.
    pub default_feed: f64,
    /// Ask for a line again with `rs n` (as some non-Marlin firmware do) instead of `Resend: n`.
    pub rs_resend: bool,
    /// Print `start` and the banner after booting. False models a native-USB board that was
    /// already running when the port was opened (no DTR reset, no banner): with `boot_time` zero
    /// it answers from the first byte and never says `start`.
    pub announce_start: bool,
}

impl Default for MarlinConfig {
    fn default() -> Self {
        MarlinConfig {
            advanced_ok: false,
            bezier: false,
            ok_after_resend: false,
            case_insensitive: true,
            bufsize: 4,
            rx_capacity: 127,
            exec_time: Duration::from_micros(150),
            boot_time: Duration::from_millis(1500),
            busy_interval: Duration::from_secs(2),
            heat_rate: 4.0,
            residency: Duration::from_secs(10),
            home_time: Duration::from_secs(5),
            motion: false,
            planner_blocks: 16,
            default_feed: 3000.0,
            rs_resend: false,
            announce_start: true,
        }
    }
}

/// One command the firmware ran.
#[derive(Clone, Debug, PartialEq)]
pub struct Executed {
    /// Its line number, when it came as a numbered line that passed the checks.
    pub n: Option<i64>,
    /// The command as the parser saw it (no line number, no checksum).
    pub text: String,
    /// When it completed.
    pub at: Duration,
    /// False when the firmware answered `Unknown command` (nothing happened).
    pub known: bool,
}

/// Counters of what happened on the firmware side.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MarlinStats {
    pub line_errors: usize,
    pub checksum_errors: usize,
    pub no_checksum_errors: usize,
    pub rx_overflow_bytes: usize,
    pub bytes_lost_booting: usize,
    pub resets: usize,
    /// Most commands held at once (queued plus the one running): at most `bufsize`, and 1 when
    /// the host keeps one line in flight.
    pub max_held: usize,
}

const MAX_CMD_SIZE: usize = 96;

#[derive(Clone, Copy, Debug, PartialEq)]
enum InState {
    Normal,
    Eol,
    Escape,
}

#[derive(Clone, Debug)]
struct Queued {
    line: Vec<u8>,
    n: Option<i64>,
}

#[derive(Clone, Debug)]
enum Work {
    /// Done at this time.
    Fixed(Duration),
    /// Ready at `ready`, then needs a free planner block; the block lasts `secs`.
    Move { ready: Duration, secs: f64 },
    /// Waits for the planner to empty, then lasts `then`.
    Drain { then: Duration },
    /// Heater wait, done at `done`.
    Heat {
        done: Duration,
        next_report: Duration,
    },
}

#[derive(Clone, Debug)]
struct Current {
    q: Queued,
    text: String,
    known: bool,
    work: Work,
    next_busy: Duration,
    /// Extra time injected by a fault: the command cannot finish before this.
    not_before: Duration,
    /// The command prints its own `ok` (M105).
    own_ok: bool,
}

#[derive(Clone, Copy, Debug)]
struct Heater {
    target: f64,
    temp: f64,
    since: Duration,
}

impl Heater {
    fn new() -> Heater {
        Heater {
            target: 0.0,
            temp: 22.0,
            since: Duration::ZERO,
        }
    }

    fn temp_at(&self, t: Duration, rate: f64) -> f64 {
        let dt = t.saturating_sub(self.since).as_secs_f64();
        let goal = self.target.max(22.0);
        if goal >= self.temp {
            (self.temp + rate * dt).min(goal)
        } else {
            (self.temp - rate / 4.0 * dt).max(goal)
        }
    }

    fn set(&mut self, target: f64, now: Duration, rate: f64) {
        self.temp = self.temp_at(now, rate);
        self.since = now;
        self.target = target;
    }

    /// When the temperature reaches the target.
    fn reach_time(&self, rate: f64) -> Duration {
        let goal = self.target.max(22.0);
        let d = (goal - self.temp).abs();
        let r = if goal >= self.temp { rate } else { rate / 4.0 };
        self.since + Duration::from_secs_f64(if r > 0.0 { d / r } else { 0.0 })
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Booting(Duration),
    Running,
    Halted,
}

/// The modelled printer.
#[derive(Clone, Debug)]
pub struct Marlin {
    cfg: MarlinConfig,
    now: Duration,
    phase: Phase,
    rx: VecDeque<u8>,
    line: Vec<u8>,
    in_state: InState,
    last_n: i64,
    queue: VecDeque<Queued>,
    current: Option<Current>,
    planner: VecDeque<Duration>,
    out: Vec<u8>,
    executed: Vec<Executed>,
    hotend: Heater,
    bed: Heater,
    pos: [f64; 4],
    rel: [bool; 4],
    feed: f64,
    autoreport: Option<(Duration, Duration)>,
    /// Fault: the k-th executed command (0-based) runs at least this long.
    slow_command: Option<(usize, Duration)>,
    started: usize,
    pub stats: MarlinStats,
}

/// C `strtol` on a 32-bit `long`: leading blanks, a sign, digits; 0 when there are none.
fn strtol(s: &[u8]) -> i64 {
    let mut i = 0;
    while i < s.len() && matches!(s[i], b' ' | b'\t' | b'\n' | b'\r' | 0x0b | 0x0c) {
        i += 1;
    }
    let mut neg = false;
    if i < s.len() && (s[i] == b'-' || s[i] == b'+') {
        neg = s[i] == b'-';
        i += 1;
    }
    let mut v: i64 = 0;
    while i < s.len() && s[i].is_ascii_digit() {
        v = (v * 10 + i64::from(s[i] - b'0')).min(i64::from(i32::MAX) + 1);
        i += 1;
    }
    let v = if neg { -v } else { v };
    v.clamp(i64::from(i32::MIN), i64::from(i32::MAX))
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn fmt2(v: f64) -> String {
    format!("{v:.2}")
}

impl Marlin {
    /// A printer that has just been powered: it boots for `boot_time`, then prints `start`.
    pub fn new(cfg: MarlinConfig) -> Marlin {
        let boot = cfg.boot_time;
        let feed = cfg.default_feed;
        Marlin {
            cfg,
            now: Duration::ZERO,
            phase: Phase::Booting(boot),
            rx: VecDeque::new(),
            line: Vec::new(),
            in_state: InState::Normal,
            last_n: 0,
            queue: VecDeque::new(),
            current: None,
            planner: VecDeque::new(),
            out: Vec::new(),
            executed: Vec::new(),
            hotend: Heater::new(),
            bed: Heater::new(),
            pos: [0.0; 4],
            rel: [false; 4],
            feed,
            autoreport: None,
            slow_command: None,
            started: 0,
            stats: MarlinStats::default(),
        }
    }

    pub fn config(&self) -> &MarlinConfig {
        &self.cfg
    }

    /// Every command run so far, in order (kept across resets).
    pub fn executed(&self) -> &[Executed] {
        &self.executed
    }

    /// The firmware's last accepted line number.
    pub fn last_line(&self) -> i64 {
        self.last_n
    }

    /// True once killed (M112, ...): it answers nothing more until reset.
    pub fn halted(&self) -> bool {
        self.phase == Phase::Halted
    }

    /// True while nothing is queued, running or planned.
    pub fn idle(&self) -> bool {
        self.current.is_none() && self.queue.is_empty() && self.planner.is_empty()
    }

    /// Logical X Y Z E (what M114 reports).
    pub fn position(&self) -> [f64; 4] {
        self.pos
    }

    /// Current time of the model.
    pub fn now(&self) -> Duration {
        self.now
    }

    /// Fault: the `index`-th command started from now on (0-based count of all commands started
    /// since power-up) takes at least `d`, printing `busy` meanwhile.
    pub fn slow_down_command(&mut self, index: usize, d: Duration) {
        self.slow_command = Some((index, d));
    }

    /// Number of commands started so far.
    pub fn commands_started(&self) -> usize {
        self.started
    }

    /// Fault: print a `Resend:` nobody asked for.
    pub fn spurious_resend(&mut self, back: i64) {
        if self.phase == Phase::Running {
            let n = (self.last_n + 1 - back).max(1);
            self.print(&format!("Resend: {n}"));
        }
    }

    /// Reset (DTR pulse, watchdog, brown-out): everything volatile is lost, it boots again.
    pub fn reset(&mut self) {
        self.stats.resets += 1;
        self.rx.clear();
        self.line.clear();
        self.in_state = InState::Normal;
        self.last_n = 0;
        self.queue.clear();
        self.current = None;
        self.planner.clear();
        self.out.clear();
        self.hotend = Heater::new();
        self.bed = Heater::new();
        self.pos = [0.0; 4];
        self.rel = [false; 4];
        self.feed = self.cfg.default_feed;
        self.autoreport = None;
        self.phase = Phase::Booting(self.now + self.cfg.boot_time);
    }

    /// Bytes arriving on the UART at the current time.
    pub fn receive(&mut self, bytes: &[u8]) {
        match self.phase {
            Phase::Booting(_) | Phase::Halted => self.stats.bytes_lost_booting += bytes.len(),
            Phase::Running => {
                for &b in bytes {
                    if self.rx.len() < self.cfg.rx_capacity {
                        self.rx.push_back(b);
                    } else {
                        self.stats.rx_overflow_bytes += 1;
                    }
                }
            }
        }
    }

    /// What the firmware printed since the last call.
    pub fn take_output(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.out)
    }

    /// True when printed bytes wait in [`Marlin::take_output`].
    pub fn has_output(&self) -> bool {
        !self.out.is_empty()
    }

    fn print(&mut self, s: &str) {
        if self.out.len() < 1 << 20 {
            self.out.extend_from_slice(s.as_bytes());
            self.out.push(b'\n');
        }
    }

    /// Let time run to `t`, doing everything due on the way.
    pub fn advance(&mut self, t: Duration) {
        self.step();
        while let Some(e) = self.next_event() {
            if e > t {
                break;
            }
            self.now = self.now.max(e);
            self.step();
        }
        self.now = self.now.max(t);
        self.step();
    }

    /// The next time something happens without new input, if any.
    pub fn next_event(&self) -> Option<Duration> {
        let mut best: Option<Duration> = None;
        let mut take = |t: Duration| {
            let t = t.max(self.now);
            best = Some(best.map_or(t, |b: Duration| b.min(t)));
        };
        match self.phase {
            Phase::Booting(until) => {
                take(until);
                return best;
            }
            Phase::Halted => return None,
            Phase::Running => {}
        }
        if let Some(&end) = self.planner.front() {
            take(end);
        }
        if let Some((_, next)) = self.autoreport {
            take(next);
        }
        if let Some(cur) = &self.current {
            match &cur.work {
                Work::Fixed(t) => take((*t).max(cur.not_before)),
                Work::Move { ready, .. } => {
                    if self.planner.len() < self.cfg.planner_blocks {
                        take((*ready).max(cur.not_before));
                    }
                }
                Work::Drain { .. } => {}
                Work::Heat { done, next_report } => {
                    take((*done).max(cur.not_before));
                    take(*next_report);
                }
            }
            if !matches!(cur.work, Work::Heat { .. }) {
                take(cur.next_busy);
            }
        } else if !self.queue.is_empty() || self.rx.iter().any(|&b| b == b'\n' || b == b'\r') {
            take(self.now);
        }
        best
    }

    fn step(&mut self) {
        for _ in 0..10_000 {
            if !self.step_once() {
                return;
            }
        }
    }

    /// One round of the firmware's main loop at `self.now`; true if anything changed.
    fn step_once(&mut self) -> bool {
        let now = self.now;
        match self.phase {
            Phase::Booting(until) if now >= until => {
                self.phase = Phase::Running;
                if self.cfg.announce_start {
                    self.print("start");
                    self.print("echo:Marlin 2.1 (nurbslice emulator)");
                    self.print("echo: Last Updated: emulated | Author: nurbslice");
                }
                return true;
            }
            Phase::Booting(_) | Phase::Halted => return false,
            Phase::Running => {}
        }
        let mut changed = false;
        while self.planner.front().is_some_and(|&end| end <= now) {
            self.planner.pop_front();
            changed = true;
        }
        if let Some((interval, next)) = self.autoreport
            && next <= now
        {
            let line = format!(" {}", self.temps_text());
            self.print(&line);
            self.autoreport = Some((interval, now + interval));
            changed = true;
        }
        if self.current.is_some() {
            changed |= self.work_on_current();
        }
        if self.current.is_none() {
            self.read_serial();
            self.stats.max_held = self.stats.max_held.max(self.queue.len());
            if let Some(q) = self.queue.pop_front() {
                self.start(q);
                changed = true;
            }
        }
        changed
    }

    fn work_on_current(&mut self) -> bool {
        let now = self.now;
        let rate = self.cfg.heat_rate;
        let planner_room = self.planner.len() < self.cfg.planner_blocks;
        let planner_empty = self.planner.is_empty();
        let residency = self.cfg.residency;
        let temps = self.temps_text();
        let Some(cur) = self.current.as_mut() else {
            return false;
        };
        let mut changed = false;
        let mut msgs: Vec<String> = Vec::new();
        let done = match &mut cur.work {
            Work::Fixed(t) => now >= *t && now >= cur.not_before,
            Work::Move { ready, secs } => {
                if now >= *ready && now >= cur.not_before && planner_room {
                    let start = self.planner.back().copied().unwrap_or(now).max(now);
                    self.planner
                        .push_back(start + Duration::from_secs_f64(secs.max(0.0)));
                    true
                } else {
                    false
                }
            }
            Work::Drain { then } => {
                if planner_empty {
                    cur.work = Work::Fixed(now + *then);
                    changed = true;
                }
                false
            }
            Work::Heat { done, next_report } => {
                if now >= *next_report {
                    let w = if now + residency >= *done {
                        format!("{}", done.saturating_sub(now).as_secs())
                    } else {
                        "?".to_string()
                    };
                    msgs.push(format!(" {temps} W:{w}"));
                    *next_report = now + Duration::from_secs(1);
                    changed = true;
                }
                now >= *done && now >= cur.not_before
            }
        };
        if !matches!(cur.work, Work::Heat { .. }) && !done && now >= cur.next_busy {
            msgs.push("echo:busy: processing".to_string());
            cur.next_busy = now + self.cfg.busy_interval;
            changed = true;
        }
        let _ = rate;
        for m in msgs {
            self.print(&m);
        }
        if done {
            self.finish();
            changed = true;
        }
        changed
    }

    fn finish(&mut self) {
        let Some(cur) = self.current.take() else {
            return;
        };
        self.executed.push(Executed {
            n: cur.q.n,
            text: cur.text.clone(),
            at: self.now,
            known: cur.known,
        });
        if !cur.own_ok {
            let mut ok = String::from("ok");
            if self.cfg.advanced_ok {
                let buf = &cur.q.line;
                if buf.first() == Some(&b'N') {
                    ok.push_str(" N");
                    for &c in buf[1..]
                        .iter()
                        .take_while(|c| c.is_ascii_digit() || **c == b'-' || **c == b'+')
                    {
                        ok.push(c as char);
                    }
                }
                let p = self
                    .cfg
                    .planner_blocks
                    .saturating_sub(self.planner.len().max(1));
                let b = self.cfg.bufsize.saturating_sub(self.queue.len() + 1);
                ok.push_str(&format!(" P{p} B{b}"));
            }
            self.print(&ok);
        }
    }

    fn temps_text(&self) -> String {
        let r = self.cfg.heat_rate;
        format!(
            "T:{} /{} B:{} /{} @:0 B@:0",
            fmt2(self.hotend.temp_at(self.now, r)),
            fmt2(self.hotend.target),
            fmt2(self.bed.temp_at(self.now, r)),
            fmt2(self.bed.target)
        )
    }

    /// Marlin's get_serial_commands(): take bytes while the buffer has room.
    fn read_serial(&mut self) {
        while self.queue.len() < self.cfg.bufsize {
            let Some(c) = self.rx.pop_front() else {
                return;
            };
            if c == b'\n' || c == b'\r' {
                self.in_state = InState::Normal;
                if self.line.is_empty() {
                    continue;
                }
                let buf = std::mem::take(&mut self.line);
                self.line_complete(buf);
            } else {
                self.stream_char(c);
            }
        }
    }

    fn stream_char(&mut self, c: u8) {
        match self.in_state {
            InState::Eol => return,
            InState::Escape => self.in_state = InState::Normal,
            InState::Normal => {
                if c == b'\\' {
                    self.in_state = InState::Escape;
                    return;
                }
                if c == b';' {
                    self.in_state = InState::Eol;
                    return;
                }
            }
        }
        if c == 0x08 {
            self.line.pop();
        } else {
            self.line.push(c);
            if self.line.len() >= MAX_CMD_SIZE - 1 {
                self.in_state = InState::Eol;
            }
        }
    }

    fn line_error(&mut self, msg: &str) {
        let last = self.last_n;
        self.print(&format!("Error:{msg}{last}"));
        self.rx.clear();
        if self.cfg.rs_resend {
            self.print(&format!("rs {}", last + 1));
        } else {
            self.print(&format!("Resend: {}", last + 1));
        }
        if self.cfg.ok_after_resend {
            self.print("ok");
        }
        self.line.clear();
    }

    fn line_complete(&mut self, mut buf: Vec<u8>) {
        if let Some(z) = buf.iter().position(|&b| b == 0) {
            buf.truncate(z); // C string
        }
        let skip = buf.iter().take_while(|&&b| b == b' ').count();
        let cmd = &buf[skip..];
        let mut numbered = None;
        if cmd.first() == Some(&b'N') {
            let m110 = find(cmd, b"M110").is_some();
            let mut npos = 0;
            if m110 && let Some(p) = cmd.get(4..).and_then(|r| r.iter().position(|&b| b == b'N')) {
                npos = 4 + p;
            }
            let n = strtol(&cmd[npos + 1..]);
            if n != self.last_n + 1 && !m110 {
                self.stats.line_errors += 1;
                self.line_error("Line Number is not Last Line Number+1, Last Line: ");
                return;
            }
            match cmd.iter().rposition(|&b| b == b'*') {
                Some(apos) => {
                    let cs = cmd[..apos].iter().fold(0u8, |a, b| a ^ b);
                    if strtol(&cmd[apos + 1..]) != i64::from(cs) {
                        self.stats.checksum_errors += 1;
                        self.line_error("checksum mismatch, Last Line: ");
                        return;
                    }
                }
                None => {
                    self.stats.no_checksum_errors += 1;
                    self.line_error("No Checksum with line number, Last Line: ");
                    return;
                }
            }
            self.last_n = n;
            numbered = Some(n);
        } else if cmd.len() >= 4 && cmd[0] == b'M' && &cmd[1..4] == b"112" {
            // Critical commands are handled as soon as they are read (no EMERGENCY_PARSER).
            self.kill();
            return;
        }
        self.queue.push_back(Queued {
            line: buf,
            n: numbered,
        });
    }

    fn kill(&mut self) {
        self.print("Error:Printer halted. kill() called!");
        self.phase = Phase::Halted;
        self.queue.clear();
        self.current = None;
        self.planner.clear();
    }

    /// Parse like Marlin's GCodeParser::parse and start running the command.
    fn start(&mut self, q: Queued) {
        let now = self.now;
        let ci = self.cfg.case_insensitive;
        let upper = |c: u8| -> u8 { if ci { c.to_ascii_uppercase() } else { c } };
        let buf = &q.line;
        let mut i = buf.iter().take_while(|&&b| b == b' ').count();
        if i < buf.len()
            && upper(buf[i]) == b'N'
            && buf
                .get(i + 1)
                .is_some_and(|c| c.is_ascii_digit() || *c == b'-' || *c == b'+')
        {
            i += 2;
            while i < buf.len() && buf[i].is_ascii_digit() {
                i += 1;
            }
            while i < buf.len() && buf[i] == b' ' {
                i += 1;
            }
        }
        let mut body = buf[i..].to_vec();
        if body.len() > 1
            && let Some(star) = body[1..].iter().position(|&b| b == b'*')
        {
            body.truncate(star + 1);
            while body.last() == Some(&b' ') {
                body.pop();
            }
        }
        let text = String::from_utf8_lossy(&body).into_owned();
        let letter = body.first().map(|&c| upper(c) as char).unwrap_or('?');
        let digits: String = body
            .iter()
            .skip(1)
            .take_while(|c| c.is_ascii_digit())
            .map(|&c| c as char)
            .collect();
        let code: Option<u32> = if digits.is_empty() {
            None
        } else {
            digits.parse().ok()
        };
        let p = crate::serial::machine::params(&text.to_ascii_uppercase());
        let get = |l: char| p.iter().find(|(c, _)| *c == l).and_then(|(_, v)| *v);
        let has = |l: char| p.iter().any(|(c, _)| *c == l);
        let fixed = Work::Fixed(now + self.cfg.exec_time);
        let mut known = true;
        let mut own_ok = false;
        let mut reply: Vec<String> = Vec::new();
        let work = match (letter, code) {
            ('G', Some(0..=3)) | ('G', Some(5)) if code != Some(5) || self.cfg.bezier => {
                let old = self.pos;
                for (k, a) in ['X', 'Y', 'Z', 'E'].into_iter().enumerate() {
                    if let Some(v) = get(a) {
                        self.pos[k] = if self.rel[k] { self.pos[k] + v } else { v };
                    }
                }
                if let Some(f) = get('F')
                    && f > 0.0
                {
                    self.feed = f;
                }
                if self.cfg.motion {
                    let d = ((self.pos[0] - old[0]).powi(2)
                        + (self.pos[1] - old[1]).powi(2)
                        + (self.pos[2] - old[2]).powi(2))
                    .sqrt();
                    let d = if d > 0.0 {
                        d
                    } else {
                        (self.pos[3] - old[3]).abs()
                    };
                    Work::Move {
                        ready: now + self.cfg.exec_time,
                        secs: d / (self.feed / 60.0),
                    }
                } else {
                    fixed
                }
            }
            ('G', Some(4)) => {
                let d = get('P').map(|ms| ms / 1000.0).or(get('S')).unwrap_or(0.0);
                Work::Drain {
                    then: Duration::from_secs_f64(d.clamp(0.0, 1e6)),
                }
            }
            ('G', Some(28)) | ('G', Some(29)) => {
                if code == Some(28) {
                    let any = has('X') || has('Y') || has('Z');
                    for (k, a) in ['X', 'Y', 'Z'].into_iter().enumerate() {
                        if !any || has(a) {
                            self.pos[k] = 0.0;
                        }
                    }
                }
                Work::Drain {
                    then: self.cfg.home_time,
                }
            }
            ('G', Some(10 | 11 | 17 | 18 | 19 | 20 | 21)) => fixed,
            ('G', Some(90)) => {
                self.rel = [false; 4];
                fixed
            }
            ('G', Some(91)) => {
                self.rel = [true; 4];
                fixed
            }
            ('G', Some(92)) => {
                let any = ['X', 'Y', 'Z', 'E'].iter().any(|&a| has(a));
                for (k, a) in ['X', 'Y', 'Z', 'E'].into_iter().enumerate() {
                    if !any {
                        self.pos[k] = 0.0;
                    } else if has(a) {
                        self.pos[k] = get(a).unwrap_or(0.0);
                    }
                }
                fixed
            }
            ('M', Some(82)) => {
                self.rel[3] = false;
                fixed
            }
            ('M', Some(83)) => {
                self.rel[3] = true;
                fixed
            }
            ('M', Some(104)) | ('M', Some(140)) => {
                if let Some(t) = get('S') {
                    let rate = self.cfg.heat_rate;
                    if code == Some(104) {
                        self.hotend.set(t, now, rate);
                    } else {
                        self.bed.set(t, now, rate);
                    }
                }
                fixed
            }
            ('M', Some(109)) | ('M', Some(190)) => {
                let rate = self.cfg.heat_rate;
                let heater = if code == Some(109) {
                    &mut self.hotend
                } else {
                    &mut self.bed
                };
                if let Some(t) = get('S').or(get('R')) {
                    heater.set(t, now, rate);
                }
                let done = heater.reach_time(rate).max(now) + self.cfg.residency;
                Work::Heat {
                    done,
                    next_report: now + Duration::from_secs(1),
                }
            }
            ('M', Some(105)) => {
                own_ok = true;
                reply.push(format!("ok {}", self.temps_text()));
                fixed
            }
            ('M', Some(110)) => {
                if let Some(n) = get('N') {
                    self.last_n = n as i64;
                }
                fixed
            }
            ('M', Some(112)) => {
                self.kill();
                return;
            }
            ('M', Some(114)) => {
                reply.push(format!(
                    "X:{} Y:{} Z:{} E:{} Count X:0 Y:0 Z:0",
                    fmt2(self.pos[0]),
                    fmt2(self.pos[1]),
                    fmt2(self.pos[2]),
                    fmt2(self.pos[3])
                ));
                fixed
            }
            ('M', Some(115)) => {
                reply.push(
                    "FIRMWARE_NAME:Marlin 2.1 (nurbslice emulator) PROTOCOL_VERSION:1.0 \
                     MACHINE_TYPE:emulated EXTRUDER_COUNT:1"
                        .to_string(),
                );
                reply.push("Cap:AUTOREPORT_TEMP:1".to_string());
                reply.push("Cap:EMERGENCY_PARSER:0".to_string());
                fixed
            }
            ('M', Some(155)) => {
                let s = get('S').unwrap_or(0.0);
                self.autoreport = if s > 0.0 {
                    let d = Duration::from_secs_f64(s.min(1e6));
                    Some((d, now + d))
                } else {
                    None
                };
                fixed
            }
            ('M', Some(400)) => Work::Drain {
                then: self.cfg.exec_time,
            },
            ('M', Some(117 | 118)) => {
                if code == Some(118) {
                    reply.push(format!("echo:{}", text.get(4..).unwrap_or("").trim()));
                }
                fixed
            }
            ('M', Some(c))
                if [
                    17, 18, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 42, 73, 75, 76, 77,
                    84, 85, 92, 106, 107, 108, 111, 113, 119, 141, 149, 191, 200, 201, 203, 204,
                    205, 206, 207, 208, 209, 211, 220, 221, 280, 290, 300, 301, 302, 303, 401, 402,
                    410, 420, 500, 501, 502, 503, 600, 851, 900, 999,
                ]
                .contains(&c) =>
            {
                fixed
            }
            ('T', Some(_)) => fixed,
            _ => {
                known = false;
                reply.push(format!("echo:Unknown command: \"{text}\""));
                fixed
            }
        };
        for r in reply {
            self.print(&r);
        }
        let mut not_before = now;
        if let Some((k, d)) = self.slow_command
            && k == self.started
        {
            not_before = now + d;
            self.slow_command = None;
        }
        self.started += 1;
        self.current = Some(Current {
            q,
            text,
            known,
            work,
            next_busy: now + self.cfg.busy_interval,
            not_before,
            own_ok,
        });
        self.work_on_current();
    }
}
