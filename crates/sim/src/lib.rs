//! # firefront-sim: wildfire front monitoring with a team of UAVs
//!
//! The simulator of Viseras, Meissner and Marchal, "Wildfire Front Monitoring with Multiple
//! UAVs using Deep Q-Learning" (IEEE Access 2021), as specified by the project's SPEC.md. It
//! depends on no deep-learning library; the learner, the CLI and the Python package build on it.
//!
//! | module | paper | what |
//! |---|---|---|
//! | [`fire`] | §III-A, Alg. 1, eqs. 1–2 | stochastic grid fire with wind |
//! | [`timeline`] | | a whole episode's fire, simulated at reset, replayed as events |
//! | [`layout`] | | the fire's layout of SPEC §10: ignition blocks, fire breaks, κ field |
//! | [`uav`] | §III-B, eq. 3 | multi-copter and fixed-wing motion |
//! | [`sensing`] | §III-C | which cells a UAV measures |
//! | [`belief`] | §III-C, §V-A | shared belief map and coverage age |
//! | [`comm`] | §VIII | restricted communication: links, per-UAV maps and their merging |
//! | [`localisation`] | §VIII | position error: a Gauss–Markov process per UAV (SPEC §10) |
//! | [`roster`] | §VIII | team changes: a launch base, launches, UAV losses (SPEC §10) |
//! | [`scenario`] | §VIII | scenario files: `[env]` overrides with per-episode `[lo, hi]` ranges (SPEC §10) |
//! | [`observation`] | §V-B | egocentric rotated image and vector observations |
//! | [`env`](mod@env) | §III-C, §V-C | the environment: reward, fire miss (eq. 4), score (eq. 5) |
//! | [`batch`] | | many environments stepped in parallel |
//! | [`policy`] | | `still`, `random`, `heuristic` and the trait learned policies implement |
//! | [`evaluation`] | §VI, Table 5 | episodes on fixed seeds, Table 5 summary, fire-miss curve |
//! | [`picture`], [`font`] | Fig. 1 | the picture of an episode (truth, belief, UAVs), as `firefront render` and `render()` draw it |
//! | [`stats`] | | mean, standard deviation, bootstrap interval of the mean (fixed seed) |
//! | [`config`] | Table 4 | every parameter, paper preset as default |
//! | [`seeds`] | | random streams and the train / validation / test seed ranges |
//!
//! ```
//! use firefront_sim::{Env, EnvConfig, UavKind};
//! let mut env = Env::new(EnvConfig::paper(UavKind::FixedWing, 3)).unwrap();
//! env.reset(7);
//! let info = env.step(&[0, 1, 1]).unwrap();
//! assert_eq!(info.t, 0);
//! assert!(env.step(&[0, 2, 1]).is_err()); // a fixed-wing has actions 0 and 1
//! ```

pub mod batch;
pub mod belief;
pub mod comm;
pub mod config;
mod defaults;
pub mod env;
pub mod error;
pub mod evaluation;
pub mod fire;
pub mod font;
pub mod layout;
pub mod localisation;
pub mod observation;
pub mod picture;
pub mod policy;
pub mod roster;
pub mod scenario;
pub mod seeds;
pub mod sensing;
pub mod stats;
pub mod timeline;
pub mod uav;

pub use batch::EnvBatch;
pub use config::{CommConfig, EnvConfig, EpisodeConfig, FireConfig, ObservationConfig, SensorConfig, UavConfig};
pub use env::{Env, Observations, StepInfo};
pub use error::{ConfigError, EnvError};
pub use observation::ObservationShape;
pub use policy::Policy;
pub use uav::{Pose, UavKind};
