"""pivotcpp: graph MPC for pivoting gait.

The C++ core (model, qp, mpc, graph, control, runtime) lives in the extension module
``pivotcpp._core``; this package re-exports it, adds Python-side argument checks, the PyBullet
plant (``pivotcpp.sim``), the experiments and the command line (``pivotcpp``).
"""

try:
    from . import _core
except ImportError as exc:  # pragma: no cover - only when the extension was not built
    raise ImportError(
        "pivotcpp's C++ extension (pivotcpp._core) is not built or failed to load: "
        f"{exc}. Build and install it with `make setup` (or `pip install .` after installing "
        "the Debian packages in tools/apt-packages.txt)."
    ) from exc

from . import qp  # noqa: E402
from ._core import control, graph, kinematics, model, mpc, runtime  # noqa: E402

__version__ = _core.version()

__all__ = ["__version__", "control", "graph", "kinematics", "model", "mpc", "qp", "runtime"]
