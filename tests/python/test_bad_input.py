"""Bad input, everywhere it enters (issue 6; docs/reliability.md, "Bad input"; the array rule in
docs/api-contract.md). Each class of bad input gets an error of the right type whose one-line
message names the input and what is expected:

- URDF files (missing, a directory, broken XML, a joint without limits or with an empty range, a
  negative velocity limit, a zero axis, an unknown tip link) in the kinematics, the sda5f plant,
  the controller's arm layer and the command line;
- configuration (TOML syntax, unknown keys, wrong types, NaN/Inf, out-of-range values, empty
  lists, every duration key at zero or below, cross-key rules) in load_config, Config, the
  plant's PlantConfig and the command line;
- arrays (wrong dtype, wrong shape, NaN/Inf at configure time; accepted conversions), the
  controller's sensor dict (with NaN a status in the hot path, not an exception) and the
  plants' commands;
- images (dtype, channels, size against the camera model, strides, emptiness, time stamps);
- the command line: one line on stderr, exit status 2, no traceback.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pivotcpp import graph, kinematics, model, mpc, qp, runtime, vision
from pivotcpp.config import SCHEMA, ConfigError, load_config
from pivotcpp.settings import controller_settings
from pivotcpp.sim import HandsPlant, PlantConfig, PlantConfigError
from pivotcpp.sim.hands import CommandTypeError
from pivotcpp.sim.sda5f import Sda5fPlant
from pivotcpp.tags import face_tags

URDF = Path(__file__).resolve().parents[2] / "urdf" / "sda5f.urdf"
NOMINAL = np.array([1.33, -0.22, 0.25, -0.33, -0.06, -1.45, -1.57])  # see test_kinematics.py


def error(exc_type, fn, *fragments) -> BaseException:
    """Runs fn, expects exactly ``exc_type`` (or a subclass) with a one-line message holding
    every fragment; returns the exception."""
    with pytest.raises(exc_type) as info:
        fn()
    message = str(info.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, f"{fragment!r} not in {message!r}"
    return info.value


def type_error(fn, *fragments) -> BaseException:
    """A TypeError that is not a ValueError (a wrong kind of value, not a wrong value)."""
    exc = error(TypeError, fn, *fragments)
    assert not isinstance(exc, ValueError), type(exc)
    return exc


# ================================================================================= URDF
INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
            'izz="0.01"/></inertial>')
AXIS = '<axis xyz="0 0 1"/>'
LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="2"/>'


def one_joint_urdf(joint_extra: str, joint_type: str = "revolute") -> str:
    """base -> l1 (joint 'shoulder') -> tip (fixed 'flange')."""
    links = "".join(f'<link name="{n}">{INERTIAL}</link>' for n in ("base", "l1", "tip"))
    return (f'<robot name="r">{links}<joint name="shoulder" type="{joint_type}"><parent '
            f'link="base"/><child link="l1"/>{joint_extra}</joint><joint name="flange" '
            f'type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.3 0 0"/>'
            f'</joint></robot>')


BAD_URDFS = {
    "missing": (None, ["not found", "missing.urdf"]),
    "broken": ('<robot name="r"><link name="a">', ["could not parse", "broken.urdf"]),
    "no_limit": (one_joint_urdf(AXIS), ["Joint [shoulder]", "does not specify limits"]),
    "empty_range": (one_joint_urdf(AXIS + '<limit effort="1" velocity="1"/>'),
                    ["joint 'shoulder'", "expected lower < upper"]),
    "reversed": (one_joint_urdf(AXIS + '<limit lower="1" upper="-1" effort="1" velocity="1"/>'),
                 ["joint 'shoulder'", "[1.000000, -1.000000]", "expected lower < upper"]),
    "negative_velocity": (
        one_joint_urdf(AXIS + '<limit lower="-1" upper="1" effort="1" velocity="-3"/>'),
        ["joint 'shoulder'", "velocity", "expected >= 0"]),
    "zero_axis": (one_joint_urdf('<axis xyz="0 0 0"/>' + LIMIT),
                  ["joint 'shoulder'", "axis (0, 0, 0)", "non-zero"]),
    "bad_number": (one_joint_urdf(AXIS + '<limit lower="low" upper="1" effort="1" '
                                         'velocity="1"/>'),
                   ["lower value (low) is not a valid float", "shoulder"]),
}


def write_urdf(directory: Path, name: str) -> Path:
    path = directory / f"{name}.urdf"
    text = BAD_URDFS[name][0]
    if text is not None:
        path.write_text(text)
    return path


def test_the_one_joint_urdf_loads_when_nothing_is_broken(tmp_path):
    path = tmp_path / "good.urdf"
    path.write_text(one_joint_urdf(AXIS + LIMIT))
    arm = kinematics.ArmKinematics(str(path), "base", "tip")
    assert arm.joint_names == ["shoulder"]
    assert tuple(arm.joint_limits[0]) == (-1.0,) and tuple(arm.velocity_limits) == (2.0,)


@pytest.mark.parametrize("name", sorted(BAD_URDFS))
def test_a_bad_urdf_is_a_value_error_naming_the_file_or_joint(tmp_path, name):
    path = write_urdf(tmp_path, name)
    error(ValueError, lambda: kinematics.ArmKinematics(str(path), "base", "tip"),
          *BAD_URDFS[name][1])


def test_a_directory_is_not_a_urdf(tmp_path):
    error(ValueError, lambda: kinematics.ArmKinematics(str(tmp_path), "base", "tip"),
          str(tmp_path), "is a directory")


def test_an_unknown_tip_link_lists_the_valid_ones():
    error(ValueError, lambda: kinematics.ArmKinematics(str(URDF), "torso_link_b1", "arm_left_hand"),
          "unknown link 'arm_left_hand'", "'arm_left_ball'", "'arm_right_ball'")


TORSO_LIMIT = '<limit lower="-2.957" upper="2.957" effort="100" velocity="3.14"/>'
SDA5F_VARIANTS = {  # the robot's URDF broken in one place
    "broken": (lambda text: text[:2000], "could not parse"),
    "no_limit": (lambda text: text.replace(TORSO_LIMIT, ""),
                 "Joint [torso_joint_b1] is of type REVOLUTE but it does not specify limits"),
    "empty_range": (lambda text: text.replace(TORSO_LIMIT, '<limit effort="100" '
                                                           'velocity="3.14"/>'),
                    "joint 'torso_joint_b1' has the limits [0.000000, 0.000000], expected "
                    "lower < upper"),
}


def write_sda5f_variant(directory: Path, name: str) -> Path:
    text = URDF.read_text()
    assert text.count(TORSO_LIMIT) == 1  # the variants below each change the torso joint
    path = directory / f"sda5f_{name}.urdf"
    path.write_text(SDA5F_VARIANTS[name][0](text))
    return path


@pytest.mark.parametrize("name", ["missing", *SDA5F_VARIANTS])
def test_the_sda5f_plant_names_its_urdf(tmp_path, name):
    path = (tmp_path / "sda5f_missing.urdf" if name == "missing"
            else write_sda5f_variant(tmp_path, name))
    fragment = "no such file" if name == "missing" else SDA5F_VARIANTS[name][1]
    cfg = load_config(None, [f"sda5f.urdf='{path}'"], overlays=("sda5f",))
    exc = error(PlantConfigError, lambda: Sda5fPlant(cfg), "sda5f.urdf", str(path), fragment)
    assert isinstance(exc, ValueError)


def test_the_sda5f_plant_refuses_a_robot_without_its_links(tmp_path):
    path = tmp_path / "other.urdf"
    path.write_text(one_joint_urdf(AXIS + LIMIT))
    cfg = load_config(None, [f"sda5f.urdf='{path}'"], overlays=("sda5f",))
    error(PlantConfigError, lambda: Sda5fPlant(cfg), "other.urdf", "unknown link")


def test_the_controllers_arm_layer_names_its_urdf(tmp_path):
    # Two one-joint arms off "base"; the left one's <limit> has no lower and upper.
    text = one_joint_urdf(AXIS + '<limit effort="1" velocity="1"/>').replace(
        "</robot>", f'<link name="r1">{INERTIAL}</link><joint name="right" type="revolute">'
                    f'<parent link="base"/><child link="r1"/>{AXIS}{LIMIT}</joint></robot>')
    path = tmp_path / "two_arms.urdf"
    path.write_text(text)
    arms = runtime.ArmSettings()
    arms.enabled = True
    arms.urdf_path = str(path)
    arms.base_link = "base"
    arms.tip_link = ("tip", "r1")
    arms.min_joints = 1
    settings = controller_settings(load_config(), "qs", arms)
    error(ValueError, lambda: runtime.Controller(settings), "joint 'shoulder'",
          "expected lower < upper")
    arms.urdf_path = str(tmp_path / "nowhere.urdf")
    settings = controller_settings(load_config(), "qs", arms)
    error(ValueError, lambda: runtime.Controller(settings), "nowhere.urdf", "not found")


# ================================================================================= configuration
def config_error(overrides=(), path=None, *fragments) -> ConfigError:
    return error(ConfigError, lambda: load_config(path, list(overrides)), *fragments)


def test_a_toml_syntax_error_names_the_file_and_line(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[box]\nmass = = 2\n")
    config_error((), path, "mine.toml", "TOML syntax error", "line 2")


@pytest.mark.parametrize("override, fragments", [
    ("box.colour=1", ["unknown key 'box.colour'", "box has:", "mass"]),
    ("box.mas=2", ["unknown key 'box.mas'", "did you mean 'box.mass'"]),
    ("boxes.mass=2", ["unknown key 'boxes.mass'", "did you mean 'box'"]),
])
def test_an_unknown_key_is_named_with_what_exists(override, fragments):
    config_error([override], None, *fragments)


@pytest.mark.parametrize("override, fragments", [
    ("box.mass=true", ["box.mass must be a number > 0 (kg)", "got true (a boolean)"]),
    ("box.mass='heavy'", ["box.mass must be a number", '"heavy" (a string)']),
    ("walk.steps=2.5", ["walk.steps must be an integer >= 1", "got 2.5"]),
    ("walk.steps=true", ["walk.steps must be an integer", "a boolean"]),
    ("mpc.no_slip=1", ["mpc.no_slip must be true or false", "got 1"]),
    ("box.size=0.5", ["box.size must be a list of 3 numbers"]),
    ("box.size=[0.6, true, 0.2]", ["box.size must be a list of 3 numbers"]),
    ("walk.policy=3", ["walk.policy must be one of \"ds\", \"qs\", \"graph\""]),
    ("sda5f.urdf=3", ["sda5f.urdf must be a string", "got 3"]),
])
def test_a_wrong_type_names_the_key_and_the_type_allowed(override, fragments):
    config_error([override], None, *fragments)


@pytest.mark.parametrize("text, key", [
    ("[box]\nmass = nan\n", "box.mass"),
    ("[box]\nmass = +inf\n", "box.mass"),
    ("[mpc]\nperiod_s = inf\n", "mpc.period_s"),
    ("[box]\ninitial_yaw_deg = -inf\n", "box.initial_yaw_deg"),
    ("[box]\nsize = [0.6, nan, 0.2]\n", "box.size"),
    ("[camera]\nelevation = nan\n", "camera.elevation"),  # a key with no bounds at all
    ("[disturbance.push]\npoint = [0.0, inf, 0.0]\n", "disturbance.push.point"),
])
def test_nan_and_inf_in_toml_are_refused(tmp_path, text, key):
    path = tmp_path / "c.toml"
    path.write_text(text)
    config_error((), path, "c.toml", f"{key} must be")
    config_error([f"{key}=nan" if "size" not in key and "point" not in key
                  else f"{key}=[nan, 0.1, 0.1]"], None, key)


@pytest.mark.parametrize("override, fragments", [
    ("box.mass=-1", ["box.mass must be a number > 0", "got -1"]),
    ("gait.step_length=0", ["gait.step_length must be a number > 0", "got 0"]),
    ("mpc.horizon=0", ["mpc.horizon must be an integer >= 1 and <= 200", "got 0"]),
    ("mpc.horizon=201", ["mpc.horizon", "<= 200"]),
    ("walk.steps=65", ["walk.steps", "<= 64"]),
    ("camera.width=100000", ["camera.width", "<= 4096"]),
    ("sim.seed=-1", ["sim.seed must be an integer >= 0"]),
    ("friction.hand=0", ["friction.hand must be a number > 0 and <= 2"]),
    ("box.size=[0.6, 0.0, 0.2]", ["box.size", "each > 0"]),
])
def test_out_of_range_names_the_key_and_the_range(override, fragments):
    config_error([override], None, *fragments)


@pytest.mark.parametrize("key", ["box.size", "box.initial_position", "table.size",
                                 "disturbance.push.direction", "sda5f.base_position"])
def test_an_empty_list_is_refused(key):
    config_error([f"{key}=[]"], None, f"{key} must be a list of", "got []")


DURATION_KEYS = sorted(k for k, spec in SCHEMA.items() if spec.unit == "s")


def test_the_duration_keys_are_the_ones_the_issue_names():
    for key in ("walk.timeout_s", "sim.dt", "sim.control_period_s", "mpc.period_s",
                "graph.rest_s", "graph.ds_swing_s", "graph.ds_lift_s", "graph.qs_swing_s",
                "graph.qs_lift_s", "disturbance.push.duration", "realtime.period_s",
                "sensing.vision_max_age_s"):
        assert key in DURATION_KEYS
        assert SCHEMA[key].gt == 0.0, key  # a zero duration is refused, not only a negative one


@pytest.mark.parametrize("key", DURATION_KEYS)
def test_no_duration_may_be_negative(key):
    config_error([f"{key}=-0.5"], None, f"{key} must be a number", "(s)", "got -0.5")


@pytest.mark.parametrize("key", [k for k in DURATION_KEYS if SCHEMA[k].gt == 0.0])
def test_a_duration_that_must_pass_is_not_zero(key):
    config_error([f"{key}=0"], None, f"{key} must be a number > 0", "got 0")


@pytest.mark.parametrize("overrides, fragments", [
    (["sim.control_period_s=0.0015"], ["sim.control_period_s = 0.0015", "whole multiple of "
                                       "sim.dt = 0.001"]),
    (["sim.dt=0.003"], ["sim.control_period_s = 0.01", "sim.dt = 0.003"]),
    (["gait.step_length=0.4"], ["gait.step_length = 0.4 must be < box.size[1] = 0.4"]),
    (["hands.min_squeeze_n=45"], ["hands.min_squeeze_n", "mpc.f_max"]),
])
def test_cross_key_inconsistencies_name_both_keys(overrides, fragments):
    config_error(overrides, None, *fragments)


def test_config_replace_checks_like_a_file():
    cfg = load_config()
    error(ConfigError, lambda: cfg.replace({"walk.steps": True}), "walk.steps", "a boolean")
    error(ConfigError, lambda: cfg.replace({"box.mass": float("nan")}), "box.mass", "nan")


@pytest.mark.parametrize("field, value, fragments", [
    ("box_mass", True, ["box.mass must be a number > 0 (kg), got true (a boolean)"]),
    ("box_mass", "1.5", ["box.mass must be a number > 0", "\"1.5\" (a string)"]),
    ("camera_width", 640.5, ["camera.width must be an integer", "640.5"]),
    ("box_size", ("a", 0.4, 0.2), ["box.size must be a list of 3 numbers"]),
    ("box_size", (0.6, 0.4), ["box.size must be a list of 3 numbers"]),
    ("table_center", (float("nan"), 0.0), ["table.center must be a list of 2 numbers"]),
    ("sim_dt", float("inf"), ["sim.dt must be a number > 0", "inf"]),
    ("sda5f_effort_scale", -1.0, ["sda5f.effort_scale must be a number > 0"]),
    ("hands_kp_tangential", -1.0, ["hands.kp_tangential must be a number >= 0"]),
])
def test_the_plant_config_names_the_key(field, value, fragments):
    """PlantConfig keeps no rules of its own: the schema refuses a bad field, naming its key."""
    error(ConfigError, lambda: PlantConfig.from_mapping(None, **{field: value}), *fragments)
    good = PlantConfig.from_mapping(None)
    error(ConfigError, lambda: good.with_values(**{field: value}), *fragments)


@pytest.mark.parametrize("values, fragments", [
    ({"disturbance.push.duration": 0.0}, ["disturbance.push.duration must be a number > 0"]),
    ({"disturbance.push.direction": [0.0, 0.0, 0.0]}, ["disturbance.push.direction",
                                                        "non-zero", "[0.0, 0.0, 0.0]"]),
    ({"disturbance.bottle.position": [1.0, 0.0]}, ["disturbance.bottle.position = [1.0, 0.0]",
                                                   "box.size[:2]/2 = [0.3, 0.2]"]),
])
def test_a_plant_built_from_a_mapping_names_the_key(values, fragments):
    error(ConfigError, lambda: HandsPlant(values), *fragments)


def test_the_plant_config_wants_a_mapping():
    type_error(lambda: PlantConfig.from_mapping(3), "config: expected a Mapping", "int")
    assert PlantConfig.from_mapping(None) == PlantConfig.from_config(load_config())
    type_error(lambda: PlantConfig.from_mapping(None, box_weight=2.0),
               "PlantConfig has no field 'box_weight'")


# ================================================================================= arrays
@pytest.fixture(scope="module")
def arm():
    return kinematics.ArmKinematics(str(URDF), "torso_link_b1", "arm_left_ball", 7)


def _set(obj, name):
    def setter(x):
        setattr(obj, name, x)
        return getattr(obj, name)
    return setter


def array_calls(arm):
    """(argument name, call with the array, a good float64 value) for array arguments across
    the bindings (model, kinematics, mpc, qp, runtime settings, graph, vision)."""
    H, C = np.eye(2), np.ones((1, 2))
    return {
        "euler": (model.rotation_from_euler, np.array([0.5, 0.25, -0.125])),
        "v": (model.skew, np.array([1.0, -2.0, 0.5])),
        "q": (lambda x: np.concatenate(arm.fk(x)), NOMINAL),
        "g": (lambda x: qp.DenseQp(2, 1).solve(H, x, C, [-np.inf], [1.0]).x,
              np.array([-1.0, -2.0])),
        "gravity": (_set(mpc.Settings(), "gravity"), np.array([0.0, 0.0, -9.5])),
        "box_size_m": (_set(runtime.ControllerSettings(), "box_size_m"), np.array([0.5, 0.25,
                                                                                  0.125])),
        "euler_threshold_rad": (lambda x: graph.DisturbanceDetector(x, 10.0),
                                np.array([0.5, 0.5, 0.5])),
        "K": (lambda x: vision.CameraModel(x, np.eye(4)).K,
              np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])),
    }


ARG_NAMES = ["euler", "v", "q", "g", "gravity", "box_size_m", "euler_threshold_rad", "K"]
BAD_DTYPES = {
    "complex": lambda good: good.astype(complex),
    "bool": lambda good: np.ones(good.shape, bool),
    "numpy strings": lambda good: good.astype(str),
    "list of strings": lambda good: np.full(good.shape, "x").tolist(),
    "object array": lambda good: np.array([None] * good.size, dtype=object).reshape(good.shape),
    "None": lambda good: None,
    "a string": lambda good: "1 2 3",
}


@pytest.mark.parametrize("kind", sorted(BAD_DTYPES))
@pytest.mark.parametrize("name", ARG_NAMES)
def test_an_array_of_no_real_numbers_is_a_type_error_naming_the_argument(arm, name, kind):
    call, good = array_calls(arm)[name]
    call(good)  # the good value passes
    type_error(lambda: call(BAD_DTYPES[kind](good)), f"{name}: expected an array of real "
               "numbers (float64; integers and float32 are converted)")


@pytest.mark.parametrize("name", ARG_NAMES)
def test_a_wrong_shape_is_a_value_error_naming_the_argument(arm, name):
    call, good = array_calls(arm)[name]
    error(ValueError, lambda: call(np.zeros(good.size + 1)), name, "expected",
          f"({good.size + 1},)")


@pytest.mark.parametrize("name", ARG_NAMES)
def test_int_float32_and_strided_arrays_are_converted(arm, name):
    """Lossless conversions are accepted and give exactly the float64 result: float32 and int
    arrays (the good values are exact in both), Fortran order and strided views (copied)."""
    call, good = array_calls(arm)[name]
    expected = np.asarray(call(good)) if name != "euler_threshold_rad" else None
    wide = np.zeros(good.shape[:-1] + (2 * good.shape[-1],))
    wide[..., ::2] = good
    variants = {"float32": good.astype(np.float32), "strided": wide[..., ::2],
                "fortran": np.asfortranarray(good), "list": good.tolist()}
    if np.all(good == np.round(good)):
        variants["int"] = good.astype(np.int64)
    if name == "q":
        del variants["float32"]  # these joint angles are not exact in float32
    for label, value in variants.items():
        got = call(value)
        if expected is not None:
            np.testing.assert_array_equal(np.asarray(got), expected, err_msg=label)


@pytest.mark.parametrize("what, fn, fragments", [
    ("ControllerSettings.box_size_m", lambda: _validated(runtime.ControllerSettings(),
                                                         "box_size_m", [0.6, np.nan, 0.2]),
     ["box_size_m"]),
    ("mpc.Settings.gravity", lambda: _validated(mpc.Settings(), "gravity", [0, 0, np.inf]),
     ["gravity", "finite"]),
    ("graph.Settings.box_size_m", lambda: _validated(graph.Settings(), "box_size_m",
                                                     [np.nan, 0.4, 0.2]), ["box_size_m"]),
    ("IkSettings tolerance", lambda: _validated(kinematics.IkSettings(),
                                                "position_tolerance_m", np.inf),
     ["position_tolerance_m", "> 0"]),
    ("CameraModel T", lambda: vision.CameraModel(np.eye(3), np.diag([1, 1, np.nan, 1])),
     ["T_camera_world", "NaN or Inf"]),
    ("BoxTag centre", lambda: vision.BoxTagLayout([vision.BoxTag(0, [np.nan, 0, 0], [0, 1, 0],
                                                                 [0, 0, 1], 0.1)]),
     ["tag 0", "NaN or Inf"]),
])
def test_nan_and_inf_at_configure_time_are_value_errors(what, fn, fragments):
    error(ValueError, fn, *fragments)


def _validated(settings, name, value):
    setattr(settings, name, value)
    settings.validate()


def test_nan_in_an_arm_argument_is_a_value_error(arm):
    error(ValueError, lambda: arm.fk(np.full(7, np.nan)), "q: contains NaN or Inf")

    def set_posture():
        arm.posture = np.r_[NOMINAL[:6], np.inf]
    error(ValueError, set_posture, "posture: contains NaN or Inf")


# ----------------------------------------------------------------- the controller's sensor dict
@pytest.fixture(scope="module")
def walk():
    """A started qs controller, the plant's sensors and its first command."""
    cfg = load_config(None, ["sensing.enabled=false"])  # the plant's sensor dict as it is
    with HandsPlant(cfg) as plant:
        sensors = plant.reset()
        controller = runtime.Controller(controller_settings(cfg, "qs"))
        controller.start(sensors, graph.WalkTarget(2, 0.0))
        command = controller.tick(sensors)
        sensors = plant.step(command)
        yield controller, plant, sensors, command


