//! The live controller's deterministic core: a function of the input samples (with their
//! arrival times) and the clock ticks, with no socket and no wall clock, so every behaviour
//! of `mca serve` is tested here without either.
//!
//! At each tick (the tuning's dt):
//!
//! 1. **Input on the clock.** The newest sample is held (`hold`, no added delay), or the two
//!    newest are interpolated one input period late (`linear`, no staircase).
//! 2. **Watchdog.** With no sample for `watchdog_s` the input counts as lost, and the MPC
//!    is given a return to neutral to track instead of the cue: over its horizon, the
//!    motion of each chain (surge, sway, pitch, roll) from its present state under the
//!    feedback `j = −(p³ s + 3p² v + 3p a)` that places a triple pole at `−p = −1/τ`
//!    (`return_time_s`), as `â_k = a_k`, `Ĝ_k = g θ_k`, `f̂_k = â_k + Ĝ_k`, tracked by the
//!    frequency-splitting MPC of the same horizon whatever the algorithm (the benchmark
//!    tracks only the sum f̂, which does not say where the platform goes). It starts from
//!    the state the platform is in, so the motion stays smooth, and the MPC keeps every limit
//!    while it follows (status 1, then 2 once at neutral). The split filter is fed zero
//!    meanwhile. When samples come again the cue fades back in over `resume_s` (a gain rising
//!    from 0 to 1; status 0).
//! 3. **References without preview** (`crate::preview`): f̂ = gain · k · a_veh with a fixed
//!    scale or the running one, the causal split Ĝ = LP(f̂), â = f̂ − Ĝ, and the hold
//!    prediction over the horizon.
//!    With `--algorithm classical` the classical washout (`crate::classical`) is the
//!    engine instead, on the present f̂; the return to neutral is the same as above (the
//!    filter's own washout on a zero cue would take tens of seconds), and the filter starts
//!    again from rest when samples come back.
//! 4. **The step**: the generated solver on the state of the controller's own model of the
//!    platform (the commanded motion, integrated exactly), one command per tick whatever the
//!    solver returns (its safe command when not exact: status 3).
//! 5. **The platform command**: the model's pose and specific force at the end of the step
//!    (the set-point a position-servoed platform follows), with the hexapod's leg lengths.
//!
//! Shutdown ([`LiveController::stop`]) returns to neutral the same way and ends there.

use super::packet::{LiveStatus, PlatformCommand, Sample};
use super::settings::{LiveSettings, Resample};
use crate::classical::ClassicalWashout;
use crate::filter::{FilterState, LowPass};
use crate::hexapod::{Geometry, Hexapod, Pose};
use crate::plant::{AxisOutput, ModelPlant, Plant};
use crate::preview::RunningScale;
use crate::simulate::{self, Cueing, NotAvailable, SimConfig, StepOutcome, TraceRow};
use crate::solver::StepSolver;
use mca_codegen::{Algorithm, AxisPreview, Formulation, StepInput};
use mca_runtime::{Chain, ChainState, GRAVITY};
use std::time::Instant;

/// A sample with its arrival time on the controller's clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arrival {
    /// Arrival time, s since start.
    pub at: f64,
    /// The sample.
    pub sample: Sample,
}

/// What the input did so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InputCounts {
    /// Samples received (valid packets).
    pub packets_in: u64,
    /// Samples the sequence numbers show missing (`MCA1` only).
    pub packets_lost: u64,
    /// Samples dropped because they were older than one already received (duplicates or
    /// reordered: by sequence number, else by the sender's time).
    pub packets_stale: u64,
    /// Times the watchdog found the input lost.
    pub watchdog_events: u64,
}

/// One tick's result.
#[derive(Clone, Debug)]
pub struct LiveStep {
    /// The command to send.
    pub command: PlatformCommand,
    /// The step as the trace records it.
    pub row: TraceRow,
    /// The vehicle acceleration `[long, lat]` the step used (after resampling and flips,
    /// before the gain and the scale), m/s².
    pub a_veh: [f64; 2],
    /// The cue's gain, 0..1.
    pub gain: f64,
    /// The scale k.
    pub scale: f64,
    /// Arrival time of the newest sample if this is the first step that used it (for the
    /// latency from arrival to command).
    pub first_use_of: Option<f64>,
}

