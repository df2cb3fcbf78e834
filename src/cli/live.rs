//! The live commands: `serve` (the controller on UDP) and `replay` (a drive streamed to it).

use super::args::*;
use super::error::Error;
use super::offline::{create_out, load_tuning};
use mca::preview::Preview;
use mca::simulate::{SimConfig, SolverKind};
use mca::{trace, Algorithm};
use std::io::Write;
use std::path::{Path, PathBuf};

/// `mca serve`: the live controller on UDP until `--duration` or a signal.
pub(crate) fn serve_cmd(a: &ServeArgs) -> Result<(), Error> {
    use mca::live::serve::{self, Endpoints};
    use mca::live::{InputFormat, LiveController};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    let tuning = load_tuning(a.tuning.as_deref())?;
    check_serve_args(a)?;
    let (cueing, algorithm) = a.algorithm.split();
    let cfg = SimConfig {
        cueing,
        algorithm,
        horizon: a.horizon,
        solver: SolverKind::Generated,
        scale: a.scale,
        preview: Preview::None,
        ..SimConfig::reference(Algorithm::FrequencySplitting, a.horizon)
    };
    let cfg = SimConfig { tuning, ..cfg };
    let format = match a.input {
        InputArg::Mca1 => InputFormat::Mca1,
        InputArg::Beamng => InputFormat::BeamNg,
        InputArg::Outsim => InputFormat::OutSim,
    };
    let ends = Endpoints {
        listen: a.listen,
        send: a.send,
        format,
        duration: a.duration,
    };
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(&stop)?;
    let controller = LiveController::new(&cfg, live_settings(a)).map_err(|e| Error::Usage(e.0))?;
    let socket = serve::bind(a.listen).map_err(|e| Error::Usage(e.to_string()))?;
    let listened = socket.local_addr().map_or(a.listen, |l| l);
    println!(
        "mca serve: listening on {listened} ({}), sending MCP1 to {} every {} s",
        format.as_str(),
        a.send,
        cfg.tuning.dt
    );
    let _ = std::io::stdout().flush();
    let run =
        serve::serve(socket, &ends, controller, stop).map_err(|e| Error::Usage(e.to_string()))?;
    let name = format!("live {} {listened}", format.as_str());
    let summary = mca::live::summary::LiveSummary::new(&run, &cfg, format, &name);
    if let Some(dir) = &a.out {
        write_live_run(dir, &run, &summary)?;
    }
    let s = &summary;
    println!(
        "mca serve: {} steps, {} packets in ({} lost, {} invalid), {} watchdog events, {} deadline misses; latency median {:.0} µs, p99 {:.0} µs; rmse total {:.4} m/s²; hard-limit violations {}; tilt-rate exceedance {} steps; ended {}",
        s.run.steps,
        s.packets_in,
        s.packets_lost,
        s.packets_invalid,
        s.watchdog_events,
        s.run.deadline_misses,
        s.latency_us_median,
        s.latency_us_p99,
        s.run.rmse_total,
        s.run.constraint_violations,
        s.run.tilt_rate_exceedance_steps,
        s.final_status
    );
    Ok(())
}

/// `mca serve`'s numeric options, each finite and in its range.
fn check_serve_args(a: &ServeArgs) -> Result<(), Error> {
    if let Some(k) = a.scale {
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::Usage(format!(
                "--scale {k}: must be a finite number > 0"
            )));
        }
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::Usage(format!(
                "--duration {d}: must be a finite number of seconds > 0"
            )));
        }
    }
    if !(a.watchdog_ms.is_finite() && a.watchdog_ms > 0.0) {
        return Err(Error::Usage(format!(
            "--watchdog-ms {}: must be a finite number > 0",
            a.watchdog_ms
        )));
    }
    if !(a.resume_s.is_finite() && a.resume_s >= 0.0) {
        return Err(Error::Usage(format!(
            "--resume-s {}: must be a finite number ≥ 0",
            a.resume_s
        )));
    }
    if !(a.return_time_s.is_finite() && a.return_time_s > 0.0) {
        return Err(Error::Usage(format!(
            "--return-time-s {}: must be a finite number > 0",
            a.return_time_s
        )));
    }
    Ok(())
}

/// The live controller's settings from `mca serve`'s options.
fn live_settings(a: &ServeArgs) -> mca::live::LiveSettings {
    use mca::live::{LiveSettings, Resample};
    LiveSettings {
        watchdog_s: a.watchdog_ms * 1e-3,
        resume_s: a.resume_s,
        return_time_s: a.return_time_s,
        resample: match a.resample {
            ResampleArg::Hold => Resample::Hold,
            ResampleArg::Linear => Resample::Linear,
        },
        flip: [
            a.flip.contains(&AxisArg::Long),
            a.flip.contains(&AxisArg::Lat),
        ],
        ..LiveSettings::default()
    }
}

/// SIGINT and SIGTERM set `stop` (the platform then washes out to neutral); a second signal
/// while it washes out ends the process at once.
fn stop_on_signals(stop: &std::sync::Arc<std::sync::atomic::AtomicBool>) -> Result<(), Error> {
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let registered = signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone())
            .and_then(|_| signal_hook::flag::register(sig, stop.clone()));
        if let Err(e) = registered {
            return Err(Error::Output {
                path: PathBuf::from("signal handler"),
                source: e,
            });
        }
    }
    Ok(())
}

/// Writes a live run's `trace.csv` (with the live status, gain and scale per step) and
/// `summary.json` into `dir`.
fn write_live_run(
    dir: &Path,
    run: &mca::live::serve::LiveRun,
    summary: &mca::live::summary::LiveSummary,
) -> Result<(), Error> {
    create_out(dir)?;
    let path = dir.join("trace.csv");
    let steps = &run.steps;
    trace::write_trace_with(&path, &run.rows(), &["live_status", "gain", "scale"], |i| {
        vec![
            steps[i].command.status.as_str().to_string(),
            format!("{:.6}", steps[i].gain),
            format!("{:.6}", steps[i].scale),
        ]
    })
    .map_err(|source| Error::Output {
        path: path.clone(),
        source,
    })?;
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other);
    text.and_then(|t| std::fs::write(&path, t + "\n"))
        .map_err(|source| Error::Output { path, source })
}

/// `mca replay`: a drive file streamed as `MCA1` packets in real time.
pub(crate) fn replay_cmd(
    drive: &str,
    to: std::net::SocketAddr,
    rate: Option<f64>,
    speed: f64,
) -> Result<(), Error> {
    use std::sync::atomic::AtomicBool;
    if let Some(r) = rate {
        if !(r.is_finite() && r > 0.0 && r <= 10_000.0) {
            return Err(Error::Usage(format!(
                "--rate {r}: must be a rate in Hz in (0, 10000]"
            )));
        }
    }
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::Usage(format!(
            "--speed {speed}: must be a finite number > 0"
        )));
    }
    let samples = mca::live::replay::samples(drive, rate)?;
    let stop = AtomicBool::new(false);
    let sent =
        mca::live::replay::replay(&samples, to, speed, &stop).map_err(|source| Error::Output {
            path: PathBuf::from(format!("--to {to}")),
            source,
        })?;
    println!("mca replay: sent {sent} MCA1 packets of {drive} to {to}");
    Ok(())
}
