"""Bad inputs raise, with the messages the command-line tools print: wrong shapes, non-finite numbers, a
damaged or tampered model file, a demos or rollouts file given as a model, a missing file; and the boundary a
notebook user pokes: complex arrays, a finite state whose velocity overflows, a rollout too long for memory."""

import sys

import numpy as np
import pytest

import cdsp
from conftest import cli_error, run, run_within
from mcap_edit import rewrite_model


@pytest.fixture(scope="module")
def model(sample):
    return cdsp.Model.open(sample.model)


def replay_error(path, tmp_path, *extra):
    return cli_error(run("cdsp-replay", path, *extra, "-o", tmp_path / "out.mcap", check=False))


@pytest.mark.parametrize("kind", ["demos", "rollouts"])
def test_another_kind_of_file_is_not_a_model(sample, tmp_path, kind):
    path = getattr(sample, kind)
    with pytest.raises(cdsp.FileFormatError) as e:
        cdsp.Model.open(path)
    assert str(e.value) == replay_error(path, tmp_path)
    assert "no attachment named cdsp-model.json" in str(e.value)


def test_a_missing_file_is_file_not_found(tmp_path):
    path = tmp_path / "nothere.mcap"
    with pytest.raises(FileNotFoundError) as e:
        cdsp.Model.open(path)
    assert str(e.value) == replay_error(path, tmp_path)
    with pytest.raises(FileNotFoundError):
        cdsp.read_demos(path)
    with pytest.raises(FileNotFoundError):
        cdsp.read_rollouts(path)


def test_a_damaged_model_file_is_refused(sample, tmp_path):
    data = bytearray(sample.model.read_bytes())
    at = data.index(b'"k"') + 10  # a digit of the network's first parameter, inside the attachment
    data[at] = ord("7") if data[at] != ord("7") else ord("8")
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    with pytest.raises(cdsp.FileFormatError) as e:
        cdsp.Model.open(damaged, allow_uncertified=True)
    assert str(e.value) == replay_error(damaged, tmp_path)
    assert "CRC" in str(e.value)


def test_a_tampered_model_is_refused_unless_allowed(sample, tmp_path):
    def diverge(model):
        k = model["net"]["k"]  # the linear field's matrix: flipping its diagonal makes it expand
        n = model["dim"]
        for i in range(n):
            k[i * n + i] = -k[i * n + i]

    tampered = tmp_path / "tampered.mcap"
    rewrite_model(sample.model, tampered, diverge)
    with pytest.raises(cdsp.UncertifiedModelError) as e:
        cdsp.Model.open(tampered)
    cli = replay_error(tampered, tmp_path)
    head = cli[: cli.index("pass --allow-uncertified")]
    assert str(e.value).startswith(head) and "allow_uncertified=True" in str(e.value)
    assert "is not certified as contracting" in head

    m = cdsp.Model.open(tampered, allow_uncertified=True)
    assert not m.certified and m.info()["certification"]["status"] == "uncertified"
    report = m.certify()
    assert not report and report.error and report.margin is None and report.proves == []
    certify = cli_error(run("cdsp-learn", "certify", tampered, check=False))
    assert certify.endswith(report.error), (certify, report.error)
    # Its rollouts really leave: the refusal protects against something.
    r = m.rollout(m.goal + 0.05, 0.01, 2000)
    assert r.end == "diverged"


def test_read_demos_and_read_rollouts_refuse_other_files(sample):
    with pytest.raises(cdsp.FileFormatError, match="no metadata record named cdsp.ingest"):
        cdsp.read_demos(sample.rollouts)
    with pytest.raises(cdsp.FileFormatError, match="no metadata record named cdsp.replay"):
        cdsp.read_rollouts(sample.model)
    with pytest.raises(cdsp.FileFormatError, match="not a readable MCAP file"):
        cdsp.read_demos(__file__)  # a Python file


@pytest.mark.parametrize("shape", [(4,), (2,), (5, 2), (5, 4), (2, 3, 3), ()])
def test_wrong_shapes_raise(model, shape):
    x = np.zeros(shape)
    for f in (model.velocity, model.jacobian):
        with pytest.raises(ValueError, match=r"x must have shape \(3,\) or \(N, 3\) for this 3-D model"):
            f(x)
    with pytest.raises(ValueError):
        model.with_goal(x)
    with pytest.raises(ValueError):
        model.rollout(x, 0.01, 10)