def test_nan_in_a_sensor_sample_is_a_status_and_the_previous_command(walk):
    controller, _, sensors, _ = walk
    good = controller.tick(sensors)
    assert good["status"] == "ok"
    for key, value in (("hand1_force", [np.nan, 0.0, 0.0]), ("box_quaternion",
                                                            [0.0, 0.0, np.nan, 1.0]),
                       ("t", np.nan)):
        bad = dict(sensors, **{key: value})
        command = controller.tick(bad)  # no exception: the hot path reports it
        assert command["status"] == "bad_sensors", key
        for k in ("hand1_position", "hand2_position", "hand1_force", "hand2_force"):
            np.testing.assert_array_equal(command[k], good[k], err_msg=f"{key}: {k}")
    assert controller.tick(sensors)["status"] == "ok"  # and it recovers


def test_nan_joint_positions_are_a_status_too():
    """The arm controller's joint positions are a sample like the others: NaN is bad_sensors
    (start() still refuses it: that is configure time)."""
    cfg = load_config(None, ["sensing.enabled=false"], overlays=("exp1", "sda5f"))
    with Sda5fPlant(cfg) as plant:
        sensors = plant.reset()
        controller = runtime.Controller(controller_settings(cfg, "qs", plant.arm_settings()))
        bad = dict(sensors, arm2_joint_position=np.r_[sensors["arm2_joint_position"][:6],
                                                      np.nan])
        error(ValueError, lambda: controller.start(bad, graph.WalkTarget(2, 0.0)),
              "joint_position[1]")
        controller.start(sensors, graph.WalkTarget(2, 0.0))
        good = controller.tick(sensors)
        assert good["status"] == "ok"
        command = controller.tick(bad)
        assert command["status"] == "bad_sensors"
        np.testing.assert_array_equal(command["hand2_position"], good["hand2_position"])


