//! `mca serve` and `mca replay` over localhost UDP, as an integrator runs them: a drive
//! replayed into the live controller, its commands received and checked; an input drop-out
//! and its recovery; the shutdown at neutral. Real sockets and the wall clock (about 35 s).

use mca::live::{LiveStatus, PlatformCommand};
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The live runs take the wall clock: one at a time.
static CLOCK: Mutex<()> = Mutex::new(());

const MCA: &str = env!("CARGO_BIN_EXE_mca");

/// MCP1 packets as they arrive, with their arrival times.
struct Platform {
    socket_addr: SocketAddr,
    done: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Vec<(Instant, PlatformCommand)>>,
}

impl Platform {
    fn listen() -> Self {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        let socket_addr = socket.local_addr().unwrap();
        let done = Arc::new(AtomicBool::new(false));
        let stop = done.clone();
        let thread = std::thread::spawn(move || {
            let mut got = Vec::new();
            let mut buf = [0u8; 256];
            while !stop.load(Ordering::Relaxed) {
                if let Ok((len, _)) = socket.recv_from(&mut buf) {
                    let packet = PlatformCommand::decode(&buf[..len]).expect("an MCP1 packet");
                    got.push((Instant::now(), packet));
                }
            }
            got
        });
        Self {
            socket_addr,
            done,
            thread,
        }
    }

