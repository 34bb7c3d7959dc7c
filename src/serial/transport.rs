//! The byte link to a printer, and the clock the host measures timeouts with.
//!
//! The protocol engine only needs "write these bytes" and "give me what arrived, waiting at most
//! this long": [`Transport`]. It is implemented for real serial ports and pseudo-terminals
//! ([`SerialTransport`], through the serialport crate) and for the simulated link in
//! [`crate::serial::sim`], which runs on a [`SimClock`] so that a 30 s wait costs no wall time.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The link failed for good: the port vanished, or a write could not complete.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkError(pub String);

impl std::fmt::Display for LinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// A byte link with read timeouts.
pub trait Transport {
    /// Write all of `data`.
    fn write_all(&mut self, data: &[u8]) -> Result<(), LinkError>;
    /// Read what has arrived into `buf`, waiting at most `timeout` for the first byte.
    /// `Ok(0)` means nothing arrived in time.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, LinkError>;
}

/// Monotonic time since an arbitrary origin.
pub trait Clock {
    fn now(&self) -> Duration;
}

/// Wall-clock time.
#[derive(Clone, Copy, Debug)]
pub struct RealClock {
    origin: Instant,
}

impl RealClock {
    pub fn new() -> RealClock {
        RealClock {
            origin: Instant::now(),
        }
    }
}

impl Default for RealClock {
    fn default() -> Self {
        RealClock::new()
    }
}

impl Clock for RealClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
}

/// Simulated time, advanced by whoever owns the simulation. Clones share the same time.
#[derive(Clone, Debug, Default)]
pub struct SimClock {
    nanos: Arc<AtomicU64>,
}

impl SimClock {
    pub fn new() -> SimClock {
        SimClock::default()
    }

    /// Move time forward to `t` (never backwards).
    pub fn advance_to(&self, t: Duration) {
        let n = u64::try_from(t.as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_max(n, Ordering::SeqCst);
    }
}

impl Clock for SimClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::SeqCst))
    }
}

/// A serial port (or pty) from the serialport crate.
pub struct SerialTransport<P> {
    port: P,
    name: String,
}

impl<P: serialport::SerialPort> SerialTransport<P> {
    pub fn new(port: P, name: &str) -> SerialTransport<P> {
        SerialTransport {
            port,
            name: name.to_string(),
        }
    }

    pub fn into_inner(self) -> P {
        self.port
    }
}

/// Open a serial port for printing: 8N1, no flow control, DTR raised (which resets most
/// ATmega boards: the host tolerates it).
pub fn open_serial(path: &str, baud: u32) -> Result<SerialTransport<serialport::TTYPort>, String> {
    let port = serialport::new(path, baud)
        .timeout(Duration::from_millis(100))
        .open_native()
        .map_err(|e| format!("cannot open {path} at {baud} baud: {e}"))?;
    let _ = serialport::SerialPort::clear(&port, serialport::ClearBuffer::Input);
    Ok(SerialTransport::new(port, path))
}

impl<P: serialport::SerialPort> Transport for SerialTransport<P> {
    fn write_all(&mut self, data: &[u8]) -> Result<(), LinkError> {
        let mut rest = data;
        let deadline = Instant::now() + Duration::from_secs(10);
        while !rest.is_empty() {
            let _ = self.port.set_timeout(Duration::from_millis(500));
            match self.port.write(rest) {
                Ok(0) => {
                    return Err(LinkError(format!(
                        "{}: the port accepts no data",
                        self.name
                    )));
                }
                Ok(n) => rest = &rest[n..],
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::Interrupted
                            | io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                    ) =>
                {
                    if Instant::now() > deadline {
                        return Err(LinkError(format!(
                            "{}: writing to the port timed out for 10 s",
                            self.name
                        )));
                    }
                }
                Err(e) => return Err(LinkError(format!("{}: {e}", self.name))),
            }
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, LinkError> {
        let _ = self
            .port
            .set_timeout(timeout.max(Duration::from_micros(100)));
        match self.port.read(buf) {
            Ok(0) => Err(LinkError(format!("{}: the port was closed", self.name))),
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::Interrupted
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(LinkError(format!(
                "{}: {e} (the port vanished?)",
                self.name
            ))),
        }
    }
}