@pytest.mark.parametrize("key, value, exc_type, fragments", [
    ("hand1_force", "abc", TypeError, ["hand1_force: expected an array of real numbers",
                                       "a str"]),
    ("hand1_force", np.zeros(3, complex), TypeError, ["hand1_force", "dtype complex128"]),
    ("hand2_velocity", None, TypeError, ["hand2_velocity", "got None"]),
    ("box_position", [0.0, 0.0], ValueError, ["box_position: expected shape (3,), got (2,)"]),
    ("t", "now", TypeError, ["sensors: 't' expected a number (time, s)", "a str"]),
    ("hand1_in_contact", "yes", TypeError, ["'hand1_in_contact' expected True or False",
                                            "'yes'"]),
    ("sequence", -1, TypeError, ["'sequence' expected an integer >= 0", "-1"]),
])
def test_a_bad_sensor_value_names_the_key(walk, key, value, exc_type, fragments):
    controller, _, sensors, _ = walk
    exc = error(exc_type, lambda: controller.tick(dict(sensors, **{key: value})), *fragments)
    if exc_type is TypeError:
        assert not isinstance(exc, ValueError)


def test_sensors_that_are_not_a_complete_dict_are_named(walk):
    controller, _, sensors, _ = walk
    missing = {k: v for k, v in sensors.items() if k != "hand2_force"}
    error(ValueError, lambda: controller.tick(missing), "missing key 'hand2_force'")
    type_error(lambda: controller.tick(list(sensors.items())), "sensors: expected a dict",
               "a list")
    oracle = load_config(None, ["sensing.enabled=false"])
    loop = runtime.ControllerLoop(controller_settings(oracle, "qs"), runtime.LoopSettings())
    type_error(lambda: loop.write_sensors(None), "sensors: expected a dict", "NoneType")


