//! `summary.json` of a live run: the keys of `mca simulate` that apply (over the steps the
//! controller ran, against the references it built from the input) and the live keys of
//! DESIGN.md.

use super::controller::InputCounts;
use super::packet::LiveStatus;
use super::serve::{LiveRun, LoopTiming};
use super::telemetry::InputFormat;
use crate::metrics::{self, Summary};
use crate::scenario::Drive;
use crate::simulate::SimConfig;
use serde::Serialize;
use std::collections::BTreeMap;

/// `summary.json` of `mca serve`.
#[derive(Clone, Debug, Serialize)]
pub struct LiveSummary {
    /// The simulate keys (`deadline_misses` here counts the steps whose command left later
    /// than the deadline after their tick, whatever made it late).
    #[serde(flatten)]
    pub run: Summary,
    /// Input format.
    pub input_format: String,
    /// Samples received.
    pub packets_in: u64,
    /// Samples missing by sequence number (`MCA1` only).
    pub packets_lost: u64,
    /// Samples dropped as older than one already received.
    pub packets_stale: u64,
    /// Datagrams that were not samples of the format.
    pub packets_invalid: u64,
    /// Times the input was found lost (no sample for the watchdog's time).
    pub watchdog_events: u64,
    /// From a sample's arrival to the send of the first command that used it: median, µs.
    pub latency_us_median: f64,
    /// 99th percentile of the latency, µs.
    pub latency_us_p99: f64,
    /// Longest latency, µs.
    pub latency_us_max: f64,
    /// From each tick to its command's send: median, µs (the loop's jitter and work).
    pub send_delay_us_median: f64,
    /// 99th percentile of the send delay, µs.
    pub send_delay_us_p99: f64,
    /// Longest send delay, µs.
    pub send_delay_us_max: f64,
    /// Specific-force RMSE over the steps that tracked the input (status 0), both axes
    /// combined, m/s²: what compares with `mca simulate --preview none` on the same drive.
    pub tracking_rmse_total: f64,
    /// Steps per live status (`tracking`, `washing_out`, `neutral`, `fallback`).
    pub live_status_counts: BTreeMap<String, usize>,
    /// The last step's live status (`neutral` after a complete shutdown).
    pub final_status: String,
}

impl LiveSummary {
    /// Summarizes `run` of the configuration `cfg` reading `format`; `name` names the input.
    pub fn new(run: &LiveRun, cfg: &SimConfig, format: InputFormat, name: &str) -> Self {
        let rows = run.rows();
        // The input as the controller saw it, on its clock.
        let drive = Drive {
            name: name.to_string(),
            t0: 0.0,
            dt: cfg.tuning.dt,
            a_long: run.steps.iter().map(|s| s.a_veh[0]).collect(),
            a_lat: run.steps.iter().map(|s| s.a_veh[1]).collect(),
            default_scale: 1.0,
            timing: None,
        };
        let scale = run.steps.last().map_or(f64::NAN, |s| s.scale);
        let mut summary = metrics::summarize(&drive, cfg, scale, &rows, None);
        let t: &LoopTiming = &run.timing;
        summary.deadline_misses = t.deadline_misses;
        let c: InputCounts = run.counts;
        let [latency_us_median, latency_us_p99, latency_us_max] = LoopTiming::stats(&t.latency_us);
        let [send_delay_us_median, send_delay_us_p99, send_delay_us_max] =
            LoopTiming::stats(&t.send_delay_us);
        let mut live_status_counts = BTreeMap::new();
        for s in &run.steps {
            *live_status_counts
                .entry(s.command.status.as_str().to_string())
                .or_insert(0) += 1;
        }
        let tracking: Vec<_> = run
            .steps
            .iter()
            .filter(|s| s.command.status == LiveStatus::Tracking)
            .map(|s| &s.row)
            .collect();
        let axis =
            |ax: usize| metrics::rms(tracking.iter().map(|r| r.plant[ax].f - r.reference[ax].0));
        Self {
            run: summary,
            tracking_rmse_total: axis(0).hypot(axis(1)),
            input_format: format.as_str().into(),
            packets_in: c.packets_in,
            packets_lost: c.packets_lost,
            packets_stale: c.packets_stale,
            packets_invalid: t.packets_invalid,
            watchdog_events: c.watchdog_events,
            latency_us_median,
            latency_us_p99,
            latency_us_max,
            send_delay_us_median,
            send_delay_us_p99,
            send_delay_us_max,
            live_status_counts,
            final_status: run
                .steps
                .last()
                .map_or("none", |s| s.command.status.as_str())
                .into(),
        }
    }
}