/// What computes the commands.
enum Engine {
    /// The MPC's generated solver, and the frequency-splitting one that tracks the return
    /// to neutral when the algorithm is another.
    Mpc {
        solver: Box<dyn StepSolver>,
        returning: Option<Box<dyn StepSolver>>,
        /// Whether the last step was solved by `returning`.
        was_returning: bool,
    },
    /// The classical washout, and the frequency-splitting MPC that tracks the return to
    /// neutral (the filter's own washout on a zero cue takes tens of seconds).
    Classical {
        washout: Box<ClassicalWashout>,
        returning: Box<dyn StepSolver>,
        /// Whether the last step was solved by `returning`.
        was_returning: bool,
    },
}

/// The live controller (see the module documentation).
pub struct LiveController {
    settings: LiveSettings,
    form: Formulation,
    dt: f64,
    deadline_us: f64,
    engine: Engine,
    plant: ModelPlant,
    chain: Chain,
    hexapod: Hexapod,
    /// The running scale, unless the scale is fixed.
    running: Option<RunningScale>,
    k: f64,
    split: [FilterState; 2],
    latest: Option<Arrival>,
    previous: Option<Arrival>,
    latest_used: bool,
    last_seq: Option<u32>,
    last_t: Option<f64>,
    counts: InputCounts,
    input_live: bool,
    gain: f64,
    stopping: bool,
    last_status: LiveStatus,
    seq: u32,
}

impl LiveController {
    /// A controller at rest at neutral for the run `cfg` (its tuning, algorithm, horizon and
    /// scale: `cfg.scale`, else the tuning's, else the running scale), with its generated
    /// solvers.
    pub fn new(cfg: &SimConfig, settings: LiveSettings) -> Result<Self, NotAvailable> {
        let fs = SimConfig {
            algorithm: Algorithm::FrequencySplitting,
            ..cfg.clone()
        };
        let fs_solver = || simulate::generated_solver_with(&fs, simulate::online_settings(cfg));
        let engine = match (cfg.cueing, cfg.algorithm) {
            (Cueing::Classical, _) => Engine::Classical {
                washout: Box::new(simulate::classical_washout(cfg)),
                returning: fs_solver()?,
                was_returning: false,
            },
            (Cueing::Mpc, algorithm) => Engine::Mpc {
                solver: simulate::generated_solver(cfg)?,
                returning: match algorithm {
                    Algorithm::FrequencySplitting => None,
                    _ => Some(fs_solver()?),
                },
                was_returning: false,
            },
        };
        let tuning = &cfg.tuning;
        let dt = tuning.dt;
        let form = Formulation::new(tuning, cfg.algorithm, cfg.horizon)
            .with_soft_tilt_rate(cfg.soft_tilt_rate());
        let lp = LowPass::butterworth(tuning.filter.order, tuning.filter.cutoff_hz, dt);
        let running = match cfg.scale.or(tuning.scaling.k) {
            Some(_) => None,
            None => Some(RunningScale::new(tuning, dt)),
        };
        let k = match &running {
            Some(r) => r.scale(),
            None => cfg.scale.or(tuning.scaling.k).unwrap_or(1.0),
        };
        Ok(Self {
            settings,
            form,
            dt,
            deadline_us: tuning.deadline_us(),
            engine,
            plant: ModelPlant::new(dt),
            chain: Chain::new(dt),
            hexapod: Hexapod::new(Geometry::default()),
            running,
            k,
            split: [lp.start(0.0), lp.start(0.0)],
            latest: None,
            previous: None,
            latest_used: true,
            last_seq: None,
            last_t: None,
            counts: InputCounts::default(),
            input_live: false,
            gain: 0.0,
            stopping: false,
            last_status: LiveStatus::Neutral,
            seq: 0,
        })
    }

    /// Takes a sample that arrived (in order of arrival). Samples older than one already
    /// taken are dropped; gaps in `MCA1`'s sequence numbers count as lost.
    pub fn receive(&mut self, arrival: Arrival) {
        self.counts.packets_in += 1;
        let s = arrival.sample;
        if let Some(seq) = s.seq {
            if let Some(last) = self.last_seq {
                let ahead = seq.wrapping_sub(last) as i32;
                if ahead <= 0 {
                    self.counts.packets_stale += 1;
                    return;
                }
                self.counts.packets_lost += (ahead - 1) as u64;
            }
            self.last_seq = Some(seq);
        } else if let (Some(t), Some(last)) = (s.t, self.last_t) {
            if t <= last {
                self.counts.packets_stale += 1;
                return;
            }
        }
        if s.t.is_some() {
            self.last_t = s.t;
        }
        self.previous = self.latest;
        self.latest = Some(arrival);
        self.latest_used = false;
    }