@pytest.mark.parametrize("key, value, exc_type, fragments", [
    ("hand1_force", np.zeros(3, complex), CommandTypeError, ["hand1_force: expected 3 real "
                                                             "numbers", "complex128"]),
    ("hand2_position", None, CommandTypeError, ["hand2_position", "None"]),
    ("hand1_velocity", [True, False, True], CommandTypeError, ["hand1_velocity"]),
    ("hand1_normal", "up", CommandTypeError, ["hand1_normal", "'up'"]),
    ("hand2_force", [0.0, 1.0], ValueError, ["hand2_force: expected shape (3,), got (2,)"]),
    ("hand1_position", [0.0, np.inf, 0.9], ValueError, ["hand1_position: non-finite"]),
])
def test_a_bad_plant_command_names_the_key(walk, key, value, exc_type, fragments):
    _, plant, _, command = walk
    exc = error(exc_type, lambda: plant.step(dict(command, **{key: value})), *fragments)
    if exc_type is CommandTypeError:  # a TypeError, and a ValueError as the plants' errors were
        assert isinstance(exc, TypeError) and isinstance(exc, ValueError)
    else:
        assert not isinstance(exc, TypeError)


def test_a_plant_command_that_is_not_a_mapping_is_a_type_error(walk):
    _, plant, _, command = walk
    error(TypeError, lambda: plant.step(list(command)), "command: expected a mapping", "list")
    plant.step(command)  # float32 and int arrays are fine too:
    plant.step(dict(command, hand1_force=np.asarray(command["hand1_force"], np.float32)))


