//! `mca serve`: the socket-and-clock shell around [`LiveController`].
//!
//! A receiver thread blocks on the input socket and stamps every datagram with its arrival
//! time; the control loop runs on absolute deadlines `start + i·dt` (sleeping to each, never
//! `sleep(dt)`, so the clock does not drift with the work), takes the samples that arrived,
//! runs one [`LiveController::tick`] and sends its `MCP1` at once. A late step is counted
//! (its command left more than the tuning's `deadline_us` after its tick) and the next step
//! follows it without waiting: no tick is skipped. At the end (`--duration`, or SIGINT or
//! SIGTERM) the controller washes out to neutral, still on the clock, and then the run's
//! summary and trace are written.

use super::controller::{Arrival, InputCounts, LiveController, LiveStep};
use super::telemetry::InputFormat;
use crate::metrics::quantile;
use crate::simulate::TraceRow;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

/// Where `mca serve` listens and sends, and for how long.
#[derive(Clone, Debug)]
pub struct Endpoints {
    /// Address the input socket binds (port 0: any free port, printed at start).
    pub listen: SocketAddr,
    /// Where the `MCP1` commands go.
    pub send: SocketAddr,
    /// Input format.
    pub format: InputFormat,
    /// Run this long, s, then shut down (until a signal when `None`).
    pub duration: Option<f64>,
}

/// A failure of the shell (sockets), with the address it concerns.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The input socket could not be bound.
    #[error("--listen {addr}: {source}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// The error.
        source: std::io::Error,
    },
    /// The output socket could not be opened.
    #[error("--send {addr}: {source}")]
    Send {
        /// The address.
        addr: SocketAddr,
        /// The error.
        source: std::io::Error,
    },
}

/// What the loop measured of its own timing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopTiming {
    /// Per step: when its command was sent, after its tick, µs.
    pub send_delay_us: Vec<f64>,
    /// Per sample first used by a command: from its arrival to that command's send, µs.
    pub latency_us: Vec<f64>,
    /// Steps whose command left later than the deadline after their tick.
    pub deadline_misses: usize,
    /// Datagrams that were not valid samples of the format.
    pub packets_invalid: u64,
    /// The step deadline, µs.
    pub deadline_us: f64,
}

impl LoopTiming {
    /// Median, 99th percentile and maximum of `v`.
    pub fn stats(v: &[f64]) -> [f64; 3] {
        [
            quantile(v, 0.5),
            quantile(v, 0.99),
            v.iter().copied().fold(0.0, f64::max),
        ]
    }
}

/// A finished live run.
#[derive(Clone, Debug)]
pub struct LiveRun {
    /// Every step.
    pub steps: Vec<LiveStep>,
    /// The input counts.
    pub counts: InputCounts,
    /// The loop's timing.
    pub timing: LoopTiming,
    /// The address the input socket was bound to.
    pub listened: SocketAddr,
}

impl LiveRun {
    /// The steps as trace rows.
    pub fn rows(&self) -> Vec<TraceRow> {
        self.steps.iter().map(|s| s.row.clone()).collect()
    }
}

/// Binds the input socket (so its address is known before the loop starts).
pub fn bind(listen: SocketAddr) -> Result<UdpSocket, ServeError> {
    UdpSocket::bind(listen).map_err(|source| ServeError::Listen {
        addr: listen,
        source,
    })
}

/// Runs the live loop on `input` until the duration ends or `stop` is set, then washes out
/// to neutral.
pub fn serve(
    input: UdpSocket,
    ends: &Endpoints,
    mut controller: LiveController,
    stop: Arc<AtomicBool>,
) -> Result<LiveRun, ServeError> {
    let listened = input.local_addr().map_err(|source| ServeError::Listen {
        addr: ends.listen,
        source,
    })?;
    let unspecified: SocketAddr = if ends.send.is_ipv4() {
        "0.0.0.0:0"
    } else {
        "[::]:0"
    }
    .parse()
    .expect("a literal address");
    let output = UdpSocket::bind(unspecified).map_err(|source| ServeError::Send {
        addr: ends.send,
        source,
    })?;
    // The receiver wakes up this often to see whether the loop has ended.
    input
        .set_read_timeout(Some(Duration::from_millis(50)))
        .map_err(|source| ServeError::Listen {
            addr: ends.listen,
            source,
        })?;

    let start = Instant::now();
    let since = move |t: Instant| t.duration_since(start).as_secs_f64();
    let (tx, rx) = mpsc::channel::<Arrival>();
    let invalid = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let receiver = spawn_receiver(input, ends.format, start, tx, invalid.clone(), done.clone());

    let dt = controller.dt();
    let deadline = Duration::from_secs_f64(controller.deadline_us() * 1e-6);
    let mut timing = LoopTiming {
        deadline_us: deadline.as_secs_f64() * 1e6,
        ..LoopTiming::default()
    };
    let mut steps = Vec::new();
    let mut shutdown_from: Option<f64> = None;
    for i in 0u64.. {
        let tick = start + Duration::from_secs_f64(i as f64 * dt);
        sleep_until(tick);
        let now = i as f64 * dt;
        let ending = stop.load(Ordering::Relaxed) || ends.duration.is_some_and(|d| now >= d);
        if ending && shutdown_from.is_none() {
            controller.stop();
            shutdown_from = Some(now);
        }
        while let Ok(a) = rx.try_recv() {
            controller.receive(a);
        }
        let step = controller.tick(now);
        let packet = step.command.encode();
        // A send that fails (no listener yet on a local port) loses that command only.
        let _ = output.send_to(&packet, ends.send);
        let sent = Instant::now();
        let delay = sent.saturating_duration_since(tick);
        timing.send_delay_us.push(delay.as_secs_f64() * 1e6);
        if delay > deadline {
            timing.deadline_misses += 1;
        }
        if let Some(at) = step.first_use_of {
            timing.latency_us.push((since(sent) - at) * 1e6);
        }
        steps.push(step);
        if controller.stopped()
            || shutdown_from.is_some_and(|t0| now - t0 >= controller.settings().shutdown_timeout_s)
        {
            break;
        }
    }
    done.store(true, Ordering::Relaxed);
    let _ = receiver.join();
    timing.packets_invalid = invalid.load(Ordering::Relaxed);
    Ok(LiveRun {
        steps,
        counts: controller.counts(),
        timing,
        listened,
    })
}

/// The receiving thread: decodes every datagram on `input` and sends it on `tx` stamped with
/// its arrival time (s since `start`), counts the ones that do not decode in `invalid`, and
/// ends once `done` is set (it wakes up at the socket's read timeout to see).
fn spawn_receiver(
    input: UdpSocket,
    format: InputFormat,
    start: Instant,
    tx: mpsc::Sender<Arrival>,
    invalid: Arc<AtomicU64>,
    done: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        while !done.load(Ordering::Relaxed) {
            let Ok((len, _)) = input.recv_from(&mut buf) else {
                continue;
            };
            let at = Instant::now().duration_since(start).as_secs_f64();
            match format.decode(&buf[..len]) {
                Ok(sample) => {
                    if tx.send(Arrival { at, sample }).is_err() {
                        break;
                    }
                }
                Err(_) => {
                    invalid.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    })
}

/// Sleeps until `t` (to within the scheduler's resolution), spinning the last 200 µs.
fn sleep_until(t: Instant) {
    const SPIN: Duration = Duration::from_micros(200);
    let now = Instant::now();
    if t > now + SPIN {
        std::thread::sleep(t - now - SPIN);
    }
    while Instant::now() < t {
        std::hint::spin_loop();
    }
}
