"""Type stubs of cdsp's Rust core (``cdsp._cdsp``); the names are re-exported by ``cdsp``."""

import os
from typing import Any, Literal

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
        """Number of coordinates of a state (2 or 3)."""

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
    def path(self) -> str:
        """The file the model was read from."""

    @property
    def sha256(self) -> str:
        """SHA-256 of the model file (the rollouts' provenance)."""

    @property
    def family(self) -> str:
        """The model family in words (the certified flow, the paper's network, ...)."""

    @property
    def sample_period(self) -> float:
        """Mean sampling period of the demonstrations, seconds (``cdsp-replay``'s default step)."""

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
    """One demonstration of a demos (or model) file. Arrays are read-only."""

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

def read_rollouts(path: _Path) -> list[Rollout]:
    """The rollouts of a ``rollouts.mcap`` written by ``cdsp-replay``, ordered by ``k``."""
