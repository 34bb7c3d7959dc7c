//! Streaming throughput through a pseudo-terminal at 250 000 baud (run: `cargo bench --bench
//! serial_stream` or `scripts/bench_serial.sh`).
//!
//! The same file is sent, in one run, three ways: to a firmware without ADVANCED_OK (the host then
//! keeps one line in flight, as printrun and OctoPrint always do), to an ADVANCED_OK firmware
//! with the host's window forced to 1 (the same one-in-flight discipline against the same
//! firmware), and to the ADVANCED_OK firmware with the default window. Lines per second are
//! counted from the handshake's end to the last `ok`, median of [`REPEATS`]; the ratios are of
//! numbers measured in this same process.
//!
//! Baud rate: a pty has none, so the emulator's link ([`FaultyLink`]) paces bytes itself: 250 000
//! baud with 8N1 framing is 10 bits per byte, 25 000 bytes/s each way, full duplex; a line
//! arrives when its last byte would have, after the bytes written before it. Marlin's own time per
//! command is the emulator's default 150 us, moves take no physical time (this measures the
//! link, not the planner). Optionally every delivery is delayed further by a USB adapter latency
//! (`NURBSLICE_BENCH_LATENCY_MS`, default rows 0 and 1 ms).

use std::time::{Duration, Instant};

use nurbslice::serial::emulator::{Marlin, MarlinConfig};
use nurbslice::serial::faults::{Faults, FaultyLink};
use nurbslice::serial::host::{Event, Host, HostConfig, Observer, Outcome};
use nurbslice::serial::job::{Job, JobOptions};
use nurbslice::serial::program::Program;
use nurbslice::serial::pty::PtyPrinter;
use nurbslice::serial::transport::{RealClock, SerialTransport};

const REPEATS: usize = 3;
const BYTES_PER_SECOND: f64 = 250_000.0 / 10.0;

/// Short extruding segments around circles, as a finely flattened curved wall prints.
fn file(lines: usize) -> String {
    let mut s = String::from("G90\nM82\nG92 E0\nG1 Z0.2 F600\nG1 F1800\n");
    let mut e = 0.0;
    for i in 0..lines {
        let a = i as f64 * 0.05;
        let r = 20.0 + (i / 126) as f64 * 0.4;
        e += 0.0166;
        s.push_str(&format!(
            "G1 X{:.3} Y{:.3} E{e:.5}\n",
            100.0 + r * a.cos(),
            100.0 + r * a.sin()
        ));
    }
    s
}

struct Clocked(Option<Instant>);
impl Observer for Clocked {
    fn event(&mut self, e: &Event) {
        if let Event::Connected { .. } = e {
            self.0 = Some(Instant::now());
        }
    }
}

/// Stream `job` once; lines per second of the streaming part.
fn stream(job: &Job, advanced_ok: bool, window: usize, latency: Duration) -> f64 {
    let m = MarlinConfig {
        advanced_ok,
        boot_time: Duration::from_millis(50),
        ..MarlinConfig::default()
    };
    let mut link = FaultyLink::new(Marlin::new(m), Faults::default(), Some(BYTES_PER_SECOND), 1);
    link.latency = latency;
    let mut printer = PtyPrinter::spawn(link).expect("pty");
    let port = printer.take_port().expect("slave side");
    let transport = SerialTransport::new(port, printer.path());
    let clock = RealClock::new();
    let cfg = HostConfig {
        window,
        connect_retry: Duration::from_millis(200),
        ..HostConfig::default()
    };
    let mut host = Host::new(transport, &clock, cfg);
    let mut j = job.clone();
    let mut obs = Clocked(None);
    let r = host.run(&mut j, &|| 0, &mut obs).expect("clean run");
    let secs = obs.0.expect("connected").elapsed().as_secs_f64();
    assert_eq!(r.outcome, Outcome::Completed);
    assert_eq!(r.stats.advanced_ok, advanced_ok);
    drop(host);
    let link = printer
        .finish(Duration::from_millis(50))
        .expect("printer thread");
    // every line ran once, in order: a fast but wrong run would not count
    let ran: Vec<&str> = link
        .printer
        .executed()
        .iter()
        .filter(|e| e.n.is_some_and(|n| n > job.line_base))
        .map(|e| e.text.as_str())
        .collect();
    let want: Vec<&str> = job.lines.iter().map(|l| l.text.as_str()).collect();
    assert_eq!(ran, want, "the run must be exact");
    assert_eq!(link.printer.stats.rx_overflow_bytes, 0);
    job.lines.len() as f64 / secs
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let text = file(2000);
    let prog = Program::parse("bench.gcode", text.as_bytes()).unwrap();
    let job = Job::new(&prog, &JobOptions::default()).unwrap();
    let bytes: usize = (0..job.lines.len()).map(|i| job.wire(i).len()).sum();
    let per_line = bytes as f64 / job.lines.len() as f64;
    let latencies: Vec<f64> = match std::env::var("NURBSLICE_BENCH_LATENCY_MS") {
        Ok(v) => v.split(',').filter_map(|x| x.trim().parse().ok()).collect(),
        Err(_) => vec![0.0, 1.0],
    };
    println!(
        "serial_stream: {} lines, {per_line:.1} bytes per line on the wire, 250000 baud = {BYTES_PER_SECOND:.0} \
         bytes/s (8N1, 10 bits per byte): at most {:.0} lines/s; median of {REPEATS}",
        job.lines.len(),
        BYTES_PER_SECOND / per_line
    );
    let mut slower = false;
    for lat in latencies {
        let latency = Duration::from_secs_f64(lat / 1000.0);
        let mut plain = Vec::new();
        let mut one = Vec::new();
        let mut win = Vec::new();
        for _ in 0..REPEATS {
            plain.push(stream(&job, false, 8, latency));
            one.push(stream(&job, true, 1, latency));
            win.push(stream(&job, true, 8, latency));
        }
        let (p, o, w) = (median(plain), median(one), median(win));
        println!(
            "latency {lat:>4.1} ms: one in flight (no ADVANCED_OK, as printrun/OctoPrint) {p:7.0} lines/s | \
             ADVANCED_OK window 1 {o:7.0} lines/s | ADVANCED_OK window 8 {w:7.0} lines/s | \
             windowed / one-in-flight {:.2}x (vs window 1: {:.2}x)",
            w / p,
            w / o
        );
        slower |= w <= p;
    }
    if slower {
        eprintln!("serial_stream: the windowed mode was not faster than one line in flight");
        std::process::exit(1);
    }
}