    /// Starts the shutdown: the platform returns to neutral (see the module documentation).
    pub fn stop(&mut self) {
        self.stopping = true;
    }

    /// Whether a shutdown has brought the platform to neutral.
    pub fn stopped(&self) -> bool {
        self.stopping && self.last_status == LiveStatus::Neutral
    }

    /// What the input did so far.
    pub fn counts(&self) -> InputCounts {
        self.counts
    }

    /// The tuning's sample time, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The step deadline (the tuning's `deadline_us`), µs.
    pub fn deadline_us(&self) -> f64 {
        self.deadline_us
    }

    /// The settings.
    pub fn settings(&self) -> &LiveSettings {
        &self.settings
    }

    /// One controller step at `now` (s since start).
    pub fn tick(&mut self, now: f64) -> LiveStep {
        let fresh = self
            .latest
            .is_some_and(|a| now - a.at <= self.settings.watchdog_s);
        if self.input_live && !fresh {
            self.counts.watchdog_events += 1;
        }
        self.input_live = fresh;
        let tracking = fresh && !self.stopping;
        let rate = if self.settings.resume_s > 0.0 {
            self.dt / self.settings.resume_s
        } else {
            1.0
        };
        self.gain = if tracking {
            (self.gain + rate).min(1.0)
        } else {
            0.0
        };

        let a_veh = self.input_at(now);
        if tracking {
            if let Some(r) = &mut self.running {
                self.k = r.push(a_veh);
            }
        }
        let before = self.plant.output();
        let mut reference = [(0.0, 0.0, 0.0); 2];
        let mut preview: [AxisPreview; 2] = Default::default();
        let n = self.form.n;
        for ax in 0..2 {
            let f = self.gain * (self.k * a_veh[ax]);
            let g = self.split[ax].push(f);
            let a = f - g;
            if tracking {
                reference[ax] = (f, a, g);
                preview[ax] = AxisPreview {
                    f: vec![f; n],
                    a: vec![a; n],
                    g: vec![g; n],
                };
            } else {
                let (now_ref, ahead) = self.return_to_neutral(&before[ax]);
                reference[ax] = now_ref;
                preview[ax] = ahead;
            }
        }

        let input = StepInput {
            x0: [before[0].state(), before[1].state()],
            preview,
        };
        let step = self.solve(&input, tracking);
        self.plant.step(step.command);
        let after = self.plant.output();

        let status = if !step.status.is_solved() {
            LiveStatus::Fallback
        } else if tracking {
            LiveStatus::Tracking
        } else if self.gain == 0.0 && self.settings.neutral.holds(&after) {
            LiveStatus::Neutral
        } else {
            LiveStatus::WashingOut
        };
        self.last_status = status;

        let first_use_of = match self.latest {
            Some(a) if fresh && !self.latest_used => {
                self.latest_used = true;
                Some(a.at)
            }
            _ => None,
        };
        let command = PlatformCommand {
            seq: self.seq,
            t: now,
            status,
            s: [after[0].trans.p, after[1].trans.p],
            theta: [after[0].tilt.p, after[1].tilt.p],
            f: [after[0].f, after[1].f],
            legs: self.legs(&after),
        };
        self.seq = self.seq.wrapping_add(1);
        LiveStep {
            command,
            row: step.row(now, reference, before),
            a_veh,
            gain: self.gain,
            scale: self.k,
            first_use_of,
        }
    }

