"""Type stubs of cdsp's Rust core (``cdsp._cdsp``); the names are re-exported by ``cdsp``."""

import os
from typing import Any, Callable, Literal

import numpy as np
import numpy.typing as npt

__version__: str

_Path = str | os.PathLike[str]
_Floats = npt.ArrayLike
_F64 = npt.NDArray[np.float64]
_U64 = npt.NDArray[np.uint64]
_End = Literal["converged", "time_limit", "blocked", "diverged"]

class CdspError(Exception):
    """Base class of the errors of cdsp files and models."""

class FileFormatError(CdspError):
    """A file is not what was asked for: not MCAP, damaged, of another kind (a demos file given as a
    model), or with a malformed record. A file that cannot be opened at all raises ``OSError``
    (``FileNotFoundError``, ``PermissionError``) with the same message the tools print."""

class UncertifiedModelError(CdspError):
    """The model's contraction certificate is missing or does not verify; ``Model.open(...,
    allow_uncertified=True)`` opens it anyway."""

class Model:
    """A learned contracting vector field ``ẋ = f(x)`` bound to a goal.

    Every evaluation is the Rust code ``cdsp-replay`` runs: the numbers are bit-for-bit the same.
    Instances are immutable and may be shared between threads.
    """

    @staticmethod
    def open(path: _Path, *, allow_uncertified: bool = False) -> Model:
        """Loads a ``model.mcap`` written by ``cdsp-learn`` and re-verifies its certificate from the
        parameters, as ``cdsp-replay`` does.

        Raises ``UncertifiedModelError`` when the certificate is missing or does not verify (unless
        ``allow_uncertified``), ``FileFormatError`` for a file that is not a readable model (a demos or
        rollouts file, a damaged one), ``FileNotFoundError``/``OSError`` when it cannot be read.
        """

    @property
    def dim(self) -> int:
        """Number of coordinates of a state (2 or 3 for positions, up to 8 in joint space)."""

    @property
    def goal(self) -> _F64:
        """The goal this model reaches (``training_goal`` unless set by ``with_goal``), shape ``(dim,)``."""

    @property
    def training_goal(self) -> _F64:
        """The goal of the demonstrations the model was fitted to."""

    @property
    def certified(self) -> bool:
        """Whether the certificate verified when the model was opened."""

    @property
    def path(self) -> str | None:
        """The file the model was read from (None for a model ``fit`` made in memory)."""

    @property
    def sha256(self) -> str | None:
        """SHA-256 of the model file (the rollouts' provenance); None for a model ``fit`` made in memory."""

    @property
    def family(self) -> str:
        """The model family in words (the certified flow, the paper's network, ...)."""

    @property
    def sample_period(self) -> float:
        """Mean sampling period of the demonstrations, seconds (``cdsp-replay``'s default step)."""

    def save(self, path: _Path) -> None:
        """Writes the model file as ``cdsp-learn`` writes it: the model, the demonstrations it was fitted on
        with their ``cdsp.ingest`` record, and the fit's progress. ``fit(read_demos(f)).save(m)`` writes the
        bytes ``cdsp-learn f -o m`` writes. The file is written to a temporary name and renamed; the demos
        files the model was fitted on (and the model's own file) are never replaced (``FileExistsError``-like
        ``OSError`` naming them). A model moved by ``with_goal`` saves its training goal: the field is
        goal-relative, and ``cdsp-replay --goal`` moves it the same way."""

    def with_goal(self, goal: _Floats) -> Model:
        """The same model towards another goal (shape ``(dim,)``, finite); shares the parameters."""

    def velocity(self, x: _Floats) -> _F64:
        """``f(x)`` towards ``goal``: ``x`` of shape ``(dim,)`` gives ``(dim,)``, an ``(N, dim)`` batch
        gives ``(N, dim)``. float64 arrays are read in place (others are converted first); the loop runs
        in Rust with the GIL released for large batches. Raises ``ValueError`` for a wrong shape, a
        non-finite coordinate, a complex array (never cast: pass ``x.real``), or a finite state so far from
        the goal that its velocity overflows (never a non-finite result)."""

    def jacobian(self, x: _Floats) -> _F64:
        """``∂f/∂x``: ``(dim, dim)`` for one state, ``(N, dim, dim)`` for a batch (row ``i`` is ``∂f_i``)."""

    def rollout(self, x0: _Floats, dt: float, steps: int, *, tol: float = 0.0) -> Rollout:
        """Integrates from ``x0`` with classic RK4 of step ``dt`` for ``steps * dt`` seconds: the
        integrator of ``cdsp-replay --step dt --time-limit steps*dt --tol tol``, with the same numbers.

        The rollout ends early when it comes within ``tol`` of the goal (``end == "converged"``; with the
        default 0 only at the goal itself) or diverges; otherwise it has ``steps + 1`` samples. (The clock
        is a sum of steps, as in ``cdsp-replay``: rounding can shorten the last step by a few ulps.)
        Raises ``MemoryError`` before it starts when ``steps + 1`` samples would need more memory than the
        machine has available (or the process's limits allow). Integrates the field's own pace: a joint-space
        model is not slowed to a robot's speed limits (``cdsp-replay --keep-rollout-timing`` gives the same
        numbers).
        """

    def certify(self) -> CertificateReport:
        """Recomputes the certificate from the parameters with ``cdsp-learn certify``'s audit (exact
        vertex margin where cheap, sampled witness). Never raises for an uncertified model: the report
        says ``verified=False`` and why."""

    def info(self) -> dict[str, Any]:
        """Everything the file records about the model, as JSON-like data: ``family``, ``dim``,
        ``training_goal``, ``scale``, ``rate``, ``sample_period_s``, ``certification``, ``settings`` (of
        the fit), ``data``, ``fit`` (objective, vRMSE, goal spread, ...), ``provenance``, ``lineage``
        (the ``cdsp.learn`` and ``cdsp.ingest`` records), ``sha256``, ``demonstrations`` (count)."""

