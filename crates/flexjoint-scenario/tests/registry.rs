//! Component kinds from outside the crate: a controller kind registered by
//! the user runs from scenario text; unknown kinds and bad settings are one
//! line naming the file, the key and the value.

use std::path::Path;

use flexjoint_core::{ControlInput, Controller, Error};
use flexjoint_scenario::{
    build, run, BuildContext, ControllerKind, PerJoint, Registry, Scenario, ScenarioError,
};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// `kind = "hold"`: a constant motor torque per joint.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Hold {
    torque: PerJoint,
}

struct HoldController(DVector<f64>);

impl Controller for HoldController {
    fn dof(&self) -> usize {
        self.0.len()
    }
    fn reset(&mut self) {}
    fn compute(&mut self, _: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        tau.copy_from(&self.0);
        Ok(())
    }
}

impl ControllerKind for Hold {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        Ok(Box::new(HoldController(
            ctx.per_joint(&self.torque, "torque")?,
        )))
    }
}

const TEXT: &str = r#"
robot = "../rcmm.toml"
duration = 0.05
control_rate_hz = 1000.0
[controller]
kind = "hold"
torque = [0.0, 0.0, 0.01]
"#;

fn dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/rcmm/scenarios")
}

fn registry() -> Registry {
    let mut r = Registry::builtin();
    r.register_controller::<Hold>("hold");
    r
}

#[test]
fn a_registered_kind_runs_from_scenario_text() {
    let s = Scenario::from_toml_str(TEXT, "hold.toml", &[]).unwrap();
    let mut b = registry().build(s, &dir(), "hold.toml").unwrap();
    let out = run(&mut b, &mut |_| {}).unwrap();
    assert!(out.error.is_none(), "{:?}", out.error);
    // the controller held the commanded torque on every sample
    let tau_d3 = out.trace.column("tau", 2).unwrap();
    let tau_q1 = out.trace.column("tau", 0).unwrap();
    assert_eq!(tau_d3.len(), out.trace.len());
    assert!(tau_d3.iter().all(|t| *t == 0.01), "{tau_d3:?}");
    assert!(tau_q1.iter().all(|t| *t == 0.0));
    assert_eq!(b.controller_kind.to_json()["kind"], "hold");
}

#[test]
fn the_builtin_registry_names_the_unknown_kind_and_the_known_ones() {
    let s = Scenario::from_toml_str(TEXT, "hold.toml", &[]).unwrap();
    let Err(e @ ScenarioError::UnknownKind { .. }) = build(s, &dir(), "hold.toml") else {
        panic!("an unknown kind was accepted");
    };
    let m = e.to_string();
    assert!(!m.contains('\n'), "{m}");
    for needle in ["hold.toml", "controller.kind", "'hold'", "adaptive", "pd"] {
        assert!(m.contains(needle), "{m:?} lacks {needle:?}");
    }
}

#[test]
fn a_registered_kinds_bad_settings_name_the_line_and_the_value() {
    let text = TEXT.replace(
        "torque = [0.0, 0.0, 0.01]",
        "torque = [0.0, 0.0, 0.01]\ngain = 3",
    );
    let s = Scenario::from_toml_str(&text, "hold.toml", &[]).unwrap();
    let Err(e @ ScenarioError::Settings { .. }) = registry().build(s, &dir(), "hold.toml") else {
        panic!("an unknown key was accepted");
    };
    let m = e.to_string();
    for needle in ["hold.toml", "line 5", "[controller]", "gain"] {
        assert!(m.contains(needle), "{m:?} lacks {needle:?}");
    }
    let text = TEXT.replace("[0.0, 0.0, 0.01]", "[0.0, 0.01]");
    let s = Scenario::from_toml_str(&text, "hold.toml", &[]).unwrap();
    let Err(e @ ScenarioError::Invalid { .. }) = registry().build(s, &dir(), "hold.toml") else {
        panic!("a list of the wrong length was accepted");
    };
    let m = e.to_string();
    assert!(
        m.contains("controller.torque") && m.contains("got 2"),
        "{m}"
    );
}
