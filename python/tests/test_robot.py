"""Robot: the rigid-body algorithms against each other and against finite
differences, and bad input."""

import numpy as np
import pytest

import flexjoint as fj

RNG = np.random.default_rng(7)


def states(robot, count=20):
    for _ in range(count):
        q = RNG.uniform(-1.0, 1.0, robot.dof)
        v = RNG.uniform(-2.0, 2.0, robot.dof)
        a = RNG.uniform(-3.0, 3.0, robot.dof)
        yield q, v, a


def robots(root):
    return [
        fj.Robot.from_file(root / "robots" / name / f"{name}.toml")
        for name in ("rcmm", "arm7")
    ]


def test_metadata(rcmm):
    r = fj.Robot.from_file(rcmm)
    assert r.dof == 3
    assert r.joint_names == ["q1", "q2", "d3"]
    t = r.transmission
    assert t["gear_ratio"].tolist() == [360.0, 320.0, 2000.0]
    assert len(r.parameters()) == 30 == len(r.parameter_names())


def test_inverse_dynamics_is_m_a_plus_c_v_plus_g(root):
    for r in robots(root):
        for q, v, a in states(r):
            M, C, g = r.mass_matrix(q), r.coriolis_matrix(q, v), r.gravity(q)
            assert np.allclose(M, M.T, atol=1e-14)
            assert np.linalg.eigvalsh(M).min() > 0
            tau = r.rnea(q, v, a)
            assert np.allclose(tau, M @ a + C @ v + g, rtol=1e-10, atol=1e-10)
            assert np.allclose(r.rnea(q, np.zeros_like(v), np.zeros_like(a)), g, atol=1e-12)


def test_regressor_times_parameters_is_the_dynamics(root):
    for r in robots(root):
        pi = r.parameters()
        for q, v, a in states(r):
            vr = RNG.uniform(-1.0, 1.0, r.dof)
            Y = r.regressor(q, v, a, v_r=vr)
            assert Y.shape == (r.dof, 10 * r.dof)
            expected = r.mass_matrix(q) @ a + r.coriolis_matrix(q, v) @ vr + r.gravity(q)
            assert np.allclose(Y @ pi, expected, rtol=1e-10, atol=1e-10)
            assert np.allclose(r.regressor(q, v, a) @ pi, r.rnea(q, v, a), atol=1e-10)


def test_mdot_minus_2c_is_skew_symmetric(root):
    h = 1e-6
    for r in robots(root):
        for q, v, _ in states(r, 10):
            mdot = (r.mass_matrix(q + h * v) - r.mass_matrix(q - h * v)) / (2 * h)
            s = mdot - 2 * r.coriolis_matrix(q, v)
            assert np.abs(s + s.T).max() < 1e-6 * max(1.0, np.abs(mdot).max())


def test_base_parameters_reproduce_the_regressor(rcmm):
    r = fj.Robot.from_file(rcmm)
    b = r.base_parameters()
    P, beta, cols = b["projection"], b["values"], b["columns"]
    assert P.shape == (len(b["names"]), 30)
    assert np.allclose(P @ r.parameters(), beta)
    for q, v, a in states(r, 5):
        Y = r.regressor(q, v, a)
        # the kept columns times beta give the whole regressor times pi
        assert np.allclose(Y[:, cols] @ beta, Y @ r.parameters(), atol=1e-10)


def test_bad_input_is_one_line_naming_the_problem(rcmm, tmp_path):
    r = fj.Robot.from_file(rcmm)
    with pytest.raises(fj.InputError, match="q: expected 3 values, got 2"):
        r.mass_matrix([0.0, 0.0])
    with pytest.raises(fj.InputError, match=r"v\[1\] = NaN: must be finite"):
        r.coriolis_matrix([0.0] * 3, [0.0, float("nan"), 0.0])
    with pytest.raises(fj.InputError, match="expected a sequence"):
        r.gravity("abc")
    bad = tmp_path / "bad.toml"
    bad.write_text('urdf = "missing.urdf"\n')
    with pytest.raises(fj.InputError, match="missing.urdf: cannot read file") as e:
        fj.Robot.from_file(bad)
    assert "\n" not in str(e.value)
    bad.write_text("urdf = 3\n")
    with pytest.raises(fj.InputError, match="bad.toml") as e:
        fj.Robot.from_file(bad)
    assert "\n" not in str(e.value)
    assert issubclass(fj.InputError, fj.FlexjointError)
