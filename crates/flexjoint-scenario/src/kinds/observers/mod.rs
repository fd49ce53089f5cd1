//! The built-in observer kinds, one per file (docs/observers.md has the
//! equations and gain rules).

use flexjoint_core::{Estimate, Measurement, Observer};
use flexjoint_observers::StateObserver;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::{BuildContext, ObserverKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

// One line per file: its settings types and their `kind` strings.
builtin_kinds! { register_observer;
    none { NoObserverConfig => "none" },
    difference { DifferenceConfig => "difference" },
    high_gain { EhgoConfig => "ehgo", HgoConfig => "hgo" },
    high_gain_link { EhgoLinkConfig => "ehgo_link" },
    luenberger { LuenbergerConfig => "luenberger" },
    ekf { EkfConfig => "ekf" },
}

/// An initial estimation error `x̂(0) − x(0)` imposed on a model-based
/// observer after its reset from the first measurement (which starts it
/// with `q̂ = y₁`, `θ̂ = y₂` and zero velocities), to show convergence and
/// peaking.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateOffset {
    /// Added to q̂(0), rad or m.
    #[serde(default)]
    pub q: PerJoint,
    /// Added to q̂̇(0), rad/s or m/s.
    #[serde(default)]
    pub q_dot: PerJoint,
}

impl EstimateOffset {
    /// True when both offsets are zero.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        let zero = |p: &PerJoint| match p {
            PerJoint::All(v) => *v == 0.0,
            PerJoint::Each(v) => v.iter().all(|x| *x == 0.0),
        };
        zero(&self.q) && zero(&self.q_dot)
    }
}

/// The observer the loop runs for a model-based kind: its
/// [`ObserverKind::state_observer`] (`None` when it has none), with the
/// initial estimation error `offset` imposed after its reset. The default
/// [`ObserverKind::build`].
///
/// # Errors
/// What building the state observer reports, and
/// [`ScenarioError::Invalid`] for an offset of the wrong length.
pub fn model_based<K: ObserverKind + ?Sized>(
    kind: &K,
    offset: Option<&EstimateOffset>,
    ctx: &BuildContext<'_>,
) -> Result<Option<Box<dyn Observer>>, ScenarioError> {
    let Some(obs) = kind.state_observer(ctx)? else {
        return Ok(None);
    };
    let Some(offset) = offset.filter(|o| !o.is_zero()) else {
        return Ok(Some(Box::new(Plain(obs))));
    };
    Ok(Some(Box::new(WithInitialError {
        dq: ctx.per_joint(&offset.q, "initial_error.q")?,
        dqd: ctx.per_joint(&offset.q_dot, "initial_error.q_dot")?,
        scratch: Estimate::zeros(obs.dof()),
        inner: obs,
    })))
}

/// A model-based observer as a plain [`Observer`].
struct Plain(Box<dyn StateObserver>);

impl Observer for Plain {
    fn dof(&self) -> usize {
        self.0.dof()
    }
    fn reset(&mut self, y: &Measurement) {
        self.0.reset(y);
    }
    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        self.0.update(y, tau, dt);
    }
    fn estimate(&self) -> &Estimate {
        self.0.estimate()
    }
}

/// A model-based observer that starts with an imposed estimation error:
/// after the reset from the first measurement, `dq` and `dqd` are added to
/// q̂ and q̂̇.
struct WithInitialError {
    inner: Box<dyn StateObserver>,
    dq: DVector<f64>,
    dqd: DVector<f64>,
    scratch: Estimate,
}

impl Observer for WithInitialError {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    fn reset(&mut self, y: &Measurement) {
        self.inner.reset(y);
        self.scratch.copy_from(self.inner.estimate());
        self.scratch.q += &self.dq;
        self.scratch.qd += &self.dqd;
        self.inner.set_estimate(&self.scratch);
    }
    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        self.inner.update(y, tau, dt);
    }
    fn estimate(&self) -> &Estimate {
        self.inner.estimate()
    }
}