class CertificateReport:
    """What ``Model.certify()`` found. Truthy exactly when ``verified``."""

    verified: bool
    """The certificate holds, recomputed from the parameters."""
    error: str | None
    """Why it does not (the message ``cdsp-learn certify`` prints), else None."""
    family: str
    method: str | None
    """``"vertex"`` or ``"polynomial"``."""
    rate: float | None
    """The certified contraction rate λ, 1/s."""
    margin: float | None
    """Largest eigenvalue that must be negative (as ``cdsp-learn certify --json``'s ``margin``)."""
    metric: _F64 | None
    """The metric M, ``(dim, dim)``."""
    vertex_margin: float | None
    """The exact margin over the 2^h slope vertices (h <= 16)."""
    witness_margin: float | None
    """The sampled witness: a valid certificate implies witness <= margin."""
    witness_points: int | None
    proves: list[str]
    """What the verified certificate proves, one statement each, and nothing more."""
    bounds: dict[str, Any] | None
    """The recomputed bounds of the change of coordinates (``{"flow": ...}`` or ``{"warp": ...}``)."""

    def __bool__(self) -> bool: ...

class Demonstration:
    """One demonstration: of a demos (or model) file (``read_demos``), or given as arrays
    (``from_arrays``). Arrays are read-only."""

    @staticmethod
    def from_arrays(
        t: _Floats, positions: _Floats, velocities: _Floats | None = None, *, frame_id: str = "world"
    ) -> Demonstration:
        """A demonstration of times ``t`` ``(N,)`` (seconds, from 0, strictly increasing to the
        nanosecond) and ``positions`` ``(N, n)``, ``2 <= n <= 8`` (from 4 on a joint space of joints
        ``q1``…``qn`` in radians), ``N >= 3``. Without ``velocities`` they are the central differences
        ``cdsp-ingest`` computes (second order at both ends), on ``t`` as given: ``np.gradient(positions, t,
        axis=0, edge_order=2)``. Positions are kept as given (not smoothed); the stamps are ``t`` rounded to
        nanoseconds.
        ``ValueError`` for a wrong shape, a NaN or infinite value, times that do not increase, too few
        samples, a complex array."""

    index: int
    """The ``k`` of ``/cdsp/demos/<k>/…``."""
    frame_id: str
    dim: int
    stamps_ns: _U64
    """Sample stamps, nanoseconds (the source's own clock)."""
    t: _F64
    """Seconds since the first sample."""
    position: _F64
    """``(len, dim)`` positions."""
    velocity: _F64
    """``(len, dim)`` finite-difference velocities at the same stamps."""
    source: dict[str, Any] | None
    """The recording it came from (``path``, ``sha256``, ``format``) when the record says."""
    record: dict[str, Any]
    """The file's ``cdsp.ingest`` record (shared by the file's demonstrations)."""

    def __len__(self) -> int: ...

