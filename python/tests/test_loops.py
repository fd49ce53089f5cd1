"""Loops written in Python: a Python controller in the Rust loop, and the
step-level plant, observer and controller in a Python loop, each against
the Rust loop of the same scenario."""

import numpy as np
import pytest

import flexjoint as fj

REGULATION = {
    "duration": 2.0,
    "metrics.after_s": 1.0,
    "controller.mode": "set_point",
}


class GravityPd:
    """The motor-side PD with gravity compensation of the `pd` kind in
    regulation mode (Tomei 1991), on the controller's model:
    theta_d = N (q_d + g(q_d) / K), tau = kp (theta_d - theta) - kd theta_dot + g / N."""

    def __init__(self, model, kp, kd):
        self.model, self.kp, self.kd = model, np.asarray(kp), np.asarray(kd)
        t = model.transmission
        self.N, self.K = t["gear_ratio"], t["stiffness"]
        self.resets = 0

    def reset(self):
        self.resets += 1

    def compute(self, t, estimate, reference):
        g = self.model.gravity(reference.q)
        theta_d = self.N * (reference.q + g / self.K)
        return self.kp * (theta_d - estimate.theta) + self.kd * (0.0 - estimate.theta_dot) + g / self.N


def pd_gains(s):
    # the shipped gains of closed_loop.toml
    return [2.5e-3, 1.95e-3, 5.0e-3], [2.3e-4, 5.9e-5, 7.5e-5]


def test_a_python_controller_reproduces_the_rust_law_exactly(closed_loop):
    s = fj.Scenario.from_file(closed_loop, overrides=REGULATION)
    rust = s.run()
    law = GravityPd(s.model_robot(), *pd_gains(s))
    py = fj.ClosedLoop(s, law).run()
    assert law.resets == 1
    for name in ("q", "theta", "tau", "q_hat", "theta_dot_hat"):
        assert np.array_equal(py.trace[name], rust.trace[name]), name
    assert py.summary["tracking"] == rust.summary["tracking"]


def test_a_python_controller_error_stops_the_run_and_is_raised(closed_loop):
    class Failing:
        def compute(self, t, estimate, reference):
            if t > 0.5:
                raise ZeroDivisionError("my law failed")
            return np.zeros(3)

    s = fj.Scenario.from_file(closed_loop, overrides=REGULATION)
    with pytest.raises(ZeroDivisionError, match="my law failed"):
        s.run(controller=Failing())

    class WrongLength:
        def compute(self, t, estimate, reference):
            return [0.0, 0.0]

    with pytest.raises(fj.InputError, match="expected 3 values, got 2"):
        s.run(controller=WrongLength())
    with pytest.raises(fj.InputError, match="compute"):
        fj.ClosedLoop(s, object())


def test_step_objects_rebuild_the_rust_loop(closed_loop):
    """measure -> observer update -> controller -> torque limits -> plant step,
    with the torque held over each period: the order of the Rust loop."""
    over = {**REGULATION, "duration": 0.5, "metrics.after_s": 0.2, "actuators.max_torque": [10.0, 10.0, 10.0]}
    s = fj.Scenario.from_file(closed_loop, overrides=over)
    rust = s.run()
    plant, observer, controller = s.plant(), s.observer(), s.controller()
    dt = s.control_period
    tau = np.zeros(3)
    qs = []
    for k in range(len(rust)):
        t = k * dt
        yq, yth = plant.measure()
        if k == 0:
            observer.reset(yq, yth, t=t)
        else:
            observer.update(yq, yth, tau, dt, t=t)
        est = observer.estimate
        tau = controller.compute(t, est, s.reference(t), measurement=(yq, yth))
        qs.append(plant.state["q"])
        if k + 1 < len(rust):
            plant.step(tau, dt)
    assert np.allclose(np.array(qs), rust.trace["q"], rtol=0, atol=1e-12)
    assert plant.time == pytest.approx(s.duration)


def test_plant_step_checks_its_input(closed_loop):
    plant = fj.Scenario.from_file(closed_loop).plant()
    with pytest.raises(fj.InputError, match="tau: expected 3 values"):
        plant.step([0.0], 1e-3)
    with pytest.raises(fj.InputError, match="dt = -0.001"):
        plant.step([0.0] * 3, -1e-3)
    q0 = plant.state["q"]
    plant.step([0.01, 0.0, 0.0], 1e-3)
    plant.reset()
    assert np.array_equal(plant.state["q"], q0) and plant.time == 0.0
