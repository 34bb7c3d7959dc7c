//! The host and an emulated printer on a simulated clock: a [`Transport`] whose reads make
//! simulated time jump to the next event, so minutes of heating or a 30 s busy period take
//! microseconds, and every run repeats exactly.

use std::collections::VecDeque;
use std::time::Duration;

use crate::serial::faults::FaultyLink;
use crate::serial::transport::{Clock, LinkError, SimClock, Transport};

/// In-memory link to a [`FaultyLink`], on a [`SimClock`].
pub struct SimLink {
    pub link: FaultyLink,
    pub clock: SimClock,
    inbox: VecDeque<u8>,
}

impl SimLink {
    pub fn new(link: FaultyLink, clock: SimClock) -> SimLink {
        SimLink {
            link,
            clock,
            inbox: VecDeque::new(),
        }
    }

    /// After the host is done: let the printer finish its buffer (up to `horizon` more seconds).
    pub fn drain_printer(&mut self, horizon: Duration) {
        let end = self.clock.now() + horizon;
        for _ in 0..1_000_000 {
            let now = self.clock.now();
            let _ = self.link.pump(now);
            match self.link.next_event() {
                Some(t) if t <= end => self.clock.advance_to(t.max(now + Duration::from_micros(1))),
                _ => break,
            }
        }
    }
}

impl Transport for SimLink {
    fn write_all(&mut self, data: &[u8]) -> Result<(), LinkError> {
        if self.link.vanished() {
            return Err(LinkError("simulated port: the device vanished".into()));
        }
        self.link.host_write(self.clock.now(), data);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, LinkError> {
        let deadline = self.clock.now() + timeout;
        loop {
            let now = self.clock.now();
            let bytes = self.link.pump(now);
            self.inbox.extend(bytes);
            if self.link.vanished() {
                return Err(LinkError("simulated port: the device vanished".into()));
            }
            if !self.inbox.is_empty() {
                let n = buf.len().min(self.inbox.len());
                for (i, b) in self.inbox.drain(..n).enumerate() {
                    buf[i] = b;
                }
                return Ok(n);
            }
            if now >= deadline {
                return Ok(0);
            }
            let next = self
                .link
                .next_event()
                .map(|t| t.max(now + Duration::from_micros(1)))
                .unwrap_or(deadline)
                .min(deadline);
            self.clock.advance_to(next);
        }
    }
}

/// Everything about one simulated print.
pub struct SimRun {
    /// What the host returned.
    pub result: Result<crate::serial::host::Summary, crate::serial::host::SendError>,
    /// The job as it was before the run.
    pub original: crate::serial::job::Job,
    /// The job after the run (stop sequence appended, garbled lines replaced).
    pub job: crate::serial::job::Job,
    /// The link, with the emulator and its executed list, after the printer drained its buffer.
    pub link: FaultyLink,
    /// Simulated duration of the host's run.
    pub sim_time: Duration,
}

/// Settings of one simulated print.
#[derive(Clone)]
pub struct SimSetup {
    pub marlin: crate::serial::emulator::MarlinConfig,
    pub faults: crate::serial::faults::Faults,
    pub host: crate::serial::host::HostConfig,
    pub byte_rate: Option<f64>,
    pub seed: u64,
    /// Press Ctrl-C once this many file commands are confirmed.
    pub ctrl_c_after: Option<usize>,
}

impl Default for SimSetup {
    fn default() -> Self {
        SimSetup {
            marlin: crate::serial::emulator::MarlinConfig::default(),
            faults: crate::serial::faults::Faults::default(),
            host: crate::serial::host::HostConfig::default(),
            byte_rate: Some(25_000.0),
            seed: 1,
            ctrl_c_after: None,
        }
    }
}

struct CtrlC<'a> {
    after: Option<usize>,
    flag: &'a std::cell::Cell<u32>,
}

impl crate::serial::host::Observer for CtrlC<'_> {
    fn event(&mut self, e: &crate::serial::host::Event) {
        if let (Some(k), crate::serial::host::Event::Progress { done, .. }) = (self.after, e)
            && *done >= k
            && self.flag.get() == 0
        {
            self.flag.set(1);
        }
    }
}

/// Stream `job` to an emulated printer on a simulated clock; afterwards the printer is given
/// ten simulated minutes to finish what it holds.
pub fn simulate(job: &crate::serial::job::Job, setup: &SimSetup) -> SimRun {
    let clock = SimClock::new();
    let printer = crate::serial::emulator::Marlin::new(setup.marlin.clone());
    let link = FaultyLink::new(printer, setup.faults.clone(), setup.byte_rate, setup.seed);
    let sim = SimLink::new(link, clock.clone());
    let mut job_run = job.clone();
    let flag = std::cell::Cell::new(0u32);
    let mut obs = CtrlC {
        after: setup.ctrl_c_after,
        flag: &flag,
    };
    let mut host = crate::serial::host::Host::new(sim, &clock, setup.host.clone());
    let stop = || flag.get();
    let result = host.run(&mut job_run, &stop, &mut obs);
    let sim_time = clock.now();
    let mut sim = host.into_link();
    sim.drain_printer(Duration::from_secs(600));
    SimRun {
        result,
        original: job.clone(),
        job: job_run,
        link: sim.link,
        sim_time,
    }
}
