//! Simulation of flexible-joint robots: the native plant of paper eq. (1),
//! Runge–Kutta integrators, encoders and actuator limits, reference
//! trajectories and the sampled-data closed loop.

#![warn(missing_docs)]

mod closed_loop;
mod error;
mod integrator;
pub mod linalg;
mod plant;
mod rng;
mod sensors;
mod trajectory;

pub use closed_loop::{Bounds, ClosedLoop, Disturbance, LoopConfig, Recorder, Sample};
pub use error::SimError;
pub use integrator::{
    dormand_prince_stability, rk4_stability, Integrator, IntegratorConfig, IntegratorStats,
    OdeSystem,
};
pub use plant::{Energy, FlexibleDynamics, NativePlant};
pub use rng::NoiseRng;
pub use sensors::{Actuators, EncoderConfig, SensorConfig, Sensors};
pub use trajectory::{Constant, Fourier, Quintic, Sinusoid};
