"""Probes behind docs/plant.md's and docs/results.md's engine comparisons (PyBullet `hands`
against MuJoCo `mujoco`). Each prints what the docs quote.

    python tools/engine_probe.py coulomb [KEY=VALUE ...]
        the box alone on the table pushed by 0.5, 0.9, 1.1 and 1.25 × μ m g for 0.5 s: how far it
        slid beside Coulomb's law (pivotcpp.sim.mujoco_world.coulomb_slide), MuJoCo only
    python tools/engine_probe.py grip PLANT [KEY=VALUE ...]
        the balls lift the box 1 cm and hold it by friction for 2 s (squeeze 30 N, their
        feedforward carrying its weight): where the box hangs below the balls and how fast it
        creeps
    python tools/engine_probe.py landing PLANT VERTEX OVERLAY POLICY T_MIN [KEY=VALUE ...]
        one walk (configs/OVERLAY.toml, walk.policy = POLICY): the bottom vertex VERTEX (bit 0:
        +x, bit 1: +y) around its first touchdown after T_MIN s, every other tick: its height
        above the table, where it is against its first sample on the table, whether measure()
        has it on the table, and the reference Euler angles

    python tools/engine_probe.py pivot-contact PLANT POLICY [KEY=VALUE ...]
        exp1's walk (walk.policy = POLICY, sim.seed 0) on PLANT: of the control periods in which
        the box is tilted (a bottom vertex 5 mm up), in how many the lowest bottom vertex, the
        pivot, has no contact with the table at the period's end

    python tools/engine_probe.py servo [KEY=VALUE ...]
        the mujoco-sda5f robot at its grasp, the left wrist roll (joint 7) told 5 rad/s: its
        velocity after 10, 30, 60 ms; and exp1's DS walk: as configured, and without the
        joints' armature

    python tools/engine_probe.py step-cost [KEY=VALUE ...]
        the mujoco plant holding the box (squeeze 30 N): the median wall time of MuJoCo's bare
        mj_step, of its parts (mj_forward, mj_collision), and of mj_step without the no-slip
        pass and with the Euler integrator, each from the same state; and PyBullet's bare step
        in the hands plant beside it

Run from the repository root with the package importable (``make setup``, or
``PYTHONPATH=python``).
"""

from __future__ import annotations

import sys

import numpy as np


def coulomb(overrides: dict) -> None:
    from pivotcpp.sim.mujoco_world import coulomb_slide

    for ratio in (0.5, 0.9, 1.1, 1.25):
        out = coulomb_slide(overrides, ratio, 0.5)
        print(f"{ratio:4} x mu m g: slid {out['slid_m'] * 1e3:9.4f} mm, Coulomb "
              f"{out['coulomb_m'] * 1e3:9.4f} mm")


def grip(plant_name: str, overrides: dict) -> None:
    from pivotcpp.sim.config import resolve_config
    from pivotcpp.sim.plant import make_plant

    mass = resolve_config(overrides)["box.mass"]
    for label, box_mass in (("as configured", mass), ("1 kg heavier", mass + 1.0)):
        cfg = {"hands.contact_ahead": 0.0, **overrides, "box.mass": box_mass}
        with make_plant(plant_name, cfg) as plant:
            plant.reset()
            pos, quat = plant.box_state()[:2]
            g = plant.config.sim_gravity
            weight = {i: np.array([0.0, 0.0, box_mass * g / 2]) for i in (1, 2)}
            below = []
            for _ in range(200):
                s = plant.step(plant.command_following_box(pos + [0, 0, 0.01], quat,
                                                           squeeze_n=30.0, extra_force=weight))
                below.append(s["hand1_position"][2] - plant.box_state()[0][2])
        below = 1e3 * np.array(below)
        print(f"{plant_name}, {label} ({box_mass:.2f} kg): the box hangs {below[49]:.3f} mm "
              f"below the balls at 0.5 s, {below[199]:.3f} mm at 2.0 s (creep "
              f"{(below[199] - below[49]) / 1.5 * 1e3:.0f} um/s)")


def landing(plant_name: str, vertex: int, overlay: str, policy: str, t_min: float,
            overrides: list) -> None:
    from pivotcpp.config import load_config
    from pivotcpp.experiments import measure
    from pivotcpp.experiments.driver import run_walk

    samples = []
    add = measure.Series.add

    def recording(self, t, truth, command, sensors):
        samples.append((t, truth["box_vertices"][vertex].copy(),
                        bool(truth["vertex_on_table"][vertex]), int(command["node"]),
                        np.degrees(np.asarray(command["euler_reference"]))))
        return add(self, t, truth, command, sensors)

    measure.Series.add = recording
    try:
        cfg = load_config(None, [f"walk.policy={policy}", *overrides], overlays=(overlay,))
        record = run_walk(cfg, plant_name, "probe", policy)
    finally:
        measure.Series.add = add
    table = cfg["table.height"]
    print(f"{plant_name}: success {record.success}; {record.failure or ''}")
    first = next(k for k, s in enumerate(samples) if s[0] > t_min and s[2])
    anchor = samples[first][1]
    print(f"vertex {vertex} first on the table at {samples[first][0]:.2f} s")
    for t, v, on, node, ref in samples[max(0, first - 8):first + 24:2]:
        print(f"{t:5.2f} s  height {(v[2] - table) * 1e3:6.2f} mm  along the table "
              f"({(v[0] - anchor[0]) * 1e3:6.2f}, {(v[1] - anchor[1]) * 1e3:6.2f}) mm  "
              f"on the table {int(on)}  node {node}  reference {np.round(ref, 2)} deg")


