"""pivotcpp: graph MPC for pivoting gait.

The C++ core (model, qp, mpc) lives in the extension module ``pivotcpp._core``; this package
re-exports it with Python-side argument checks and adds the command line (``pivotcpp``).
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
from ._core import model, mpc  # noqa: E402

__version__ = _core.version()

__all__ = ["__version__", "model", "mpc", "qp"]
