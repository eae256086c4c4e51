"""A 7-D joint-space model (the Baxter sample, right arm) from Python: `dim` = 7, arrays (N, 7), velocity and
Jacobian equal to the Rust reference bit for bit, rollouts equal to cdsp-replay's at the field's own pace."""

import numpy as np
import pytest

import cdsp
from conftest import run
from test_model import by_index, rust_reference


@pytest.fixture(scope="module")
def model(joint_sample):
    return cdsp.Model.open(joint_sample.model)


@pytest.fixture(scope="module")
def states(joint_sample, model):
    """Every demonstration sample and random configurations around them."""
    on = np.concatenate([d.position for d in cdsp.read_demos(joint_sample.demos)])
    rng = np.random.default_rng(5)
    lo, hi = on.min(axis=0), on.max(axis=0)
    around = rng.uniform(lo - (hi - lo), hi + (hi - lo), size=(300, model.dim))
    return np.concatenate([on, around, model.goal[None, :]])


def test_a_joint_space_model_has_seven_coordinates(joint_sample, model):
    assert model.dim == 7
    demos = cdsp.read_demos(joint_sample.demos)
    assert len(demos) == 5 and all(d.position.shape[1] == 7 for d in demos)
    assert model.certify().verified and model.certified


def test_velocity_and_jacobian_equal_rust_bit_for_bit_in_7d(joint_sample, model, states):
    v_rust, j_rust = rust_reference(joint_sample.model, states)
    v, j = model.velocity(states), model.jacobian(states)
    assert v.shape == states.shape == (len(states), 7) and j.shape == (len(states), 7, 7)
    np.testing.assert_array_equal(v, v_rust)
    np.testing.assert_array_equal(j, j_rust)
    assert np.abs(v).max() > 0.1 and len(np.unique(v[:, 6])) > len(states) // 2
    np.testing.assert_array_equal(model.velocity(model.goal), np.zeros(7))


def test_rollouts_equal_cdsp_replay_bit_for_bit_in_7d(joint_sample, model, tmp_path):
    dt, steps, tol = 0.01, 600, 1e-3
    out = tmp_path / "rollouts.mcap"
    run("cdsp-replay", joint_sample.model, "--starts", "demos", "--step", repr(dt), "--time-limit",
        repr(steps * dt), "--tol", repr(tol), "--keep-rollout-timing", "-o", out, "-q")
    stored = by_index(out)
    starts = [d.position[0] for d in cdsp.read_demos(joint_sample.model)]
    assert len(stored) == len(starts) == 5
    for k, x0 in enumerate(starts):
        mine, theirs = model.rollout(x0, dt, steps, tol=tol), stored[k]
        assert mine.position.shape[1] == 7
        np.testing.assert_array_equal(mine.position, theirs.position)
        np.testing.assert_array_equal(mine.stamps_ns, theirs.stamps_ns)
        assert mine.end == theirs.end == "converged"
