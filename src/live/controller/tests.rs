//! The live controller's behaviours, without a socket or a wall clock.

use super::*;
use crate::metrics;
use crate::preview::Preview;
use crate::scenario;
use crate::simulate::SolverKind;

fn config(algorithm: Algorithm) -> SimConfig {
    SimConfig {
        solver: SolverKind::Generated,
        preview: Preview::None,
        ..SimConfig::reference(algorithm, 40)
    }
}

fn controller(cfg: &SimConfig, settings: LiveSettings) -> LiveController {
    LiveController::new(cfg, settings).expect("N = 40 is generated")
}

fn sample(seq: u32, t: f64, a: [f64; 2]) -> Sample {
    Sample {
        seq: Some(seq),
        t: Some(t),
        a_long: a[0],
        a_lat: a[1],
    }
}

/// Runs the controller over `drive`'s samples, one arriving just before each tick
/// unless `lost(t)`; then `extra` more ticks without input. Returns every step.
fn run(
    c: &mut LiveController,
    drive: &scenario::Drive,
    lost: impl Fn(f64) -> bool,
    extra: usize,
) -> Vec<LiveStep> {
    let dt = c.dt();
    let mut steps = Vec::new();
    for i in 0..drive.len() + extra {
        let now = i as f64 * dt;
        if i < drive.len() && !lost(now) {
            let a = [drive.a_long[i], drive.a_lat[i]];
            c.receive(Arrival {
                at: now - 1e-4,
                sample: sample(i as u32, now, a),
            });
        }
        steps.push(c.tick(now));
    }
    steps
}

fn assert_within_limits(cfg: &SimConfig, steps: &[LiveStep]) {
    for s in steps {
        assert!(
            !metrics::violates(&cfg.tuning, &s.row.plant),
            "a hard limit is exceeded at t = {}",
            s.row.t
        );
    }
}

#[test]
fn with_a_sample_every_tick_it_is_the_closed_loop_without_preview() {
    // The step scenario at k = 1, the running scale: the live core, fed the drive's own
    // samples on the clock, must run the very loop `mca simulate --preview none` runs.
    let cfg = SimConfig {
        max_steps: Some(1500),
        ..config(Algorithm::FrequencySplitting)
    };
    let drive = scenario::builtin("step", cfg.tuning.dt).unwrap();
    let drive = scenario::Drive {
        a_long: drive.a_long[..1500].to_vec(),
        a_lat: drive.a_lat[..1500].to_vec(),
        ..drive
    };
    let offline = simulate::simulate(&drive, &cfg).unwrap();
    let settings = LiveSettings {
        resume_s: 0.0,
        ..LiveSettings::default()
    };
    let mut c = controller(&cfg, settings);
    let live = run(&mut c, &drive, |_| false, 0);
    assert_eq!(live.len(), offline.trace.len());
    for (l, o) in live.iter().zip(&offline.trace) {
        assert_eq!(l.row.reference, o.reference, "t = {}", o.t);
        assert_eq!(l.row.plant, o.plant, "t = {}", o.t);
        assert_eq!(l.row.input, o.input, "t = {}", o.t);
        assert_eq!(l.command.status, LiveStatus::Tracking);
    }
}

#[test]
fn input_loss_returns_to_neutral_and_tracking_resumes() {
    for algorithm in [Algorithm::FrequencySplitting, Algorithm::Benchmark] {
        let cfg = SimConfig {
            scale: Some(1.0),
            ..config(algorithm)
        };
        let drive = scenario::builtin("step", cfg.tuning.dt).unwrap();
        let settings = LiveSettings::default();
        let (watchdog, tau) = (settings.watchdog_s, settings.return_time_s);
        let mut c = controller(&cfg, settings);
        // Silent for 1 s in the sustained part, then from 14 s to the end of the drive.
        let steps = run(&mut c, &drive, |t| (8.0..9.0).contains(&t) || t >= 14.0, 0);
        assert_within_limits(&cfg, &steps);
        let at = |t: f64| &steps[(t / cfg.tuning.dt).round() as usize];
        let status = |t: f64| at(t).command.status;
        assert_eq!(status(7.9), LiveStatus::Tracking);
        // The watchdog trips within its time (plus a tick) of the last sample, at 7.99 s.
        assert_eq!(status(7.99 + watchdog - 0.01), LiveStatus::Tracking);
        assert_eq!(status(7.99 + watchdog + 0.01), LiveStatus::WashingOut);
        // On the way back: the tilt the sustained cue held shrinks.
        let tilt = |t: f64| at(t).command.theta[0].abs();
        assert!(
            tilt(8.99) < 0.8 * tilt(8.1),
            "{algorithm:?}: {} -> {}",
            tilt(8.1),
            tilt(8.99)
        );
        // Samples again: tracking, the cue fading back in.
        assert_eq!(status(9.05), LiveStatus::Tracking);
        assert!(at(9.05).gain > 0.0 && at(9.05).gain < 1.0);
        assert_eq!(at(10.0).gain, 1.0);
        // The long silence: neutral within 12 time constants, and it stays there.
        let neutral_from = steps
            .iter()
            .position(|s| s.row.t > 14.0 && s.command.status == LiveStatus::Neutral)
            .expect("reaches neutral");
        assert!(
            steps[neutral_from].row.t < 14.0 + watchdog + 12.0 * tau,
            "{algorithm:?}: neutral at {} s",
            steps[neutral_from].row.t
        );
        assert!(steps[neutral_from..]
            .iter()
            .all(|s| s.command.status == LiveStatus::Neutral));
        assert_eq!(c.counts().watchdog_events, 2);
    }
}

