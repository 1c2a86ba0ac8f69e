import sys
import textwrap
from typing import Literal

import pytest
from pydantic import Field

from bctoolkit.core import registry
from bctoolkit.core.config import (
    Plugin,
    PluginConfig,
    StrictModel,
    apply_overrides,
    build,
    dump_yaml,
    load_config,
    parse_overrides,
    write_resolved,
)
from bctoolkit.core.errors import ConfigError, UnknownPluginError


@registry.register("policy", "zz_greedy_test")
class GreedyTest:
    """Test-only policy: always probes the mean."""

    class Config(PluginConfig):
        kind: Literal["zz_greedy_test"] = "zz_greedy_test"
        step: float = Field(0.001, gt=0)
        grid: list[float] = [0.0]

    def __init__(self, cfg, tag=None):
        self.cfg, self.tag = cfg, tag


@registry.register("policy", "zz_lazy_test")
class LazyTest:
    """Test-only policy without options."""

    class Config(PluginConfig):
        kind: Literal["zz_lazy_test"] = "zz_lazy_test"

    def __init__(self, cfg):
        self.cfg = cfg


class Section(StrictModel):
    frames: int = Field(3, ge=0)


class Top(StrictModel):
    seed: int = 0
    vision: Section = Field(default_factory=Section)
    policy: Plugin("policy") = Field(default_factory=lambda: {"kind": "zz_greedy_test"})


def test_unknown_name_lists_valid_and_closest():
    with pytest.raises(UnknownPluginError) as e:
        registry.get("policy", "zz_gredy_test")
    msg = str(e.value)
    assert (
        "zz_greedy_test" in msg and "zz_lazy_test" in msg and "Did you mean 'zz_greedy_test'" in msg
    )
    with pytest.raises(UnknownPluginError, match="valid kinds"):
        registry.get("polcy", "x")


def test_register_description_and_duplicate_guard():
    e = registry.get_entry("policy", "zz_greedy_test")
    assert e.description == "Test-only policy: always probes the mean."
    from bctoolkit.core.errors import BctoolkitError

    class Other:
        pass

    with pytest.raises(BctoolkitError, match="already registered"):
        registry.register("policy", "zz_greedy_test")(Other)


def test_entry_point_discovery_with_fake_distribution(tmp_path, monkeypatch):
    (tmp_path / "fake_bc_plugin.py").write_text(
        textwrap.dedent('''
        from bctoolkit.core import registry
        @registry.register("estimator", "zz_fake_ep")
        class FakeEP:
            """Estimator from a third-party distribution."""
    ''')
    )
    dist = tmp_path / "fake_bc_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-bc-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bctoolkit.plugins]\nfake = fake_bc_plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        registry.load_plugins(force=True)
        e = registry.get_entry("estimator", "zz_fake_ep")
        assert e.source == "fake-bc-plugin"
        assert "zz_fake_ep" in registry.names("estimator")
    finally:
        registry._unregister("estimator", "zz_fake_ep")
        sys.modules.pop("fake_bc_plugin", None)


def test_broken_entry_point_warns_not_crashes(tmp_path, monkeypatch):
    dist = tmp_path / "broken_bc-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-bc\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bctoolkit.plugins]\nbroken = no_such_module_xyz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.warns(UserWarning, match="broken"):
        registry.load_plugins(force=True)


def test_layering_defaults_file_overrides(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("seed: 4\npolicy: {kind: zz_greedy_test, step: 0.002}\n")
    c = load_config(Top)
    assert c.seed == 0 and c.vision.frames == 3 and c.policy.step == 0.001
    c = load_config(Top, p)
    assert c.seed == 4 and c.policy.step == 0.002
    c = load_config(Top, p, ["seed=7", "policy.grid=[0.0, 0.01]", "vision.frames=1"])
    assert (
        c.seed == 7
        and c.policy.grid == [0.0, 0.01]
        and c.vision.frames == 1
        and c.policy.step == 0.002
    )
    assert isinstance(c.policy, GreedyTest.Config)


def test_kind_override_drops_other_plugins_fields(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("policy: {kind: zz_greedy_test, step: 0.002}\n")
    c = load_config(Top, p, ["policy.kind=zz_lazy_test"])
    assert isinstance(c.policy, LazyTest.Config)
    c = load_config(Top, p, ["policy={kind: zz_lazy_test}"])
    assert isinstance(c.policy, LazyTest.Config)


def test_errors_name_field_value_expected(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_config(Top, None, ["vision.frames=-1"])
    assert (
        "vision.frames" in str(e.value)
        and "-1" in str(e.value)
        and "greater than or equal" in str(e.value)
    )
    with pytest.raises(ConfigError, match=r"policy.*unknown policy 'nope'.*valid policy names"):
        load_config(Top, None, ["policy.kind=nope"])
    with pytest.raises(ConfigError, match=r"vision.frmes: unknown key"):
        load_config(Top, None, ["vision.frmes=2"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_overrides(["seed"])
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: [1, 2\n")
    with pytest.raises(ConfigError, match="invalid YAML at line"):
        load_config(Top, bad)
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(Top, tmp_path / "missing.yaml")


def test_overrides_parse_yaml_values():
    ov = parse_overrides(["a.b=[1, 2]", "a.c={k: v}", "d=null", "e=1e-3"])
    d = apply_overrides({"a": {"b": 0}}, ov)
    assert d == {"a": {"b": [1, 2], "c": {"k": "v"}}, "d": None, "e": 1e-3}


def test_build_and_resolved_config_round_trip(tmp_path):
    c = load_config(Top, None, ["policy.step=0.003"])
    obj = build("policy", c.policy, tag="x")
    assert isinstance(obj, GreedyTest) and obj.cfg.step == 0.003 and obj.tag == "x"
    path = write_resolved(c, tmp_path)
    again = load_config(Top, path)
    assert again == c
    assert "step: 0.003" in dump_yaml(c)


def test_build_bad_values_raise_config_error():
    with pytest.raises(
        ConfigError, match=r"invalid policy configuration:\n  step: Input should be greater than 0"
    ):
        build("policy", {"kind": "zz_greedy_test", "step": -1.0})
    with pytest.raises(ConfigError, match="missing 'kind'"):
        build("policy", {"step": 1.0})
