//! The paper's systems, declared with `rcbf_model!`, with the nominal controllers and the true-parameter
//! trajectories θ*(t) that the examples and tests use.
#![warn(missing_docs)]

pub mod acc;
pub mod acc_unknown;
pub mod baselines;
pub mod campaign;
pub mod funnel;
pub mod joint_eval;
pub mod nonaffine;
pub mod oracle;
pub mod paper;
pub mod rng;
pub mod sampled;
pub mod scenario;
pub mod shoulder;
pub mod synthetic;
pub mod zoo;

pub use acc::{AccKnownMass, AccKnownMassAffine, CruiseController};
pub use acc_unknown::{AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka};
pub use funnel::Funnel;
pub use nonaffine::{Altitude, CompassBoat, GradeBraking, InvertedPendulum, UnicycleObstacle};
pub use shoulder::{Shoulder, ShoulderAffine};
