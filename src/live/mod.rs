//! Live operation (`mca serve`, `mca replay`; DESIGN.md, "Live operation"): the controller
//! in the loop with a driving simulator or a game, telemetry in over UDP, one platform
//! command out per step on a fixed clock.
//!
//! - [`packet`]: the `MCA1` input and `MCP1` output packets;
//! - [`telemetry`]: the other input formats (BeamNG.drive's MotionSim, Live for Speed's
//!   OutSim) and how each maps to the vehicle-frame accelerations;
//! - [`controller`]: the deterministic core, a function of (input samples, clock ticks):
//!   watchdog, fade, references without preview, the generated solver, the command;
//! - [`settings`]: the live loop's settings;
//! - [`serve`]: the thin socket-and-clock shell around it;
//! - [`summary`]: the run's `summary.json`;
//! - [`replay`]: a drive streamed as `MCA1` in real time.

pub mod controller;
pub mod packet;
pub mod replay;
pub mod serve;
pub mod settings;
pub mod summary;
pub mod telemetry;

pub use controller::{Arrival, LiveController};
pub use packet::{LiveStatus, PlatformCommand, Sample};
pub use settings::{LiveSettings, NeutralTolerance, Resample};
pub use telemetry::InputFormat;
