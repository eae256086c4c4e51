"""cdsp: certified contracting motions learned from demonstrations, from Python.

Load a model written by ``cdsp-learn`` and use its certified vector field from a controller loop or a
notebook, or read the files of every stage::

    import cdsp
    model = cdsp.Model.open("out/sample/model.mcap")   # refused unless its certificate verifies
    v = model.velocity(x)                               # (n,) or an (N, n) batch, numpy in and out
    path = model.with_goal(g).rollout(x0, dt=0.01, steps=500)
    demos = cdsp.read_demos("out/sample/demos.mcap")

The numbers are those of the Rust tools: ``velocity`` is ``model::Model::velocity``, ``rollout`` is
``cdsp-replay``'s RK4 integrator, ``certify`` is ``cdsp-learn certify``. See docs/python.md.
"""

from ._cdsp import (
    CdspError,
    CertificateReport,
    Demonstration,
    FileFormatError,
    Model,
    Rollout,
    UncertifiedModelError,
    __version__,
    read_demos,
    read_rollouts,
)

__all__ = [
    "CdspError",
    "CertificateReport",
    "Demonstration",
    "FileFormatError",
    "Model",
    "Rollout",
    "UncertifiedModelError",
    "__version__",
    "read_demos",
    "read_rollouts",
]
