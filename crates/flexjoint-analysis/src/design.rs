//! Design conditions: how a component (a control law, an observer) reports
//! whether its gains satisfy the conditions its stability argument needs.

use crate::Finding;

/// What a component needs to state its design conditions: the sampling,
/// the joint names and the settings key its messages name.
#[derive(Debug, Clone, Copy)]
pub struct DesignContext<'a> {
    /// Control period `T`, s.
    pub period: f64,
    /// Control rate `1/T`, Hz.
    pub rate_hz: f64,
    /// Joint names, for the messages (`"?"` beyond the list).
    pub names: &'a [String],
    /// Prefix of the settings keys in the messages, e.g. `"controller"` for
    /// `controller.kv`.
    pub key: &'a str,
}

impl<'a> DesignContext<'a> {
    /// The context of a loop sampled at `period` (`rate_hz = 1/period`).
    #[must_use]
    pub fn new(period: f64, names: &'a [String], key: &'a str) -> Self {
        Self {
            period,
            rate_hz: 1.0 / period,
            names,
            key,
        }
    }

    /// Name of joint `i`, `"?"` when unknown.
    #[must_use]
    pub fn name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }

    /// The settings key `<key>.<field>`, e.g. `controller.kd`.
    #[must_use]
    pub fn key(&self, field: &str) -> String {
        format!("{}.{field}", self.key)
    }
}

/// A component that can check its own design conditions (the gain rules of
/// its stability argument) and report them as [`Finding`]s: information
/// when they hold, warnings or errors naming the setting to change when
/// they do not. An empty list means the component has no conditions to
/// report.
///
/// # Example
/// ```
/// use flexjoint_analysis::{DesignConditions, DesignContext, Finding};
///
/// /// A first-order loop `ẋ = −k x`, explicit at the period `T`: `k T < 2`.
/// struct Lag { k: f64 }
///
/// impl DesignConditions for Lag {
///     fn design_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding> {
///         let kt = self.k * ctx.period;
///         vec![if kt < 2.0 {
///             Finding::info(Finding::DESIGN, format!("k T = {kt}"))
///         } else {
///             Finding::warning(Finding::DESIGN, format!("k T = {kt} ≥ 2: lower {}", ctx.key("k")))
///         }]
///     }
/// }
///
/// let names = ["j1".to_owned()];
/// let f = Lag { k: 3e3 }.design_conditions(&DesignContext::new(1e-3, &names, "controller"));
/// assert_eq!(f[0].to_string(), "warning [design-conditions] k T = 3 ≥ 2: lower controller.k");
/// ```
pub trait DesignConditions {
    /// The findings about this component's design conditions.
    fn design_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_keys() {
        let names = vec!["a".to_owned()];
        let c = DesignContext::new(2e-3, &names, "observer");
        assert_eq!(c.name(0), "a");
        assert_eq!(c.name(3), "?");
        assert_eq!(c.key("epsilon"), "observer.epsilon");
        assert_eq!(c.rate_hz, 500.0);
    }
}