def test_a_batch_is_not_a_start_nor_a_goal(model):
    with pytest.raises(ValueError, match=r"x0 must have shape \(3,\), got \(2, 3\)"):
        model.rollout(np.zeros((2, 3)), 0.01, 10)
    with pytest.raises(ValueError, match=r"goal must have shape \(3,\)"):
        model.with_goal(np.zeros((1, 3)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_states_raise(model, bad):
    x = model.goal.copy()
    x[1] = bad
    with pytest.raises(ValueError, match=r"x\[1\] is .*: states must be finite"):
        model.velocity(x)
    batch = np.tile(model.goal, (10, 1))
    batch[7, 2] = bad
    with pytest.raises(ValueError, match=r"x\[7, 2\] is"):
        model.velocity(batch)
    with pytest.raises(ValueError, match=r"x\[7, 2\] is"):
        model.jacobian(batch)
    with pytest.raises(ValueError, match=r"goal\[1\] is"):
        model.with_goal(x)
    with pytest.raises(ValueError, match=r"x0\[1\] is"):
        model.rollout(x, 0.01, 10)


@pytest.mark.parametrize("dt", [0.0, -0.01, np.nan, np.inf])
def test_bad_steps_raise(model, dt):
    with pytest.raises(ValueError, match="dt must be a positive number"):
        model.rollout(model.goal, dt, 10)


def test_bad_counts_and_tolerances_raise(model):
    with pytest.raises(ValueError, match="steps must be at least 1"):
        model.rollout(model.goal, 0.01, 0)
    with pytest.raises(OverflowError):
        model.rollout(model.goal, 0.01, -1)
    with pytest.raises(ValueError, match="tol must be"):
        model.rollout(model.goal, 0.01, 10, tol=-1.0)
    with pytest.raises((ValueError, TypeError)):
        model.velocity("not a state")


def test_outputs_are_fresh_and_inputs_untouched(model):
    x = np.tile(model.goal + 0.1, (4, 1))
    before = x.copy()
    v = model.velocity(x)
    v[:] = 0  # a result is the caller's own array
    np.testing.assert_array_equal(x, before)
    np.testing.assert_array_equal(model.velocity(x)[0], model.velocity(x[0]))
    with pytest.raises(ValueError):
        model.goal[0] = 1.0  # attributes are read-only


def test_complex_states_are_refused_not_cast(model):
    z = np.array([1 + 2j, 0, 0])
    for f in (model.velocity, model.jacobian):
        with pytest.raises(ValueError, match="x is complex: states are real"):
            f(z)
        with pytest.raises(ValueError, match="x is complex"):
            f(np.tile(z, (4, 1)))
    with pytest.raises(ValueError, match="x is complex"):
        model.velocity([1j, 0.0, 0.0])
    with pytest.raises(ValueError, match="goal is complex"):
        model.with_goal(z)
    with pytest.raises(ValueError, match="x0 is complex"):
        model.rollout(z, 0.01, 10)
    # A complex dtype whose imaginary parts are all zero is still complex: say .real.
    with pytest.raises(ValueError, match=r"pass x\.real"):
        model.velocity(model.goal.astype(complex))


def test_an_overflowing_velocity_raises_instead_of_returning_nan(model):
    far = np.full(3, 1e308)
    with pytest.raises(ValueError, match=r"f\(x\) at x is .*too far from the goal"):
        model.velocity(far)
    batch = np.tile(model.goal, (5, 1))
    batch[3] = far
    with pytest.raises(ValueError, match=r"f\(x\) at x\[3\] is"):
        model.velocity(batch)
    with pytest.raises(ValueError, match=r"df/dx at x\[3\] is"):
        model.jacobian(batch)
    # Far but representable states still give finite numbers.
    assert np.isfinite(model.velocity(np.full(3, 1e6))).all()


# A child with its address space limited to this: a regression that starts filling memory fails there, quickly,
# instead of swapping the machine.
MEMORY_LIMIT = 6 * 1024**3


def test_a_rollout_that_cannot_fit_in_memory_raises_before_it_starts(sample):
    script = f"""
import resource, time, numpy as np, cdsp
resource.setrlimit(resource.RLIMIT_AS, ({MEMORY_LIMIT}, {MEMORY_LIMIT}))
m = cdsp.Model.open({str(sample.model)!r})
x0 = m.goal + np.array([0.3, 0.2, -0.1])
for steps in (10**12, 10**8):
    started = time.monotonic()
    try:
        m.rollout(x0, 0.01, steps)
        print("no error for", steps)
    except MemoryError as e:
        print("MemoryError", steps, round(time.monotonic() - started, 3), e)
r = m.rollout(x0, 0.01, 10**5)
print("ok", len(r))
"""
    done = run_within([sys.executable, "-c", script], deadline_s=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 3, done.stdout
    for line, steps in zip(lines, (10**12, 10**8)):
        words = line.split()
        assert words[:2] == ["MemoryError", str(steps)], line
        assert float(words[2]) < 0.5, line  # refused before it starts
        assert "more than the" in line and "available" in line
    assert lines[2] == "ok 100001"
