"""cdsp: certified contracting motions learned from demonstrations, from Python.

Fit a certified model to demonstrations read from a file or given as numpy arrays, or load one written by
``cdsp-learn``, and use its certified vector field from a controller loop or a notebook::

    import cdsp
    demos = cdsp.read_demos("out/sample/demos.mcap")    # or cdsp.ingest("teach.bag", joint="right_hand"),
                                                        # or [cdsp.Demonstration.from_arrays(t, x), ...]
    model = cdsp.fit(demos, progress=True)              # cdsp-learn's default, certified
    model.save("model.mcap")                            # the bytes cdsp-learn writes from the same file
    model = cdsp.Model.open("out/sample/model.mcap")    # refused unless its certificate verifies
    v = model.velocity(x)                               # (n,) or an (N, n) batch, numpy in and out
    path = model.with_goal(g).rollout(x0, dt=0.01, steps=500)

The numbers are those of the Rust tools: ``fit`` is ``cdsp-learn``'s fit, ``velocity`` is
``model::Model::velocity``, ``rollout`` is ``cdsp-replay``'s RK4 integrator, ``certify`` is
``cdsp-learn certify``. See docs/python.md.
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
    fit,
    ingest,
    read_demos,
    read_rollouts,
    write_demos,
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
    "fit",
    "ingest",
    "read_demos",
    "read_rollouts",
    "write_demos",
]