    fn received(self) -> Vec<(Instant, PlatformCommand)> {
        std::thread::sleep(Duration::from_millis(300));
        self.done.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

/// Starts `mca serve` on a free port; returns the process and the address it listens on.
fn serve(send: SocketAddr, out: &std::path::Path, extra: &[&str]) -> (Child, SocketAddr) {
    let mut child = Command::new(MCA)
        .args(["serve", "--listen", "127.0.0.1:0", "--send"])
        .arg(send.to_string())
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("listening on ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no address in {line:?}"))
        .parse()
        .unwrap();
    (child, addr)
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Commands every tick, numbered without a gap, every one within the platform's limits;
/// returns the intervals between arrivals, ms.
fn check_commands(got: &[(Instant, PlatformCommand)]) -> Vec<f64> {
    assert!(!got.is_empty());
    for (i, (_, c)) in got.iter().enumerate() {
        assert_eq!(c.seq as usize, i, "a command is missing or out of order");
        assert!((c.t - i as f64 * 0.01).abs() < 1e-9);
        assert!(c.s.iter().all(|s| s.abs() <= 0.5 + 1e-6), "{c:?}");
        assert!(c.theta.iter().all(|t| t.abs() <= 30f64.to_radians() + 1e-6));
        // The documented hexapod: 1.896 m at neutral, 1.2 m of stroke.
        assert!(c.legs.iter().all(|l| (l - 1.896).abs() < 0.6), "{c:?}");
    }
    let last = got.last().unwrap().1;
    assert_eq!(
        last.status,
        LiveStatus::Neutral,
        "the shutdown ends at neutral"
    );
    assert!(last.s.iter().all(|s| s.abs() <= 1e-3));
    let mut gaps: Vec<f64> = got
        .windows(2)
        .map(|w| w[1].0.duration_since(w[0].0).as_secs_f64() * 1e3)
        .collect();
    gaps.sort_by(f64::total_cmp);
    gaps
}

#[test]
fn a_replayed_drive_is_tracked_live_as_in_simulation() {
    let _clock = CLOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    // The first 20 s of a held-out city drive (irregular samples near 10 Hz).
    let text = std::fs::read_to_string("tests/data/drives/city.csv").unwrap();
    let mut lines = text.lines();
    let mut cut = String::from(lines.next().unwrap());
    cut.push('\n');
    for l in lines {
        let t: f64 = l.split(',').next().unwrap().parse().unwrap();
        if t > 20.0 {
            break;
        }
        cut.push_str(l);
        cut.push('\n');
    }
    let drive = dir.path().join("city20.csv");
    std::fs::write(&drive, cut).unwrap();

    let platform = Platform::listen();
    let live = dir.path().join("live");
    let (child, addr) = serve(platform.socket_addr, &live, &["--duration", "21"]);
    let replay = Command::new(MCA)
        .arg("replay")
        .arg(&drive)
        .args(["--rate", "100", "--to"])
        .arg(addr.to_string())
        .output()
        .unwrap();
    assert!(replay.status.success(), "{replay:?}");
    let served = child.wait_with_output().unwrap();
    assert!(served.status.success(), "{served:?}");
    let got = platform.received();

    let gaps = check_commands(&got);
    let q = |p: f64| gaps[((p * gaps.len() as f64) as usize).min(gaps.len() - 1)];
    eprintln!(
        "MCP1 intervals over {} commands: median {:.3} ms, p1 {:.3}, p99 {:.3}, max {:.3}",
        got.len(),
        q(0.5),
        q(0.01),
        q(0.99),
        gaps.last().unwrap()
    );
    assert!((q(0.5) - 10.0).abs() < 0.5, "a command every 10 ms");
    assert!(got.len() >= 2100, "21 s at 100 Hz, then the washout");

    let s = summary(&live);
    assert_eq!(s["constraint_violations"], 0);
    assert_eq!(s["tilt_rate_exceedance_steps"], 0);
    assert_eq!(s["packets_lost"], 0);
    assert_eq!(s["final_status"], "neutral");
    assert_eq!(s["steps"].as_u64().unwrap() as usize, got.len());

    let offline = dir.path().join("offline");
    let sim = Command::new(MCA)
        .args(["simulate", "--scenario"])
        .arg(&drive)
        .args(["--preview", "none", "--solver", "generated", "--out"])
        .arg(&offline)
        .output()
        .unwrap();
    assert!(sim.status.success(), "{sim:?}");
    let (live_rmse, sim_rmse) = (
        s["tracking_rmse_total"].as_f64().unwrap(),
        summary(&offline)["rmse_total"].as_f64().unwrap(),
    );
    eprintln!(
        "RMSE live {live_rmse:.5} m/s², simulate --preview none {sim_rmse:.5}; latency median {} µs, p99 {} µs, max {} µs",
        s["latency_us_median"], s["latency_us_p99"], s["latency_us_max"]
    );
    assert!(
        (live_rmse - sim_rmse).abs() <= 0.05 * sim_rmse,
        "live {live_rmse} against {sim_rmse}"
    );
}

#[test]
fn an_input_drop_out_washes_out_then_tracking_resumes() {
    let _clock = CLOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let platform = Platform::listen();
    let (child, addr) = serve(
        platform.socket_addr,
        dir.path(),
        &["--duration", "8.5", "--scale", "1"],
    );
    // A sustained 0.8 m/s² (held by tilt) at 100 Hz for 3 s, silence for 1 s, 3 s more.
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    for i in 0..700u32 {
        let t = i as f64 * 0.01;
        let due = start + Duration::from_secs_f64(t);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        if (3.0..4.0).contains(&t) {
            continue;
        }
        let packet = mca::live::packet::encode_input(i, t, 0.8, 0.4);
        sender.send_to(&packet, addr).unwrap();
    }
    let served = child.wait_with_output().unwrap();
    assert!(served.status.success(), "{served:?}");
    let got = platform.received();
    check_commands(&got);

    // Where in the run the commands' statuses change (on the controller's clock, whose
    // start precedes the first packet by the process's start-up).
    let status: Vec<LiveStatus> = got.iter().map(|(_, c)| c.status).collect();
    let runs: Vec<(LiveStatus, usize)> = status.iter().fold(Vec::new(), |mut v, s| {
        match v.last_mut() {
            Some((last, n)) if last == s => *n += 1,
            _ => v.push((*s, 1)),
        }
        v
    });
    // The controller holds neutral until the first input; when the first packet beats its
    // first tick there is no neutral run before tracking. Either start is right.
    let lead = usize::from(runs[0].0 == LiveStatus::Neutral);
    let lead_steps = if lead == 1 { runs[0].1 } else { 0 };
    let runs = &runs[lead..];
    let kinds: Vec<LiveStatus> = runs.iter().map(|r| r.0).collect();
    assert_eq!(
        kinds,
        [
            LiveStatus::Tracking,
            LiveStatus::WashingOut,
            LiveStatus::Tracking,
            LiveStatus::WashingOut,
            LiveStatus::Neutral
        ],
        "{runs:?}"
    );
    // Tracking for the 3 s of input (to within the watchdog), washing out for the 1 s gap
    // less the watchdog's 0.1 s.
    assert!((runs[0].1 as i64 - 310).abs() <= 3, "{runs:?}");
    assert!((runs[1].1 as i64 - 90).abs() <= 3, "{runs:?}");
    // The tilt the cue held was coming back during the gap.
    let gap_start = lead_steps + runs[0].1;
    let theta = |i: usize| got[i].1.theta[0].abs();
    assert!(theta(gap_start + 85) < theta(gap_start));
    let s = summary(dir.path());
    assert_eq!(s["watchdog_events"], 2);
    assert_eq!(s["constraint_violations"], 0);
    assert_eq!(s["tilt_rate_exceedance_steps"], 0);
}

#[test]
fn sigterm_brings_the_platform_to_neutral_then_exits() {
    let _clock = CLOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let platform = Platform::listen();
    // No --duration: it runs until the signal.
    let (child, addr) = serve(platform.socket_addr, dir.path(), &["--scale", "1"]);
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    for i in 0..250u32 {
        let t = i as f64 * 0.01;
        let due = start + Duration::from_secs_f64(t);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let packet = mca::live::packet::encode_input(i, t, -1.0, 0.6);
        sender.send_to(&packet, addr).unwrap();
    }
    // Mid-cue, the input still coming: SIGTERM.
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let served = child.wait_with_output().unwrap();
    assert!(served.status.success(), "{served:?}");
    let got = platform.received();
    check_commands(&got);
    let tracked = got
        .iter()
        .filter(|(_, c)| c.status == LiveStatus::Tracking)
        .count();
    assert!(tracked > 150, "tracked {tracked} steps before the signal");
    assert_eq!(summary(dir.path())["final_status"], "neutral");
}

#[test]
fn bad_options_and_inputs_exit_2_with_one_line_naming_them() {
    let run = |args: &[&str]| {
        let out = Command::new(MCA).args(args).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (code, err) = run(&[
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--send",
        "127.0.0.1:9",
        "--horizon",
        "41",
    ]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("horizon 41") && err.lines().count() == 1,
        "{err}"
    );
    let (code, err) = run(&[
        "serve",
        "--listen",
        "127.0.0.1:0",
        "--send",
        "127.0.0.1:9",
        "--watchdog-ms",
        "0",
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--watchdog-ms"), "{err}");
    let (code, err) = run(&["serve", "--listen", "nowhere", "--send", "127.0.0.1:9"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--listen"), "{err}");
    let (code, err) = run(&["replay", "no/such/drive.csv", "--to", "127.0.0.1:9"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no/such/drive.csv"), "{err}");
    let (code, err) = run(&["replay", "step", "--to", "127.0.0.1:9", "--speed", "0"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--speed"), "{err}");
}