# ================================================================================= images
W, H = 640, 480


@pytest.fixture(scope="module")
def scene():
    """Three 640 x 480 frames of the resting box, one at 320 x 240, and the cameras."""
    with HandsPlant() as plant:
        plant.reset()
        names = list(plant.camera_views())
        images = [plant.render(W, H, n) for n in names]
        small = plant.render(320, 240, names[1])
        cameras = vision.plant_cameras(plant, W, H)
    layout = vision.layout_from_face_tags(face_tags(load_config()["box.size"]))
    return {"images": images, "small": small, "cameras": [cameras[n] for n in names],
            "layout": layout}


@pytest.mark.parametrize("dtype", [np.float32, np.int16, np.uint16, bool])
def test_an_image_of_another_dtype_than_uint8_is_a_type_error(scene, dtype):
    image = scene["images"][0].astype(dtype)
    type_error(lambda: vision.detect(image), "image: expected dtype uint8",
               "image.astype(np.uint8)")
    estimator = vision.BoxPoseEstimator(scene["layout"], scene["cameras"])
    images = [scene["images"][0], image, scene["images"][2]]
    type_error(lambda: estimator.estimate(images, 0.0), "images[1]: expected dtype uint8")


@pytest.mark.parametrize("shape", [(48, 64, 2), (48, 64, 5), (64,), (2, 48, 64, 3)])
def test_an_image_of_other_channels_or_dimensions_is_refused(shape):
    error(ValueError, lambda: vision.detect(np.zeros(shape, np.uint8)),
          "image: expected shape (H, W) grey or (H, W, 3) RGB (or (H, W, 4) RGBA)",
          f"got {shape}")