def pivot_contact(plant_name: str, policy: str, overrides: list) -> None:
    from pivotcpp.config import load_config
    from pivotcpp.experiments import measure
    from pivotcpp.experiments.driver import run_walk
    from pivotcpp.sim.plant import plant_overlays

    tilted, off, depth = 0, 0, []
    add = measure.Series.add

    def recording(self, t, truth, command, sensors):
        nonlocal tilted, off
        heights = np.asarray(truth["box_vertices"])[:4, 2]
        if heights.max() - heights.min() > 0.005:
            tilted += 1
            pivot = int(np.argmin(heights))
            if truth["vertex_on_table"][pivot]:
                depth.append(table - heights[pivot])
            else:
                off += 1
        return add(self, t, truth, command, sensors)

    cfg = load_config(None, [f"walk.policy={policy}", *overrides],
                      overlays=("exp1",) + plant_overlays(plant_name))
    table = cfg["table.height"]
    measure.Series.add = recording
    try:
        record = run_walk(cfg, plant_name, "probe", policy)
    finally:
        measure.Series.add = add
    depth_um = 1e6 * np.array(depth or [0.0])
    print(f"{plant_name}, {policy}: success {record.success}; the pivot without a contact in "
          f"{off} of {tilted} tilted periods ({100 * off / max(tilted, 1):.1f} %); in contact "
          f"it sits {np.percentile(depth_um, 5):.1f}-{np.percentile(depth_um, 95):.1f} um into "
          f"the table (5th-95th percentile)")


def servo(overrides: dict) -> None:
    from pivotcpp.config import load_config
    from pivotcpp.experiments.driver import run_walk
    from pivotcpp.sim.plant import make_plant, plant_overlays

    for label, extra in (("as configured", []), ("no armature",
                                                 ["mujoco.armature_per_effort=0"])):
        keys = [f"{k}={v}" for k, v in overrides.items()] + extra
        cfg = load_config(None, keys, overlays=("exp1",) + plant_overlays("mujoco-sda5f"))
        with make_plant("mujoco-sda5f", cfg) as plant:
            s = plant.reset()
            command = plant.command_following_box(s["box_position"], s["box_quaternion"])
            target = {1: np.zeros(7), 2: np.zeros(7)}
            target[1][6] = 5.0  # the wrist roll: 7.35 N m
            command.update({f"arm{i}_joint_velocity": target[i] for i in (1, 2)})
            velocity = []
            for _ in range(10):
                s = plant.step(command)
                velocity.append(s["arm1_joint_velocity"][6])
        walk = run_walk(load_config(None, keys + ["sensing.enabled=false"],
                                    overlays=("exp1",) + plant_overlays("mujoco-sda5f")),
                        "mujoco-sda5f", "ds", "ds")
        print(f"{label:14}: the wrist roll told 5 rad/s is at {velocity[0]:.2f}, "
              f"{velocity[2]:.2f}, {velocity[5]:.2f} rad/s after 10, 30, 60 ms; exp1's DS walk "
              f"(sensing off) {'succeeds' if walk.success else 'fails: ' + walk.failure}")


def step_cost(overrides: dict, samples: int = 3000) -> None:
    import time

    import mujoco

    from pivotcpp.sim.plant import make_plant

    def median_us(fn, reset=None) -> float:
        times = []
        for _ in range(samples):
            if reset is not None:
                reset()
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return float(np.median(times)) * 1e6

    def holding(plant):
        plant.reset()
        for _ in range(30):
            plant.step(plant.command_following_box(*plant.box_state(), squeeze_n=30.0))

    with make_plant("hands", overrides) as plant:
        holding(plant)
        print(f"PyBullet step (hands plant)          {median_us(plant.physics_step):6.2f} us")
    with make_plant("mujoco", overrides) as plant:
        holding(plant)
        m, d = plant.model, plant.data
        kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.zeros(mujoco.mj_stateSize(m, kind))
        mujoco.mj_getState(m, d, state, kind)

        def again():
            mujoco.mj_setState(m, d, state, kind)

        rows = [("MuJoCo mj_step (mujoco plant)", lambda: mujoco.mj_step(m, d)),
                ("  mj_forward", lambda: mujoco.mj_forward(m, d)),
                ("  mj_collision", lambda: mujoco.mj_collision(m, d))]
        for label, fn in rows:
            print(f"{label:36} {median_us(fn, again):6.2f} us")
        noslip = m.opt.noslip_iterations
        m.opt.noslip_iterations = 0
        print(f"{'  mj_step, no-slip pass off':36} "
              f"{median_us(lambda: mujoco.mj_step(m, d), again):6.2f} us")
        m.opt.noslip_iterations = noslip
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        print(f"{'  mj_step, Euler':36} {median_us(lambda: mujoco.mj_step(m, d), again):6.2f} us")
        print(f"(contacts {d.ncon}, constraint rows {d.nefc}, solver iterations "
              f"{d.solver_niter[0]})")


def _pairs(args) -> dict:
    import tomllib

    out = {}
    for arg in args:
        key, _, value = arg.partition("=")
        out[key] = tomllib.loads(f"v = {value}")["v"]
    return out


def main(argv) -> int:
    if not argv or argv[0] not in ("coulomb", "grip", "landing", "pivot-contact", "servo",
                                   "step-cost"):
        print(__doc__)
        return 2
    if argv[0] == "coulomb":
        coulomb(_pairs(argv[1:]))
    elif argv[0] == "step-cost":
        step_cost(_pairs(argv[1:]))
    elif argv[0] == "pivot-contact":
        pivot_contact(argv[1], argv[2], argv[3:])
    elif argv[0] == "servo":
        servo(_pairs(argv[1:]))
    elif argv[0] == "grip":
        grip(argv[1], _pairs(argv[2:]))
    else:
        landing(argv[1], int(argv[2]), argv[3], argv[4], float(argv[5]), argv[6:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