#[test]
fn shutdown_ends_at_neutral_within_every_limit() {
    let cfg = SimConfig {
        scale: Some(1.0),
        ..config(Algorithm::FrequencySplitting)
    };
    let drive = scenario::builtin("slalom", cfg.tuning.dt).unwrap();
    let mut c = controller(&cfg, LiveSettings::default());
    let dt = c.dt();
    let mut steps = Vec::new();
    for i in 0..3000 {
        let now = i as f64 * dt;
        if i == 1000 {
            c.stop(); // mid-slalom, the input still coming
        }
        c.receive(Arrival {
            at: now - 1e-4,
            sample: sample(i, now, [drive.a_long[i as usize], drive.a_lat[i as usize]]),
        });
        steps.push(c.tick(now));
        if c.stopped() {
            break;
        }
    }
    assert!(c.stopped(), "not at neutral 20 s after the stop");
    assert_within_limits(&cfg, &steps);
    let last = steps.last().unwrap().command;
    assert_eq!(last.status, LiveStatus::Neutral);
    assert!(last.s.iter().all(|s| s.abs() <= 1e-3));
    assert!(steps[1000..]
        .iter()
        .all(|s| s.command.status != LiveStatus::Tracking));
}

#[test]
fn the_classical_washout_live_is_its_closed_loop_and_returns_to_neutral_on_input_loss() {
    let cfg = SimConfig {
        cueing: Cueing::Classical,
        scale: Some(1.0),
        ..config(Algorithm::FrequencySplitting)
    };
    let drive = scenario::builtin("step", cfg.tuning.dt).unwrap();
    let offline = simulate::simulate(&drive, &cfg).unwrap();
    let settings = LiveSettings {
        resume_s: 0.0,
        ..LiveSettings::default()
    };
    let mut c = controller(&cfg, settings.clone());
    let live = run(&mut c, &drive, |_| false, 0);
    for (l, o) in live.iter().zip(&offline.trace) {
        assert_eq!(l.row.plant, o.plant, "t = {}", o.t);
        assert_eq!(l.row.input, o.input, "t = {}", o.t);
    }
    // Silent from 8 s (mid-cue): the return to neutral, within every limit.
    let mut c = controller(&cfg, settings);
    let steps = run(&mut c, &drive, |t| t >= 8.0, 6000);
    assert_within_limits(&cfg, &steps);
    let neutral_from = steps
        .iter()
        .position(|s| s.row.t > 8.0 && s.command.status == LiveStatus::Neutral)
        .expect("reaches neutral");
    assert!(
        steps[neutral_from].row.t < 8.0 + 0.1 + 12.0 * 0.5,
        "neutral at {} s",
        steps[neutral_from].row.t
    );
    assert!(steps[neutral_from..]
        .iter()
        .all(|s| s.command.status == LiveStatus::Neutral));
}

#[test]
fn the_newest_sample_counts_and_old_ones_are_dropped() {
    let cfg = config(Algorithm::FrequencySplitting);
    let mut c = controller(&cfg, LiveSettings::default());
    let arrive = |c: &mut LiveController, seq, at, a| {
        c.receive(Arrival {
            at,
            sample: sample(seq, at, [a, -a]),
        })
    };
    arrive(&mut c, 1, 0.001, 1.0);
    arrive(&mut c, 2, 0.002, 2.0);
    let s = c.tick(0.01);
    assert_eq!(s.a_veh, [2.0, -2.0]);
    assert_eq!(s.first_use_of, Some(0.002));
    assert_eq!(c.tick(0.02).first_use_of, None, "used once");
    arrive(&mut c, 2, 0.021, 9.0); // a duplicate
    arrive(&mut c, 1, 0.022, 9.0); // reordered
    arrive(&mut c, 5, 0.023, 3.0); // 3 and 4 lost
    assert_eq!(c.tick(0.03).a_veh, [3.0, -3.0]);
    let counts = c.counts();
    assert_eq!(
        (counts.packets_in, counts.packets_stale, counts.packets_lost),
        (5, 2, 2)
    );

    // Linear: one input period late, between the two newest samples; flipped axes.
    let settings = LiveSettings {
        resample: Resample::Linear,
        flip: [false, true],
        ..LiveSettings::default()
    };
    let mut c = controller(&cfg, settings);
    arrive(&mut c, 0, 0.0, 0.0);
    arrive(&mut c, 1, 0.05, 1.0);
    let a = c.tick(0.075).a_veh;
    assert!(
        (a[0] - 0.5).abs() < 1e-12 && (a[1] - 0.5).abs() < 1e-12,
        "{a:?}"
    );
}

#[test]
fn before_any_input_the_platform_idles_at_neutral() {
    let cfg = config(Algorithm::FrequencySplitting);
    let mut c = controller(&cfg, LiveSettings::default());
    for i in 0..50 {
        let s = c.tick(i as f64 * 0.01);
        assert_eq!(s.command.status, LiveStatus::Neutral);
        assert_eq!(s.command.s, [0.0; 2]);
        assert_eq!(s.command.theta, [0.0; 2]);
        let neutral = Hexapod::new(Geometry::default()).neutral_length;
        assert!(s.command.legs.iter().all(|l| (l - neutral).abs() < 1e-12));
    }
}