class Rollout:
    """A generated motion: from ``Model.rollout`` or read from a rollouts file. Arrays are read-only."""

    index: int | None
    """The ``k`` of ``/cdsp/rollouts/<k>/position`` (None for ``Model.rollout``)."""
    label: str
    t: _F64
    """Sample times, seconds (from a file: its stamps, which are rounded to nanoseconds)."""
    stamps_ns: _U64
    position: _F64
    """``(len, dim)`` positions."""
    start: _F64
    goal: _F64
    end: _End | None
    events: list[dict[str, Any]]
    """Perturbations and dwells: ``kind``, ``sample``, ``start_s``, ``end_s``, ``delta``."""
    report: dict[str, Any] | None
    """The rollout's row of the file's ``cdsp.replay`` table (None for ``Model.rollout``)."""

    def __len__(self) -> int: ...

def read_demos(path: _Path) -> list[Demonstration]:
    """The demonstrations of a ``demos.mcap`` (or of a ``model.mcap``, which carries them)."""

def ingest(path: _Path, **settings: Any) -> list[Demonstration]:
    """The demonstrations ``cdsp-ingest path`` writes, in memory: the recording read and cut with
    ``cdsp-ingest``'s options by their names and defaults (``joint``, ``user``, ``topic``, ``joint_state``,
    ``joints``, ``arm``, ``prismatic``, ``segments`` as ``[(t0, t1), ...]``, ``keep_all``, ``smooth`` as
    ``(window, order)`` or None, ``rest_speed``, ``move_speed``, ``min_duration``, ``max_speed`` (None: no
    limit), ``max_gap``, ``goal_radius``), refused as it refuses them (``ValueError`` naming why, e.g.
    ``joints applies only to joint_state, not to a skeleton``; ``TypeError`` for an unknown name). A recording
    that gives no demonstration, lacks the joint or topic asked for (the message lists what it has) raises
    ``ValueError``; one that cannot be read raises ``FileNotFoundError``/``OSError`` or ``FileFormatError``."""

def write_demos(path: _Path, demos: list[Demonstration]) -> None:
    """Writes a ``demos.mcap`` that ``cdsp-learn`` reads: of demonstrations made by ``from_arrays`` (their
    record names the arrays by the SHA-256 of their bytes), or of whole ``read_demos`` lists (several are
    merged as ``cdsp-learn a b`` merges them). A subset of a file is refused (``ValueError``): its record
    describes the whole recording. Written to a temporary name and renamed; never over an input."""

def fit(
    demos: list[Demonstration],
    *,
    model: Literal["auto", "flow", "paper", "warp"] = "auto",
    goal: _Floats | None = None,
    seed: int | None = None,
    progress: bool | Callable[[dict[str, Any]], object] | None = None,
    **settings: Any,
) -> Model:
    """Fits a certified model to ``demos`` as ``cdsp-learn`` does, in memory; its certificate is verified
    as ``Model.open`` verifies it.

    ``demos``: demonstrations of one ``read_demos`` list (all of them, or a subset: ``cdsp-learn --demos``),
    whole lists of several files (``cdsp-learn a b``), or demonstrations of ``from_arrays``.
    ``settings``: ``cdsp-learn``'s options by their names, with its defaults and rules
    (``flow_layers``, ``flow_segments``, ``flow_levels``, ``flow_shear``, ``max_goal_spread``,
    ``max_train_samples``, ``hidden``, ``alpha``, ``beta``, ``rate``, ``iterations``, ``lm_iterations``,
    ``restarts``, ``metric``, ``metric_rounds``, ``unconstrained``, ``warp_layers``, ``warp_hidden``): an
    option of another model than ``model`` raises ``ValueError`` naming the model it belongs to; an unknown
    name raises ``TypeError``. ``model="paper"`` and ``"warp"`` need the SDP solver, which the wheel leaves
    out (it links no system library): ``NotImplementedError`` says to use the ``cdsp-learn`` tool.
    ``progress``: True for a line on stderr that rewrites itself (a terminal, Jupyter), or a callable
    given a dict per progress record (``phase``, ``iteration``, ``objective``, ``data_error``,
    ``constraint_margin``).

    The fit runs with the GIL released, on a thread of its own: other Python threads run (and fit) meanwhile.
    Ctrl-C raises ``KeyboardInterrupt`` within an iteration of the fit (a fraction of a second) and leaves
    nothing behind. Bad demonstrations or settings raise ``ValueError`` with the tool's message."""

def read_rollouts(path: _Path) -> list[Rollout]:
    """The rollouts of a ``rollouts.mcap`` written by ``cdsp-replay``, ordered by ``k``."""