    /// The engine's step on `input` (the present cue first in its preview): the cueing
    /// algorithm's while `tracking`, else the return to neutral's.
    fn solve(&mut self, input: &StepInput, tracking: bool) -> StepOutcome {
        let form = &self.form;
        match &mut self.engine {
            Engine::Classical {
                washout,
                returning,
                was_returning,
            } => {
                if tracking == *was_returning {
                    // Each starts afresh: the solver's warm start and the filters' state
                    // are from before the switch.
                    if tracking {
                        washout.reset();
                    } else {
                        returning.reset();
                    }
                    *was_returning = !tracking;
                }
                if !tracking {
                    return mpc_step(form, returning.as_mut(), input);
                }
                let started = Instant::now();
                let f_hat = [input.preview[0].f[0], input.preview[1].f[0]];
                let step = washout.step(f_hat, &input.x0);
                StepOutcome::classical(
                    step.command,
                    step.feasible,
                    started.elapsed().as_secs_f64() * 1e6,
                )
            }
            Engine::Mpc {
                solver,
                returning,
                was_returning,
            } => {
                let use_returning = !tracking && returning.is_some();
                let solver = match (returning, use_returning) {
                    (Some(r), true) => r,
                    _ => solver,
                };
                if use_returning != *was_returning {
                    // Its warm start is from before the switch.
                    solver.reset();
                    *was_returning = use_returning;
                }
                mpc_step(form, solver.as_mut(), input)
            }
        }
    }

    /// The return to neutral of one axis from its state `out` over the horizon (see the
    /// module documentation): the references now `(f̂, â, Ĝ)` and ahead.
    fn return_to_neutral(&self, out: &AxisOutput) -> ((f64, f64, f64), AxisPreview) {
        let p = 1.0 / self.settings.return_time_s;
        let gain = [p * p * p, 3.0 * p * p, 3.0 * p];
        let feedback = |x: &ChainState| -(gain[0] * x.p + gain[1] * x.v + gain[2] * x.a);
        let (mut trans, mut tilt) = (out.trans, out.tilt);
        let n = self.form.n;
        let mut ahead = AxisPreview {
            f: Vec::with_capacity(n),
            a: Vec::with_capacity(n),
            g: Vec::with_capacity(n),
        };
        for _ in 0..n {
            trans = self.chain.step(trans, feedback(&trans));
            tilt = self.chain.step(tilt, feedback(&tilt));
            let (a, g) = (trans.a, GRAVITY * tilt.p);
            ahead.f.push(a + g);
            ahead.a.push(a);
            ahead.g.push(g);
        }
        let (a, g) = (out.trans.a, GRAVITY * out.tilt.p);
        ((a + g, a, g), ahead)
    }

    /// The vehicle acceleration at `now` from the samples so far (zero before the first).
    fn input_at(&self, now: f64) -> [f64; 2] {
        let Some(latest) = self.latest else {
            return [0.0; 2];
        };
        let l = latest.sample;
        let mut a = [l.a_long, l.a_lat];
        if let (Resample::Linear, Some(prev)) = (self.settings.resample, self.previous) {
            let p = prev.sample;
            let period = match (p.t, l.t) {
                (Some(tp), Some(tl)) => tl - tp,
                _ => latest.at - prev.at,
            };
            if period > 0.0 {
                let w = ((now - latest.at) / period).clamp(0.0, 1.0);
                a = [
                    p.a_long + w * (l.a_long - p.a_long),
                    p.a_lat + w * (l.a_lat - p.a_lat),
                ];
            }
        }
        for (v, flip) in a.iter_mut().zip(self.settings.flip) {
            if flip {
                *v = -*v;
            }
        }
        a
    }

    /// The hexapod's leg lengths at the model's pose (head point: surge, sway, roll = the
    /// lateral tilt, pitch = minus the longitudinal tilt, as the emulator maps them).
    fn legs(&self, out: &[AxisOutput; 2]) -> [f64; 6] {
        let pose = Pose::new(
            out[0].trans.p,
            out[1].trans.p,
            0.0,
            out[1].tilt.p,
            -out[0].tilt.p,
            0.0,
        );
        let l = self.hexapod.leg_lengths(&pose);
        [l[0], l[1], l[2], l[3], l[4], l[5]]
    }
}

/// One step of an MPC solver, with the tilt-rate slack it planned in soft mode.
fn mpc_step(form: &Formulation, solver: &mut dyn StepSolver, input: &StepInput) -> StepOutcome {
    let step = solver.step(input);
    let max_slack = solver.planned_slack(form, input);
    StepOutcome::mpc(step, max_slack)
}

#[cfg(test)]
mod tests;