def test_grey_rgb_and_rgba_are_the_same_detections(scene):
    rgb = scene["images"][0]
    grey = np.ascontiguousarray(rgb[:, :, 0])  # the plant renders grey in all three channels
    rgba = np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])
    ids = [d.id for d in vision.detect(grey)]
    assert ids and ids == [d.id for d in vision.detect(rgb)] == [d.id for d in vision.detect(rgba)]


def test_an_image_whose_size_is_not_its_cameras_is_refused(scene):
    estimator = vision.BoxPoseEstimator(scene["layout"], scene["cameras"])
    assert estimator.estimate(scene["images"], 0.0).valid
    images = [scene["images"][0], scene["small"], scene["images"][2]]
    fragments = ("images[1]", "width x height = 640 x 480", "got 320 x 240")
    error(ValueError, lambda: estimator.estimate(images, 0.0), *fragments)
    error(ValueError, lambda: vision.estimate_box(images, scene["cameras"], scene["layout"]),
          *fragments)
    error(ValueError, lambda: vision.VisionThread(scene["layout"], scene["cameras"], width=320,
                                                  height=240),
          "cameras[0]", "640 x 480", "the loop's frames are 320 x 240")
    with vision.VisionThread(scene["layout"], scene["cameras"]) as vt:
        error(ValueError, lambda: vt.write_frames(images, 0.0), "images[1]", "480 x 640")


