"""cdsp.Model gives the Rust tools' numbers bit for bit: velocity and Jacobian (the Rust reference example
over model::Model), rollouts (cdsp-replay's rollouts.mcap), the certificate (cdsp-learn certify --json)."""

import json

import numpy as np
import pytest

import cdsp
from conftest import run


@pytest.fixture(scope="module")
def model(sample):
    return cdsp.Model.open(sample.model)


@pytest.fixture(scope="module")
def states(sample, model):
    """Every demonstration sample, and random states around them out to twice their extent."""
    demos = cdsp.read_demos(sample.demos)
    on = np.concatenate([d.position for d in demos])
    rng = np.random.default_rng(3)
    lo, hi = on.min(axis=0), on.max(axis=0)
    around = rng.uniform(lo - (hi - lo), hi + (hi - lo), size=(500, model.dim))
    return np.concatenate([on, around, model.goal[None, :]])


def rust_reference(model_path, xs):
    """model::Model::velocity and jacobian at each state, from the Rust example (exact decimals)."""
    csv = "\n".join(",".join(repr(float(c)) for c in x) for x in xs) + "\n"
    out = run("rust_reference", model_path, stdin=csv).stdout.split()
    values = np.array([[float(c) for c in line.split(",")] for line in out])
    n = xs.shape[1]
    return values[:, :n], values[:, n:].reshape(-1, n, n)


def test_velocity_and_jacobian_equal_rust_bit_for_bit(sample, model, states):
    v_rust, j_rust = rust_reference(sample.model, states)
    v = model.velocity(states)
    j = model.jacobian(states)
    assert v.shape == states.shape and j.shape == (len(states), model.dim, model.dim)
    assert v.dtype == np.float64
    np.testing.assert_array_equal(v, v_rust)
    np.testing.assert_array_equal(j, j_rust)
    # Not all zero or equal: the comparison means something.
    assert np.abs(v).max() > 0.1 and len(np.unique(v[:, 0])) > len(states) // 2


def test_batch_equals_per_point(model, states):
    batch = model.velocity(states)
    single = np.array([model.velocity(x) for x in states])
    np.testing.assert_array_equal(batch, single)
    jac = model.jacobian(states[:50])
    np.testing.assert_array_equal(jac, np.array([model.jacobian(x) for x in states[:50]]))
    # Any layout and any numeric dtype give the same numbers.
    fortran = np.asfortranarray(states)
    np.testing.assert_array_equal(model.velocity(fortran), batch)
    strided = np.repeat(states, 2, axis=0)[::2]
    np.testing.assert_array_equal(model.velocity(strided), batch)
    np.testing.assert_array_equal(model.velocity(states[0].tolist()), batch[0])
    assert model.velocity(np.zeros((0, model.dim))).shape == (0, model.dim)


def test_the_field_vanishes_at_the_goal_and_follows_a_new_goal(model):
    assert np.abs(model.velocity(model.goal)).max() < 1e-12
    g = model.goal + np.array([0.1, -0.05, 0.02])
    moved = model.with_goal(g)
    np.testing.assert_array_equal(moved.goal, g)
    np.testing.assert_array_equal(moved.training_goal, model.training_goal)
    assert np.abs(moved.velocity(g)).max() < 1e-12
    # Goal-relative: shifting state and goal together gives the same velocity.
    x = model.goal + np.array([0.3, 0.2, -0.1])
    np.testing.assert_allclose(moved.velocity(x + (g - model.goal)), model.velocity(x), atol=1e-12)


def by_index(path):
    return {r.index: r for r in cdsp.read_rollouts(path)}


@pytest.mark.parametrize("goal_shift", [None, (0.12, -0.08, 0.05)])
def test_rollouts_equal_cdsp_replay_bit_for_bit(sample, model, tmp_path, goal_shift):
    dt, steps, tol = 0.01, 700, 1e-3
    out = tmp_path / "rollouts.mcap"
    args = ["--starts", "demos", "--step", repr(dt), "--time-limit", repr(steps * dt), "--tol", repr(tol)]
    m = model
    if goal_shift is not None:
        m = model.with_goal(model.goal + np.array(goal_shift))
        args += ["--goal", ",".join(repr(float(c)) for c in m.goal)]
    run("cdsp-replay", sample.model, *args, "-o", out, "-q")
    stored = by_index(out)
    starts = [d.position[0] for d in cdsp.read_demos(sample.model)]
    assert len(stored) == len(starts) >= 3
    for k, x0 in enumerate(starts):
        mine = m.rollout(x0, dt, steps, tol=tol)
        theirs = stored[k]
        np.testing.assert_array_equal(mine.position, theirs.position)
        np.testing.assert_array_equal(mine.stamps_ns, theirs.stamps_ns)
        assert mine.end == theirs.end == theirs.report["end"]
        np.testing.assert_array_equal(mine.goal, theirs.goal)
    assert {r.end for r in stored.values()} == {"converged"}


def test_rollout_runs_its_steps_without_a_tolerance(model):
    x0 = model.goal + np.array([0.4, 0.3, -0.2])
    r = model.rollout(x0, 0.01, 300)
    assert r.end == "time_limit" and len(r) == 301 == len(r.t) == len(r.position)
    np.testing.assert_array_equal(r.position[0], x0)
    assert abs(r.t[-1] - 3.0) < 1e-12
    assert np.linalg.norm(r.position[-1] - model.goal) < np.linalg.norm(x0 - model.goal)
    assert not r.position.flags.writeable


def test_certify_equals_cdsp_learn_certify_json(sample, model):
    cli = json.loads(run("cdsp-learn", "certify", "--json", sample.model).stdout)
    report = model.certify()
    assert report and report.verified and cli["certified"] is True
    assert report.margin == cli["margin"] and report.margin < 0
    assert report.rate == cli["rate"]
    assert report.method == cli["method"]
    assert report.witness_margin == cli["witness_margin"]
    assert report.vertex_margin == cli["vertex_margin"]
    assert report.witness_points == cli["witness_points"]
    assert report.proves == cli["proves"] and report.proves
    assert report.family == cli["family"] == model.family
    np.testing.assert_array_equal(report.metric.ravel(), cli["metric"])
    assert report.bounds == ({"flow": cli["flow"]} if cli["flow"] else {"warp": cli["warp"]})


def test_info_holds_the_fit_and_the_lineage(sample, model):
    info = model.info()
    assert info["dim"] == model.dim == 3
    assert info["training_goal"] == model.training_goal.tolist()
    assert info["certification"]["status"] == "certified" and model.certified
    assert info["sample_period_s"] == model.sample_period > 0
    assert info["fit"]["vrmse"] > 0
    assert "settings" in info and "provenance" in info
    lineage = info["lineage"]
    assert lineage["cdsp.ingest"]["sources"][0]["path"].endswith("kinect_reach.bag")
    assert lineage["cdsp.learn"]["certified"] is True
    assert info["sha256"] == model.sha256 and len(model.sha256) == 64
