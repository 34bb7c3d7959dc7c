//! Fault injection on an emulated link: a [`FaultyLink`] joins a host to a [`Marlin`] through two
//! one-way pipes that can flip bits, drop or duplicate lines and spray garbage, paced at a byte
//! rate (25 000 bytes/s is 250 000 baud, 8N1), and triggers firmware faults: spurious `Resend`,
//! a reset, the port vanishing, a command that keeps the firmware busy.
//!
//! Corruption flips one bit of one byte of a line (at most one per line): the classic UART noise.
//! The XOR checksum detects every single-bit error; two flips of the same bit in one line would
//! pass it, which is a limit of Marlin's protocol, not something a host can repair.

use std::collections::VecDeque;
use std::time::Duration;

use crate::serial::emulator::Marlin;

/// A small deterministic PRNG (splitmix64), so fault runs repeat exactly from a seed.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [0, n).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }

    pub fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.unit() < p
    }
}

/// What goes wrong, and how often. Probabilities are per line unless said otherwise.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// One bit of a host line flipped on its way to the printer.
    pub flip_to_printer: f64,
    /// One bit of a printer line flipped on its way to the host.
    pub flip_to_host: f64,
    /// A host line lost.
    pub drop_to_printer: f64,
    /// A printer line lost.
    pub drop_to_host: f64,
    /// An `ok` delivered twice.
    pub dup_ok: f64,
    /// A burst of random bytes (up to 600, often without newline) before a printer line.
    pub garbage_to_host: f64,
    /// Per executed command: the firmware prints a `Resend:` for a recent line.
    pub spurious_resend: f64,
    /// Reset the printer once this many commands have run.
    pub reset_after: Option<usize>,
    /// The port vanishes once this many commands have run.
    pub vanish_after: Option<usize>,
    /// The command with this index (count of commands started) keeps the firmware busy this long.
    pub slow_command: Option<(usize, Duration)>,
    /// Deterministic flips: (line number, byte index, bit) applied to the first transmission of
    /// the host line `N<line number> ...`.
    pub flip_exact: Vec<(i64, usize, u32)>,
    /// Deterministic losses: the first transmission of these numbered host lines never arrives.
    pub drop_exact: Vec<i64>,
    /// Deterministic garbling on the way to the host: the first printer line right after an
    /// `Error:` line that equals one of these arrives with bit 0 of its first byte flipped
    /// (`Resend: 7` becomes `Sesend: 7`).
    pub garble_reply_exact: Vec<String>,
    /// Deterministic spurious requests: once this many commands have run, the firmware asks
    /// `Resend:` for the line after the last one it accepted.
    pub spurious_resend_after: Vec<usize>,
    /// Deterministic flips of a later transmission: (line number, transmission, byte index,
    /// bit) flips that bit of the given transmission (0 = the first) of the host line
    /// `N<line number> ...`.
    pub flip_nth: Vec<(i64, usize, usize, u32)>,
    /// Deterministic flips on the way to the host: (line, byte index, bit) flips that bit of
    /// the first printer line equal to `line` (each entry once).
    pub flip_reply_exact: Vec<(String, usize, u32)>,
    /// Deterministic flips on the way to the printer: (line, byte index, bit) flips that bit of
    /// the first host line equal to `line` (without its newline; each entry once), e.g. `M114`.
    pub flip_host_line_exact: Vec<(String, usize, u32)>,
}

/// How many faults were actually injected.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaultCounts {
    pub flips_to_printer: usize,
    pub flips_to_host: usize,
    pub drops_to_printer: usize,
    pub drops_to_host: usize,
    pub dup_oks: usize,
    pub garbage: usize,
    pub spurious_resends: usize,
    pub resets: usize,
    pub vanished: bool,
}

/// `n` of a line starting `N<n> `.
fn line_number(line: &[u8]) -> Option<i64> {
    let rest = line.strip_prefix(b"N")?;
    let digits = rest.iter().take_while(|c| c.is_ascii_digit()).count();
    std::str::from_utf8(&rest[..digits]).ok()?.parse().ok()
}

/// One direction of the link: whole lines, delivered at the byte rate.
#[derive(Clone, Debug, Default)]
struct Pipe {
    partial: Vec<u8>,
    queue: VecDeque<(Duration, Vec<u8>)>,
    busy_until: Duration,
}