def test_camera_model_sizes_are_checked(scene):
    cam = scene["cameras"][0]
    assert (cam.width, cam.height) == (W, H)
    error(ValueError, lambda: vision.CameraModel(cam.K, cam.T_camera_world, width=640),
          "640 x 0", "both 0")
    from pivotcpp.sim import camera_views
    view = next(iter(camera_views(0.8, (0.0, 0.0)).values()))
    error(ValueError, lambda: vision.camera_model(view, 0, 480), "width", "1..16384", "got 0")
    type_error(lambda: vision.camera_model(view, 640.0, 480), "width", "integer", "640.0")
    type_error(lambda: vision.camera_model("front", 640, 480), "camera", "pivotcpp.sim.Camera")


@pytest.mark.parametrize("make", [lambda im: im[:, :, 1], lambda im: im[:, ::2],
                                  lambda im: np.ascontiguousarray(im[:, :, 0]).T],
                         ids=["channel slice", "column stride", "transposed"])
def test_an_image_whose_pixels_are_not_contiguous_is_refused(scene, make):
    error(ValueError, lambda: vision.detect(make(scene["images"][0])), "image",
          "rows of contiguous pixels", "np.ascontiguousarray(image)")


def test_a_row_stride_is_used_in_place(scene):
    grey = np.ascontiguousarray(scene["images"][0][:, :, 0])
    wide = np.zeros((H, W + 32), np.uint8)
    wide[:, :W] = grey
    a, b = vision.detect(grey), vision.detect(wide[:, :W])
    assert [d.id for d in a] == [d.id for d in b] and a
    np.testing.assert_array_equal(a[0].corners, b[0].corners)


