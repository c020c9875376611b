"""One source of settings: every parameter in params/ is a field of the node's config
dataclasses with that default, and the benchmark reads the same files."""
import dataclasses
from pathlib import Path

import pytest
import yaml

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.settings import NODE_CONFIGS, config_from, params_with, read_params

PARAMS = Path(__file__).resolve().parents[1] / "params"


def _fields(node):
    out = {}
    for cls, prefix in NODE_CONFIGS[node][1]:
        cls = cls if dataclasses.is_dataclass(cls) else cls()
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            out[prefix + f.name] = (cls.__name__, default)
    return out


@pytest.mark.parametrize("node", sorted(NODE_CONFIGS))
def test_every_default_in_code_is_the_value_in_params(node):
    values = read_params(node, PARAMS)
    fields = _fields(node)
    assert sorted(set(values) - set(fields)) == [], f"params/{NODE_CONFIGS[node][0]} sets what {node} does not declare"
    assert sorted(set(fields) - set(values)) == [], f"{node} declares what params/{NODE_CONFIGS[node][0]} leaves out"
    for name, value in values.items():
        cls, default = fields[name]
        if isinstance(default, tuple):
            value = tuple(value)
        same = (value == default or (isinstance(default, float) and isinstance(value, (int, float))
                                     and abs(value - default) < 1e-9)
                or (isinstance(default, tuple) and all(a == b or (a != a and b != b) for a, b in zip(value, default))))
        assert same, f"{node}.{name}: params/ says {value!r}, {cls} says {default!r}"


def test_the_benchmark_reads_the_graphs_rates_and_limits_from_params(tmp_path):
    from glocdiff_ros.benchmark.episode import EvalConfig

    assert EvalConfig.from_params(PARAMS) == EvalConfig()          # the defaults are params/'s
    for f in PARAMS.glob("*.yaml"):
        (tmp_path / f.name).write_text(f.read_text())
    doc = yaml.safe_load((tmp_path / "controller.yaml").read_text())
    doc["controller_node"]["ros__parameters"]["controller_frequency"] = 40.0
    doc["controller_node"]["ros__parameters"]["recovery_angular_speed"] = 0.5
    (tmp_path / "controller.yaml").write_text(yaml.safe_dump(doc))
    cfg = EvalConfig.from_params(tmp_path)
    assert cfg.controller_frequency == 40.0 and cfg.recovery.angular_speed == 0.5


def test_a_params_file_without_the_node_is_a_named_error(tmp_path):
    (tmp_path / "navigator.yaml").write_text("other_node: {ros__parameters: {a: 1}}\n")
    with pytest.raises(GlocDiffError, match="no navigator_node: ros__parameters"):
        read_params("navigator_node", tmp_path)
    with pytest.raises(GlocDiffError, match="cannot read"):
        read_params("planner_node", tmp_path)
    (tmp_path / "planner.yaml").write_text("planner_node: [unclosed\n")
    with pytest.raises(GlocDiffError, match="not valid YAML"):
        read_params("planner_node", tmp_path)


def test_config_from_takes_prefixed_fields_and_keeps_other_defaults():
    from glocdiff_ros.core.guidance import GuidanceConfig

    g = config_from(GuidanceConfig, {"guidance.horizon": 16, "horizon": 99, "robot_radius": 1.0}, "guidance.")
    assert g.horizon == 16 and g.spacing == GuidanceConfig().spacing


def test_a_lease_shorter_than_the_publishers_offer_is_refused_by_name():
    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.ros.qos import check_lease
    check_lease("controller_node", "navigator_lease", 0.0)      # not watched
    check_lease("controller_node", "navigator_lease", 0.3)
    with pytest.raises(GlocDiffError, match="navigator_lease 0.1 s is shorter than the 0.2 s"):
        check_lease("controller_node", "navigator_lease", 0.1)


def test_params_with_writes_overrides_into_a_copy_and_names_what_it_refuses(tmp_path):
    given = {"controller_node": {"max_linear": 0.3}, "sim_agv_node": {"odom_contact_slip": 1}}
    out = params_with(given, tmp_path / "set", PARAMS)
    assert given["sim_agv_node"]["odom_contact_slip"] == 1                        # the caller's dict as it was
    assert read_params("controller_node", out)["max_linear"] == 0.3
    slip = read_params("sim_agv_node", out)["odom_contact_slip"]
    assert slip == 1.0 and isinstance(slip, float)                               # as the file's type
    assert read_params("policy_node", out) == read_params("policy_node", PARAMS)     # the rest as they are
    assert read_params("controller_node", PARAMS)["max_linear"] != 0.3                # params/ untouched
    with pytest.raises(GlocDiffError, match="controller_node has no parameter 'max_speed'"):
        params_with({"controller_node": {"max_speed": 0.3}}, tmp_path / "bad", PARAMS)
    with pytest.raises(GlocDiffError, match=r"policy_node.num_samples takes a value of the type of 8 .*got 'many'"):
        params_with({"policy_node": {"num_samples": "many"}}, tmp_path / "bad", PARAMS)
    with pytest.raises(GlocDiffError, match="--set: unknown node 'pilot_node'"):
        params_with({"pilot_node": {"x": 1}}, tmp_path / "bad", PARAMS)