impl Pipe {
    /// Bytes written at `now` go out after those before them, `1 / rate` seconds per byte, and
    /// arrive `latency` after their last byte left (the wire stays free meanwhile).
    fn schedule(&mut self, now: Duration, bytes: Vec<u8>, rate: Option<f64>, latency: Duration) {
        if bytes.is_empty() {
            return;
        }
        let start = self.busy_until.max(now);
        let end = match rate {
            Some(r) if r > 0.0 => start + Duration::from_secs_f64(bytes.len() as f64 / r),
            _ => start,
        };
        self.busy_until = end;
        self.queue.push_back((end + latency, bytes));
    }

    fn next(&self) -> Option<Duration> {
        self.queue.front().map(|(t, _)| *t)
    }
}

/// Host <-> fault pipes <-> emulated Marlin.
#[derive(Clone, Debug)]
pub struct FaultyLink {
    pub printer: Marlin,
    pub faults: Faults,
    pub counts: FaultCounts,
    /// Bytes per second each way; `None` delivers at once.
    pub byte_rate: Option<f64>,
    /// Extra delay of every delivery, each way (a USB-serial adapter's latency); zero by default.
    pub latency: Duration,
    rng: Rng,
    to_printer: Pipe,
    to_host: Pipe,
    hit_once: Vec<i64>,
    /// Transmissions so far of each numbered host line (for `flip_nth`).
    sent: std::collections::HashMap<i64, usize>,
    seen_executed: usize,
    reset_done: bool,
    slow_armed: bool,
    last_reply_error: bool,
}

impl FaultyLink {
    pub fn new(printer: Marlin, faults: Faults, byte_rate: Option<f64>, seed: u64) -> FaultyLink {
        FaultyLink {
            printer,
            faults,
            counts: FaultCounts::default(),
            byte_rate,
            latency: Duration::ZERO,
            rng: Rng::new(seed),
            to_printer: Pipe::default(),
            to_host: Pipe::default(),
            hit_once: Vec::new(),
            sent: std::collections::HashMap::new(),
            seen_executed: 0,
            reset_done: false,
            slow_armed: false,
            last_reply_error: false,
        }
    }

    /// True once the port has vanished.
    pub fn vanished(&self) -> bool {
        self.counts.vanished
    }

    fn flip(&mut self, line: &mut [u8]) {
        let i = self.rng.below(line.len());
        let bit = self.rng.below(8);
        line[i] ^= 1 << bit;
    }

    /// Bytes the host wrote at `now`.
    pub fn host_write(&mut self, now: Duration, bytes: &[u8]) {
        if self.counts.vanished {
            return;
        }
        let mut data = std::mem::take(&mut self.to_printer.partial);
        data.extend_from_slice(bytes);
        let mut chunk = Vec::new();
        let mut start = 0;
        for i in 0..data.len() {
            if data[i] == b'\n' {
                let mut line = data[start..=i].to_vec();
                start = i + 1;
                let number = line_number(&line);
                let first = match number {
                    Some(n) if !self.hit_once.contains(&n) => {
                        let targeted = self.faults.flip_exact.iter().any(|f| f.0 == n)
                            || self.faults.drop_exact.contains(&n);
                        if targeted {
                            self.hit_once.push(n);
                        }
                        targeted
                    }
                    _ => false,
                };
                if let Some(k) = self
                    .faults
                    .flip_host_line_exact
                    .iter()
                    .position(|f| line.strip_suffix(b"\n") == Some(f.0.as_bytes()))
                {
                    let (_, byte, bit) = self.faults.flip_host_line_exact.remove(k);
                    if byte < line.len() {
                        line[byte] ^= 1 << (bit % 8);
                        self.counts.flips_to_printer += 1;
                    }
                }
                if let Some(n) = number {
                    let k = self.sent.entry(n).or_insert(0);
                    let nth = *k;
                    *k += 1;
                    for &(m, t, byte, bit) in &self.faults.flip_nth {
                        if m == n && t == nth && byte < line.len() {
                            line[byte] ^= 1 << (bit % 8);
                            self.counts.flips_to_printer += 1;
                        }
                    }
                }
                if first {
                    for &(k, byte, bit) in &self.faults.flip_exact {
                        if Some(k) == number && byte < line.len() {
                            line[byte] ^= 1 << (bit % 8);
                            self.counts.flips_to_printer += 1;
                        }
                    }
                }
                let exact_drop =
                    first && number.is_some_and(|n| self.faults.drop_exact.contains(&n));
                if exact_drop || self.rng.chance(self.faults.drop_to_printer) {
                    self.counts.drops_to_printer += 1;
                    continue;
                }
                if self.rng.chance(self.faults.flip_to_printer) {
                    self.counts.flips_to_printer += 1;
                    self.flip(&mut line);
                }
                chunk.extend_from_slice(&line);
            }
        }
        self.to_printer.partial = data[start..].to_vec();
        self.to_printer
            .schedule(now, chunk, self.byte_rate, self.latency);
    }