def test_other_image_arguments_are_named(scene):
    estimator = vision.BoxPoseEstimator(scene["layout"], scene["cameras"])
    error(ValueError, lambda: vision.detect(np.zeros((0, 64), np.uint8)), "non-empty")
    type_error(lambda: estimator.estimate(scene["images"][0], 0.0),
               "images: expected a list of images", "pass [image]")
    error(ValueError, lambda: estimator.estimate(scene["images"], float("nan")),
          "timestamp_s", "finite")
    error(ValueError, lambda: estimator.estimate(scene["images"][:2], 0.0),
          "one image per camera (3), got 2")
    type_error(lambda: vision.detect([[0, 1], [2, 3]]), "image: expected a numpy uint8 array")
    type_error(lambda: vision.estimator_settings(refine="yes"), "refine", "True or False")
    error(ValueError, lambda: vision.estimator_settings(refine_iteration=3),
          "unknown fusion setting 'refine_iteration'", "refine_iterations")
    type_error(lambda: vision.VisionThread(scene["layout"], scene["cameras"], period_s="fast"),
               "period_s", "'fast'")


# ================================================================================= command line
def pivotcpp(*args, cwd):
    return subprocess.run([sys.executable, "-m", "pivotcpp.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def files(tmp: Path) -> dict:
    (tmp / "nan.toml").write_text("[box]\nmass = nan\n")
    (tmp / "syntax.toml").write_text("[walk]\nsteps = = 2\n")
    (tmp / "a_file").write_text("")
    return {name: write_sda5f_variant(tmp, name) for name in SDA5F_VARIANTS}


CLI_CASES = [
    (["run", "walk", "--config", "nan.toml"], "nan.toml: box.mass must be a number > 0 (kg), "
                                               "got nan"),
    (["run", "walk", "--config", "syntax.toml"], "syntax.toml: TOML syntax error"),
    (["run", "walk", "--set", "box.mass=inf"], "box.mass must be a number > 0 (kg), got inf"),
    (["run", "walk", "--set", "box.mass=true"], "got true (a boolean)"),
    (["run", "walk", "--set", "box.size=[]"], "box.size must be a list of 3 numbers"),
    (["run", "walk", "--set", "box.colour=red"], "unknown key 'box.colour'"),
    (["run", "walk", "--set", "walk.timeout_s=0"], "walk.timeout_s must be a number > 0 (s)"),
    (["run", "walk", "--set", "graph.qs_lift_s=-1"], "graph.qs_lift_s must be a number > 0"),
    (["run", "walk", "--set", "mpc.horizon=0"], "mpc.horizon must be an integer >= 1"),
    (["run", "walk", "--set", "gait.step_length=0"], "gait.step_length must be a number > 0"),
    (["run", "walk", "--set", "sim.control_period_s=0.0015"], "whole multiple of sim.dt"),
    (["run", "walk", "--set", "disturbance.push.direction=[0,0,0]"],
     "disturbance.push.direction = [0.0, 0.0, 0.0] must be non-zero"),
    (["run", "walk", "--set", "disturbance.bottle.position=[1.0,0.0]"],
     "disturbance.bottle.position = [1.0, 0.0] must be on the box's top"),
    (["run", "walk", "--out", "a_file/out"], "--out a_file/out: a_file exists and is not a "
                                             "directory"),
    (["run", "walk", "--video", "a_file/v.mp4"], "a_file exists and is not a directory"),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.urdf='sda5f_broken.urdf'"],
     "sda5f.urdf 'sda5f_broken.urdf': kinematics: urdfdom could not parse"),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.urdf='sda5f_no_limit.urdf'"],
     SDA5F_VARIANTS["no_limit"][1]),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.urdf='sda5f_empty_range.urdf'"],
     SDA5F_VARIANTS["empty_range"][1]),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.urdf='missing.urdf'"],
     "sda5f.urdf: no such file 'missing.urdf'"),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.urdf=./robot.urdf"],
     "needs quotes: sda5f.urdf='\"./robot.urdf\"'"),
    (["run", "walk", "--plant", "sda5f", "--set", "sda5f.base_position=[0.3,0.0,0.25]"],
     "puts the robot's pedestal inside the table"),
    (["bench", "loop", "--seconds", "inf"], "--seconds: inf must be a finite number > 0"),
    (["bench", "mpc", "--horizons", "0"], "--horizons"),
]


@pytest.mark.parametrize("args, fragment", CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_the_command_line_says_it_in_one_line_and_exits_2(tmp_path, args, fragment):
    files(tmp_path)
    proc = pivotcpp(*args, *(["--no-progress"] if args[0] == "run" else []), cwd=tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("pivotcpp") and "error" in lines[0], lines[0]
    assert fragment in lines[0], lines[0]
    assert not list(tmp_path.rglob("result.json"))  # no run happened
