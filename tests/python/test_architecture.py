"""The house rules of docs/architecture.md, checked on the source tree: imports point one way,
the engine-free parts load without a physics engine, files and the driver stay small, and a new
plant is one registry line that the driver drives like the real ones."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "pivotcpp"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every pivotcpp module ``path`` imports, at any depth of the file (function-level imports
    included): ``from .x import y`` counts as pivotcpp...x and, if y is a module, as that."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("pivotcpp"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("pivotcpp"):
                continue
            found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names)
    return found


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {name: {m for m in _imports(path) if m in modules and m != name}
            for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    sys.setrecursionlimit(max(1000, 10 * len(graph)))
    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_import_checker_sees_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_two_modules_of_the_package_import_each_other():
    graph = _graph()
    assert "pivotcpp.experiments.driver" in graph and graph["pivotcpp.experiments.driver"]
    assert _cycles(graph) == []


@pytest.mark.parametrize("module", ["pivotcpp.tags", "pivotcpp.vision", "pivotcpp.settings",
                                    "pivotcpp.bench.vision", "pivotcpp.sim.plant",
                                    "pivotcpp.sim.config", "pivotcpp.sim.disturbances",
                                    "pivotcpp.experiments.sensing"])
def test_engine_free_parts_import_no_physics_engine(module):
    code = f"import sys, {module}; print('pybullet' in sys.modules or 'mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_the_driver_is_short_and_no_source_file_is_long():
    assert len((PACKAGE / "experiments" / "driver.py").read_text().splitlines()) <= 250
    sources = [p for p in (*PACKAGE.rglob("*.py"), *(ROOT / "cpp").rglob("*.[ch]pp"),
                           *(ROOT / "bindings").glob("*.[ch]pp"))
               if p.name != "dense_qp.hpp"]
    long = {str(p.relative_to(ROOT)): n for p in sources
            if (n := len(p.read_text().splitlines())) > 600}
    assert long == {}


def test_comments_cite_only_documents_in_the_repo():
    """A cited document (``docs/x.md``, or a name in capitals such as ``README.md``) exists."""
    cited = re.compile(r"(docs/[\w-]+\.md|\b[A-Z][A-Z_-]*\.md\b)")
    missing = set()
    for path in (*PACKAGE.rglob("*.py"), *PACKAGE.rglob("*.toml"), *(ROOT / "cpp").rglob("*pp"),
                 *(ROOT / "bindings").glob("*pp"), *(ROOT / "tests").rglob("*.py"),
                 *(ROOT / "tests").rglob("*.cpp"), *(ROOT / "docs").glob("*.md"),
                 *(ROOT / "examples").rglob("*.*"), ROOT / "README.md", ROOT / "Makefile"):
        if path.name == "test_architecture.py":
            continue
        for name in cited.findall(path.read_text(errors="replace")):
            if not (ROOT / name).is_file() and not (ROOT / "docs" / name).is_file():
                missing.add(f"{path.relative_to(ROOT)}: {name}")
    assert missing == set()


# ---------------------------------------------------------------- a plant from the registry
class FakePlant:
    """An engine-free plant: the box rests where it is and the hands stay on it, whatever the
    command; it counts what the driver asks of it."""

    name = "fake"

    def __init__(self, config=None, **kwargs):
        from pivotcpp.sim.config import PlantConfig, resolve_config

        self.full_config = resolve_config(config)
        self.config = PlantConfig.from_config(self.full_config)
        self.disturbances_applied = []
        self.steps = 0
        self.commands = []
        self.t = 0.0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self.closed = True

    def _sensors(self):
        half = np.asarray(self.config.box_size) / 2
        centre = np.array([*self.config.box_initial_position,
                           self.config.table_height + half[2]])
        out = {"t": self.t, "box_position": centre, "box_quaternion": np.array([0, 0, 0, 1.0]),
               "box_linear_velocity": np.zeros(3), "box_angular_velocity": np.zeros(3)}
        for i, side in ((1, -1), (2, 1)):
            out[f"hand{i}_position"] = centre + [self.config.hands_contact_ahead,
                                                 side * (half[1] + self.config.hands_ball_radius),
                                                 0.0]
            out[f"hand{i}_velocity"] = np.zeros(3)
            out[f"hand{i}_quaternion"] = np.array([0, 0, 0, 1.0])
            out[f"hand{i}_force"] = np.array([0.0, -side * 30.0, 1.4 * 9.81 / 2])
            out[f"hand{i}_in_contact"] = True
        return out

    def reset(self):
        self.t = 0.0
        return self._sensors()

    def step(self, command):
        self.steps += 1
        self.commands.append(command)
        self.t += self.config.sim_control_period_s
        return self._sensors()

    def measure(self):
        from pivotcpp.sim.world import box_vertices_body

        s = self._sensors()
        vertices = s["box_position"] + box_vertices_body(self.config.box_size)
        on_table = np.array([v[2] < self.config.table_height + 1e-6 for v in vertices])
        return {"t": self.t, "box_position": s["box_position"],
                "box_quaternion": s["box_quaternion"], "box_euler": np.zeros(3),
                "box_vertices": vertices, "vertex_on_table": on_table, "tilt_deg": 0.0,
                "hand1_in_contact": True, "hand2_in_contact": True, "bottle_present": False,
                "bottle_on_box": None}

    def arm_settings(self):
        return None


def test_a_plant_from_the_registry_is_driven_by_the_same_driver(monkeypatch):
    from pivotcpp.config import load_config
    from pivotcpp.experiments import driver
    from pivotcpp.sim import plant as registry

    made = []

    class Spec(registry.PlantSpec):
        def load(self):
            def build(config, **kwargs):
                made.append(FakePlant(config, **kwargs))
                return made[-1]
            return build

    monkeypatch.setitem(registry.PLANTS, "fake", Spec("tests:FakePlant"))
    assert "fake" in registry.plant_names()
    # The fake plant has no cameras: the controller reads its box state (--oracle).
    config = load_config(None, ["walk.steps=1", "walk.timeout_s=0.5", "sensing.enabled=false"])
    run = driver.run_walk(config, "fake", "fake", "ds")
    (plant,) = made
    # One controller tick per control period until the timeout, each command a full hand
    # command the plant could apply; the verdict is the plant's record (the box never moved).
    assert plant.steps == len(run.t) - 1 >= 40 and plant.closed
    first = plant.commands[0]
    for i in (1, 2):
        for key in ("position", "velocity", "quaternion", "force", "normal"):
            assert np.shape(first[f"hand{i}_{key}"]) == ((4,) if key == "quaternion" else (3,))
    assert first["status"] == "ok"
    assert not run.success and "rest pose within walk.timeout_s" in run.failure
    with pytest.raises(ValueError,
                       match="--plant must be one of hands, sda5f, mujoco, mujoco-sda5f, fake"):
        registry.make_plant("robot", config)