    fn printer_output(&mut self, now: Duration) {
        let out = self.printer.take_output();
        if out.is_empty() {
            return;
        }
        let mut data = std::mem::take(&mut self.to_host.partial);
        data.extend_from_slice(&out);
        let mut chunk = Vec::new();
        let mut start = 0;
        for i in 0..data.len() {
            if data[i] != b'\n' {
                continue;
            }
            let mut line = data[start..=i].to_vec();
            start = i + 1;
            if self.rng.chance(self.faults.garbage_to_host) {
                self.counts.garbage += 1;
                let n = 1 + self.rng.below(600);
                for _ in 0..n {
                    chunk.push(self.rng.next_u64() as u8);
                }
            }
            if self.rng.chance(self.faults.drop_to_host) {
                self.counts.drops_to_host += 1;
                continue;
            }
            let is_ok = line.starts_with(b"ok");
            let text = line[..line.len() - 1].to_vec();
            let after_error =
                std::mem::replace(&mut self.last_reply_error, text.starts_with(b"Error:"));
            if let Some(k) = self
                .faults
                .garble_reply_exact
                .iter()
                .position(|g| after_error && g.as_bytes() == text)
            {
                self.faults.garble_reply_exact.remove(k);
                self.counts.flips_to_host += 1;
                line[0] ^= 1;
            }
            if let Some(k) = self
                .faults
                .flip_reply_exact
                .iter()
                .position(|f| f.0.as_bytes() == text)
            {
                let (_, byte, bit) = self.faults.flip_reply_exact.remove(k);
                if byte < line.len() {
                    self.counts.flips_to_host += 1;
                    line[byte] ^= 1 << (bit % 8);
                }
            }
            if self.rng.chance(self.faults.flip_to_host) {
                self.counts.flips_to_host += 1;
                self.flip(&mut line);
            }
            chunk.extend_from_slice(&line);
            if is_ok && self.rng.chance(self.faults.dup_ok) {
                self.counts.dup_oks += 1;
                chunk.extend_from_slice(&line);
            }
        }
        self.to_host.partial = data[start..].to_vec();
        self.to_host
            .schedule(now, chunk, self.byte_rate, self.latency);
    }

    fn check_triggers(&mut self) {
        if !self.slow_armed {
            self.slow_armed = true;
            if let Some((k, d)) = self.faults.slow_command {
                self.printer.slow_down_command(k, d);
            }
        }
        let n = self.printer.executed().len();
        while self.seen_executed < n {
            self.seen_executed += 1;
            if self
                .faults
                .spurious_resend_after
                .contains(&self.seen_executed)
            {
                self.counts.spurious_resends += 1;
                self.printer.spurious_resend(0);
            } else if self.rng.chance(self.faults.spurious_resend) {
                self.counts.spurious_resends += 1;
                let back = self.rng.below(4) as i64;
                self.printer.spurious_resend(back);
            }
        }
        if let Some(k) = self.faults.reset_after
            && !self.reset_done
            && n >= k
        {
            self.reset_done = true;
            self.counts.resets += 1;
            self.printer.reset();
        }
        if let Some(k) = self.faults.vanish_after
            && n >= k
        {
            self.counts.vanished = true;
        }
    }

    /// Run everything up to `now`; returns the bytes that reached the host.
    pub fn pump(&mut self, now: Duration) -> Vec<u8> {
        self.check_triggers();
        while let Some(t) = self.to_printer.next() {
            if t > now {
                break;
            }
            self.printer.advance(t);
            self.printer_output(t);
            self.check_triggers();
            if let Some((_, bytes)) = self.to_printer.queue.pop_front()
                && !self.counts.vanished
            {
                self.printer.receive(&bytes);
            }
        }
        self.printer.advance(now);
        self.printer_output(now);
        self.check_triggers();
        let mut out = Vec::new();
        while let Some(t) = self.to_host.next() {
            if t > now {
                break;
            }
            if let Some((_, bytes)) = self.to_host.queue.pop_front() {
                out.extend_from_slice(&bytes);
            }
        }
        if self.counts.vanished {
            out.clear();
        }
        out
    }

    /// When something next happens on the link or in the printer.
    pub fn next_event(&self) -> Option<Duration> {
        [
            self.to_printer.next(),
            self.to_host.next(),
            self.printer.next_event(),
        ]
        .into_iter()
        .flatten()
        .min()
    }
}
