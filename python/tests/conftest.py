"""Fixtures of the cdsp Python package's tests: the sample pipeline run by the real command-line tools.

The tools and the Rust reference example are the debug builds that `scripts/test.sh` has made by the time it
runs pytest (`cargo test --workspace` builds every binary and example); `CDSP_BIN_DIR` points elsewhere.
A missing tool is an error with instructions, never a skip.
"""

import os
import signal
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("CDSP_BIN_DIR", ROOT / "target" / "debug"))
SAMPLE_BAG = ROOT / "sample_logs" / "kinect_reach.bag"
JOINT_SAMPLE_BAG = ROOT / "sample_logs" / "baxter_teach.bag"


def tool(name: str) -> Path:
    for path in (BIN / name, BIN / "examples" / name):
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"{name} is not in {BIN} (nor its examples/): build the tools and the example with "
        "`cargo build -p cdsp-ingest -p cdsp-learn -p cdsp-replay && cargo build -p cdsp-python --example "
        "rust_reference`, or set CDSP_BIN_DIR"
    )


# No test waits for a child forever: far longer than any run here takes, short enough that a hung one ends the run.
DEADLINE_S = 600
# Between SIGTERM and SIGKILL: time for a tool to remove its temporary outputs.
GRACE_S = 5


def run_within(argv: list[str], *, stdin: str | None = None, env: dict | None = None,
               deadline_s: float = DEADLINE_S) -> subprocess.CompletedProcess:
    """Runs `argv` to its end with text output captured, as `subprocess.run` does. A run past the deadline is
    stopped — SIGTERM to its process group (it runs in a session of its own, so what it started stops too),
    SIGKILL after GRACE_S — and fails the test (`subprocess.run(timeout=...)` would only SIGKILL the child)."""
    with subprocess.Popen(
        argv,
        stdin=subprocess.DEVNULL if stdin is None else subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    ) as proc:
        try:
            out, err = proc.communicate(stdin, timeout=deadline_s)
        except subprocess.TimeoutExpired:
            out, err = "", ""
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
                try:
                    out, err = proc.communicate(timeout=GRACE_S)
                    break
                except subprocess.TimeoutExpired:
                    continue
            raise AssertionError(
                f"{argv} was still running after {deadline_s} s and was stopped ({proc.returncode}):\n"
                f"stdout:\n{out}\nstderr:\n{err}"
            ) from None
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def run(name: str, *args, check: bool = True, stdin: str | None = None) -> subprocess.CompletedProcess:
    """Runs a cdsp tool; `check` fails the test with its stderr when it does not succeed."""
    done = run_within(
        [str(tool(name)), *map(str, args)],
        stdin=stdin,
        env={**os.environ, "NO_COLOR": "1"},
    )
    if check and done.returncode != 0:
        raise AssertionError(f"{name} {args} exited {done.returncode}:\n{done.stderr}")
    return done


def cli_error(done: subprocess.CompletedProcess) -> str:
    """The message of a tool's `error: ...` line (exit status 1)."""
    assert done.returncode == 1, (done.returncode, done.stderr)
    lines = [l for l in done.stderr.splitlines() if l.startswith("error: ")]
    assert len(lines) == 1, done.stderr
    return lines[0][len("error: "):]


class Sample:
    """The pipeline on the bundled Kinect bag: ingest → learn → replay (50 random starts, seed 7)."""

    def __init__(self, out: Path):
        self.dir = out
        self.demos = out / "demos.mcap"
        self.model = out / "model.mcap"
        self.rollouts = out / "rollouts.mcap"
        run("cdsp-ingest", SAMPLE_BAG, "-o", self.demos, "-q")
        run("cdsp-learn", self.demos, "-o", self.model, "-q")
        run("cdsp-replay", self.model, "--starts", "random:50", "--seed", "7", "-o", self.rollouts, "-q")


@pytest.fixture(scope="session")
def sample(tmp_path_factory) -> Sample:
    return Sample(tmp_path_factory.mktemp("sample"))


class JointSample:
    """The kinesthetic Baxter bag in joint space: ingest (right arm, 7 joints) → learn → replay from the
    demonstrations' starts at the field's own pace (`--keep-rollout-timing`, as `Model.rollout` integrates)."""

    def __init__(self, out: Path):
        self.dir = out
        self.demos = out / "demos.mcap"
        self.model = out / "model.mcap"
        self.rollouts = out / "rollouts.mcap"
        run("cdsp-ingest", JOINT_SAMPLE_BAG, "--joint-state", "/robot/joint_states", "--arm", "right",
            "-o", self.demos, "-q")
        run("cdsp-learn", self.demos, "-o", self.model, "-q")


@pytest.fixture(scope="session")
def joint_sample(tmp_path_factory) -> JointSample:
    return JointSample(tmp_path_factory.mktemp("joint_sample"))
