"""pivotcpp: graph MPC for pivoting gait.

The C++ core (model, qp, mpc, graph, control, runtime) lives in the extension module
``pivotcpp._core``; this package re-exports it, adds Python-side argument checks, the PyBullet
plant (``pivotcpp.sim``), the experiments and the command line (``pivotcpp``).
"""

import os

# MuJoCo picks its OpenGL backend when it is first imported: headless EGL (Mesa's software
# renderer here) unless the user chose one. Set before anything imports mujoco (the mujoco
# plant, pivotcpp.sim.mujoco_hands, checks it).
os.environ.setdefault("MUJOCO_GL", "egl")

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


def build_info() -> dict:
    """{"version": the release, "commit": the git commit the package was built from ("+dirty"
    with uncommitted changes; "unknown" when it was not built from a git checkout)}."""
    import json
    from importlib import resources

    try:
        info = json.loads((resources.files(__name__) / "_build_info.json").read_text())
    except (OSError, ValueError):
        info = {}
    return {"version": __version__, "commit": str(info.get("commit") or "unknown")}


__all__ = ["__version__", "build_info", "control", "graph", "kinematics", "model", "mpc", "qp",
           "runtime"]
