"""Tests of dualmotor_cli.config with small test-local dataclasses."""

from __future__ import annotations

import dataclasses
import math
import pickle
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from dualmotor_cli import config as C
from dualmotor_cli.config import ConfigError, yamlio


@dataclass(frozen=True)
class Inner:
    k_n_m: float = field(default=1.0, metadata={"unit": "N/m", "doc": "stiffness", "gt": 0})
    n_teeth: int = field(default=20, metadata={"min": 1})


@dataclass(frozen=True)
class Rack:
    gap_motor1_um: float = field(default=10.0, metadata={"unit": "um", "doc": "gap of motor 1", "gt": 0})
    gap_motor2_um: float = field(default=12.0, metadata={"unit": "um", "min": 0, "max": 100})
    ratio: float = field(default=0.5, metadata={"min": 0, "lt": 1})
    substeps: int = field(default=10, metadata={"min": 1})
    enabled: bool = True
    mode: Literal["fast", "exact"] = "fast"
    flavour: str = field(default="a", metadata={"choices": ("a", "b")})
    offset_mm: float | None = None
    gains: tuple[float, ...] = (1.0, 2.0)
    xyz_m: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata={"min": -1.0})
    inner: Inner = field(default_factory=Inner)
    nan_ok: float = field(default=0.0, metadata={"finite": False})
    preset: str | None = None


@dataclass(frozen=True)
class Sim:
    duration_s: float = field(default=1.0, metadata={"gt": 0})
    seed: int = 0


@dataclass(frozen=True)
class Required:
    must: float


@dataclass(frozen=True)
class Checked:
    lo: float = 0.0
    hi: float = 1.0

    def __post_init__(self):
        if self.lo >= self.hi:
            raise ValueError(f"lo ({self.lo}) must be below hi ({self.hi})")


SCHEMA = {"rack": Rack, "simulation": Sim}


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def rack(data, prov=None):
    return C.validate_section(data, Rack, prefix="rack", provenance=prov)


# ----------------------------------------------------------------------------------------------- errors


def test_config_error_is_one_line_and_names_source_and_key():
    e = ConfigError("must be > 0,\n got -3.0", key="rack.gap_motor1_um", source="experiments/rack.yaml")
    assert str(e) == "experiments/rack.yaml: rack.gap_motor1_um: must be > 0, got -3.0"
    assert "\n" not in str(e)
    assert (e.key, e.source) == ("rack.gap_motor1_um", "experiments/rack.yaml")
    assert str(ConfigError("boom")) == "boom"
    e2 = pickle.loads(pickle.dumps(e))
    assert (e2.key, e2.source, e2.message) == (e.key, e.source, e.message)


def test_example_message_from_file(tmp_path):
    f = write(tmp_path, "rack.yaml", "rack:\n  gap_motor1_um: -3\n")
    cfg, prov = C.compose([f], [])
    with pytest.raises(ConfigError) as ei:
        C.validate(cfg, SCHEMA, prov)
    assert str(ei.value) == f"{f}: rack.gap_motor1_um: must be > 0, got -3.0"
    assert ei.value.key == "rack.gap_motor1_um" and ei.value.source == str(f)


def test_unknown_key_named_with_file_and_suggestion(tmp_path):
    f = write(tmp_path, "rack.yaml", "rack:\n  gap_motr1_um: 3\n")
    cfg, prov = C.compose([f])
    with pytest.raises(ConfigError) as ei:
        C.validate(cfg, SCHEMA, prov)
    msg = str(ei.value)
    assert msg.startswith(f"{f}: rack.gap_motr1_um: unknown key 'gap_motr1_um'")
    assert "did you mean 'gap_motor1_um'" in msg
    assert "\n" not in msg


def test_unknown_section(tmp_path):
    f = write(tmp_path, "a.yaml", "rakc:\n  gap_motor1_um: 3\n")
    cfg, prov = C.compose([f])
    with pytest.raises(ConfigError, match=r"rakc: unknown section 'rakc' \(did you mean 'rack'\?\)") as ei:
        C.validate(cfg, SCHEMA, prov)
    assert ei.value.source == str(f)


def test_unknown_nested_key_prefix():
    with pytest.raises(ConfigError) as ei:
        rack({"inner": {"k_nm": 2.0}})
    assert ei.value.key == "rack.inner.k_nm"
    assert "did you mean 'k_n_m'" in str(ei.value)


@pytest.mark.parametrize(
    ("value", "expected"),
    [("1e-4", 1e-4), ("2.5E+3", 2500.0), (3, 3.0), (2.5, 2.5), (".5", 0.5), (" 1e-4 ", 1e-4)],
)
def test_float_field_accepts_numbers_and_numeric_strings(value, expected):
    r = rack({"gap_motor1_um": value})
    assert r.gap_motor1_um == expected and type(r.gap_motor1_um) is float


def test_yaml_1e_minus_4_is_string_and_accepted(tmp_path):
    f = write(tmp_path, "a.yaml", "rack:\n  gap_motor1_um: 1e-4\n")
    raw = C.load_yaml(f)
    assert raw["rack"]["gap_motor1_um"] == "1e-4"  # the PyYAML quirk being handled
    cfg, prov = C.compose([f])
    out = C.validate(cfg, SCHEMA, prov)
    assert out["rack"].gap_motor1_um == 1e-4


@pytest.mark.parametrize("value", ["abc", "1e", "inf", "nan", "1.0.0", "", [1.0], {"a": 1}, None])
def test_float_field_rejects_non_numbers(value):
    with pytest.raises(ConfigError, match=r"rack\.gap_motor1_um: expected float"):
        rack({"gap_motor1_um": value})


@pytest.mark.parametrize("value", [True, False])
def test_bool_rejected_for_numbers(value):
    with pytest.raises(ConfigError, match="expected float, got bool"):
        rack({"gap_motor1_um": value})
    with pytest.raises(ConfigError, match="expected int, got bool"):
        rack({"substeps": value})


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_nonfinite_rejected_by_default_but_allowed_with_metadata(value):
    with pytest.raises(ConfigError, match="must be finite"):
        rack({"gap_motor2_um": value})
    got = rack({"nan_ok": value}).nan_ok
    assert (math.isnan(got) and math.isnan(value)) or got == value


def test_int_field():
    assert rack({"substeps": 20.0}).substeps == 20
    assert type(rack({"substeps": 20.0}).substeps) is int
    assert rack({"substeps": "30"}).substeps == 30
    assert rack({"substeps": "1e2"}).substeps == 100
    for bad in (20.5, "abc", "2.5", float("inf")):
        with pytest.raises(ConfigError, match=r"rack\.substeps: expected int"):
            rack({"substeps": bad})


def test_bool_and_str_fields_are_strict():
    assert rack({"enabled": False}).enabled is False
    with pytest.raises(ConfigError, match="expected bool"):
        rack({"enabled": 1})
    with pytest.raises(ConfigError, match="expected str, got bool True"):
        rack({"flavour": True})  # e.g. an unquoted `yes`


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"gap_motor1_um": 0}, "must be > 0, got 0.0"),
        ({"gap_motor2_um": -0.1}, "must be >= 0, got -0.1"),
        ({"gap_motor2_um": 100.5}, "must be <= 100, got 100.5"),
        ({"ratio": 1.0}, "must be < 1, got 1.0"),
        ({"substeps": 0}, "must be >= 1, got 0"),
        ({"inner": {"k_n_m": -1}}, "must be > 0, got -1.0"),
    ],
)
def test_bounds(data, message):
    with pytest.raises(ConfigError) as ei:
        rack(data)
    assert ei.value.message == message


def test_bounds_inclusive_edges_accepted():
    r = rack({"gap_motor2_um": 0, "ratio": 0, "substeps": 1})
    assert (r.gap_motor2_um, r.ratio, r.substeps) == (0.0, 0.0, 1)
    assert rack({"gap_motor2_um": 100}).gap_motor2_um == 100.0


def test_choices_and_literal():
    assert rack({"flavour": "b", "mode": "exact"}).mode == "exact"
    with pytest.raises(ConfigError, match=r"rack\.flavour: must be one of 'a', 'b', got 'c'"):
        rack({"flavour": "c"})
    with pytest.raises(ConfigError, match=r"rack\.mode: must be one of 'fast', 'exact', got 'slow'"):
        rack({"mode": "slow"})


def test_optional():
    assert rack({"offset_mm": None}).offset_mm is None
    assert rack({"offset_mm": "1e-3"}).offset_mm == 1e-3
    with pytest.raises(ConfigError, match="expected float"):
        rack({"offset_mm": "x"})


def test_tuples():
    r = rack({"gains": [1, "2e0", 3.5], "xyz_m": [0, 0.5, "1e-1"]})
    assert r.gains == (1.0, 2.0, 3.5) and all(type(g) is float for g in r.gains)
    assert r.xyz_m == (0.0, 0.5, 0.1)
    assert rack({"gains": []}).gains == ()
    with pytest.raises(ConfigError, match=r"rack\.xyz_m: expected a list of 3 values .*got 2"):
        rack({"xyz_m": [0.0, 0.0]})
    with pytest.raises(ConfigError, match=r"rack\.xyz_m\[1\]: expected float, got str 'abc'"):
        rack({"xyz_m": [0.0, "abc", 0.0]})
    with pytest.raises(ConfigError, match=r"rack\.xyz_m\[2\]: must be >= -1.0, got -2.0"):
        rack({"xyz_m": [0.0, 0.0, -2.0]})
    with pytest.raises(ConfigError, match=r"rack\.gains: expected a list"):
        rack({"gains": 1.0})


def test_nested_dataclass_and_defaults():
    r = rack({"inner": {"n_teeth": 30}})
    assert r.inner == Inner(n_teeth=30)
    assert rack(None) == Rack()
    assert rack({}) == Rack()
    assert rack({"inner": None}).inner == Inner()
    with pytest.raises(ConfigError, match=r"rack\.inner: expected a mapping"):
        rack({"inner": 3})


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=lambda: Inner(k_n_m=7.0, n_teeth=3))


def test_nested_missing_keys_take_the_parent_default_instance():
    assert C.validate_section({"inner": {"n_teeth": 9}}, Outer).inner == Inner(k_n_m=7.0, n_teeth=9)
    assert C.validate_section({"inner": None}, Outer) == Outer()
    base = Outer(inner=Inner(k_n_m=2.0))
    assert C.validate_section({"inner": {"n_teeth": 4}}, Outer, defaults=base).inner == Inner(2.0, 4)
    assert [(r.key, r.default) for r in C.field_docs(Outer)] == [("inner.k_n_m", 7.0), ("inner.n_teeth", 3)]


def test_missing_required_key_and_post_init():
    with pytest.raises(ConfigError, match=r"sec\.must: missing required key"):
        C.validate_section({}, Required, prefix="sec")
    with pytest.raises(ConfigError, match=r"^lim: invalid Checked: lo \(2.0\) must be below hi"):
        C.validate_section({"lo": 2}, Checked, prefix="lim")


def test_section_not_a_mapping(tmp_path):
    f = write(tmp_path, "a.yaml", "rack: [1, 2]\n")
    cfg, prov = C.compose([f])
    with pytest.raises(ConfigError, match=r"rack: expected a mapping") as ei:
        C.validate(cfg, SCHEMA, prov)
    assert ei.value.source == str(f)


def test_validate_defaults_and_callable_section():
    def strategy(data, prefix, provenance):
        name = data.get("name", "sim")
        params = {k: v for k, v in data.items() if k != "name"}
        return name, C.validate_section(params, Sim, prefix=prefix, provenance=provenance)

    out = C.validate({"strategy": {"name": "x", "seed": 3}}, {**SCHEMA, "strategy": strategy})
    assert list(out) == ["rack", "simulation", "strategy"]
    assert out["rack"] == Rack() and out["simulation"] == Sim()
    assert out["strategy"] == ("x", Sim(seed=3))
    assert C.validate(None, {"strategy": strategy})["strategy"] == ("sim", Sim())
    with pytest.raises(ConfigError, match=r"strategy\.sed: unknown key"):
        C.validate({"strategy": {"sed": 3}}, {"strategy": strategy})


# ----------------------------------------------------------------------------------------------- loading


def test_load_yaml_errors(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError, match="file not found") as ei:
        C.load_yaml(missing)
    assert ei.value.source == str(missing)

    bad = write(tmp_path, "bad.yaml", "rack:\n  a: 1\n  b: [1, 2\n")
    with pytest.raises(ConfigError) as ei:
        C.load_yaml(bad)
    assert ei.value.source == str(bad)
    assert "line " in str(ei.value) and "\n" not in str(ei.value)

    top = write(tmp_path, "top.yaml", "- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        C.load_yaml(top)

    dup = write(tmp_path, "dup.yaml", "rack:\n  a: 1\n  a: 2\n")
    with pytest.raises(ConfigError, match=r"line 3.*duplicate key 'a' \(first at line 2\)"):
        C.load_yaml(dup)

    assert C.load_yaml(write(tmp_path, "empty.yaml", "")) == {}

    # a stray tab is named (the message of the pure-Python parser, which reads a file again after an error)
    tab = write(tmp_path, "tab.yaml", "rack:\n\ta: 1\n")
    with pytest.raises(ConfigError, match=r"line 2, column 1: found character '\\t'"):
        C.load_yaml(tab)


def test_libyaml_and_the_pure_python_loader_read_every_shipped_file_alike():
    """The fast (libyaml) loader must not change a value: YAML 1.1 resolution (1e-4 is a string) is the same."""
    root = Path(__file__).resolve().parents[2]
    files = [*root.glob("experiments/**/*.yaml"), *root.glob("dualmotor_cli/reference/*.yaml")]
    assert len(files) > 10
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert yaml.load(text, Loader=yamlio._FastUniqueKeyLoader) == yaml.load(text, Loader=yamlio._UniqueKeyLoader), f
    assert yaml.load("x: 1e-4", Loader=yamlio._FastUniqueKeyLoader) == {"x": "1e-4"}


def test_deep_merge_is_pure():
    base = {"a": {"x": 1, "y": [1, 2]}, "b": 1}
    over = {"a": {"y": [3], "z": {"q": 1}}, "c": 2}
    base_copy = yaml.safe_load(yaml.safe_dump(base))
    over_copy = yaml.safe_load(yaml.safe_dump(over))
    out = C.deep_merge(base, over)
    assert out == {"a": {"x": 1, "y": [3], "z": {"q": 1}}, "b": 1, "c": 2}
    assert base == base_copy and over == over_copy
    out["a"]["z"]["q"] = 99
    assert over["a"]["z"]["q"] == 1
    assert C.deep_merge({"a": {"x": 1}}, {"a": 5}) == {"a": 5}
    assert C.deep_merge({"a": 5}, {"a": {"x": 1}}) == {"a": {"x": 1}}


def test_parse_set():
    assert C.parse_set("a.b.c=3") == (["a", "b", "c"], 3)
    assert C.parse_set("a=1e-4") == (["a"], "1e-4")
    assert C.parse_set("a=[1, 2]") == (["a"], [1, 2])
    assert C.parse_set("a=true") == (["a"], True)
    assert C.parse_set("a=x=y") == (["a"], "x=y")
    assert C.parse_set("a=") == (["a"], None)
    for bad in ("abc", "=3", "a..b=1", ".a=1", "a.=1"):
        with pytest.raises(ConfigError) as ei:
            C.parse_set(bad)
        assert "--set" in str(ei.value)
    with pytest.raises(ConfigError, match="cannot parse value"):
        C.parse_set("a=[1, 2")


def test_apply_sets_creates_and_replaces():
    cfg = {"rack": {"inner": {"k_n_m": 1.0}, "gains": [1, 2]}}
    prov: dict = {}
    out = C.apply_sets(cfg, ["rack.inner.n_teeth=5", "sim.seed=3", "rack.gains=[4]"], prov)
    assert out == {"rack": {"inner": {"k_n_m": 1.0, "n_teeth": 5}, "gains": [4]}, "sim": {"seed": 3}}
    assert cfg == {"rack": {"inner": {"k_n_m": 1.0}, "gains": [1, 2]}}
    assert prov["rack.inner.n_teeth"] == "--set rack.inner.n_teeth=5"
    assert prov["sim.seed"] == "--set sim.seed=3"
    with pytest.raises(ConfigError, match=r"--set rack.gains.x=1: rack.gains.x: cannot set .*not a mapping"):
        C.apply_sets(out, ["rack.gains.x=1"])
    assert C.apply_sets({"a": None}, ["a.b=1"]) == {"a": {"b": 1}}


def test_provenance_picks_last_file(tmp_path):
    a = write(tmp_path, "a.yaml", "rack:\n  gap_motor1_um: 5\n  substeps: 0\n")
    b = write(tmp_path, "b.yaml", "rack:\n  gap_motor1_um: -1\n")
    cfg, prov = C.compose([a, b])
    assert cfg == {"rack": {"gap_motor1_um": -1, "substeps": 0}}
    assert prov["rack.gap_motor1_um"] == str(b)
    assert prov["rack.substeps"] == str(a)
    with pytest.raises(ConfigError) as ei:
        C.validate_section(cfg["rack"], Rack, prefix="rack", provenance=prov)
    assert ei.value.source == str(b) and ei.value.key == "rack.gap_motor1_um"
    # the other bad key is attributed to the other file
    cfg["rack"]["gap_motor1_um"] = 1
    with pytest.raises(ConfigError) as ei:
        C.validate_section(cfg["rack"], Rack, prefix="rack", provenance=prov)
    assert ei.value.source == str(a) and ei.value.key == "rack.substeps"


def test_provenance_replacement_drops_stale_descendants(tmp_path):
    a = write(tmp_path, "a.yaml", "rack:\n  inner:\n    k_n_m: 2\n")
    b = write(tmp_path, "b.yaml", "rack:\n  inner: 3\n")
    cfg, prov = C.compose([a, b])
    assert "rack.inner.k_n_m" not in prov and prov["rack.inner"] == str(b)
    with pytest.raises(ConfigError) as ei:
        C.validate(cfg, SCHEMA, prov)
    assert ei.value.source == str(b)


def test_set_on_nested_key_wins_and_errors_mention_set(tmp_path):
    a = write(tmp_path, "a.yaml", "rack:\n  inner:\n    k_n_m: 2\n")
    cfg, prov = C.compose([a], ["rack.inner.k_n_m=4.5"])
    assert C.validate(cfg, SCHEMA, prov)["rack"].inner.k_n_m == 4.5
    cfg, prov = C.compose([a], ["rack.inner.k_n_m=-1"])
    with pytest.raises(ConfigError) as ei:
        C.validate(cfg, SCHEMA, prov)
    assert str(ei.value) == "--set rack.inner.k_n_m=-1: rack.inner.k_n_m: must be > 0, got -1.0"
    cfg, prov = C.compose([a], ["rack.inner.k_n_m=1e-4"])
    assert C.validate(cfg, SCHEMA, prov)["rack"].inner.k_n_m == 1e-4


# ----------------------------------------------------------------------------------------------- presets

PRESETS = {
    "small": {"gap_motor1_um": 1.0, "inner": {"k_n_m": 5.0, "n_teeth": 7}},
    "big": {"gap_motor1_um": 50},
}


def test_apply_preset():
    prov: dict = {"rack.preset": "f.yaml", "rack.inner.n_teeth": "f.yaml"}
    data = {"preset": "small", "inner": {"n_teeth": 9}}
    out = C.apply_preset(data, PRESETS, prefix="rack", provenance=prov)
    assert out == {"gap_motor1_um": 1.0, "inner": {"k_n_m": 5.0, "n_teeth": 9}, "preset": "small"}
    assert data == {"preset": "small", "inner": {"n_teeth": 9}}
    assert prov["rack.gap_motor1_um"] == "preset small" and prov["rack.inner.k_n_m"] == "preset small"
    assert prov["rack.inner.n_teeth"] == "f.yaml"
    r = rack(out)
    assert r.preset == "small" and r.inner == Inner(k_n_m=5.0, n_teeth=9)
    assert C.apply_preset({"gap_motor1_um": 2}, PRESETS) == {"gap_motor1_um": 2}
    # the resolved data re-applies to the same thing
    assert rack(C.apply_preset(C.to_plain(r), PRESETS)) == r


def test_apply_preset_unknown_name():
    with pytest.raises(ConfigError) as ei:
        C.apply_preset({"preset": "huge"}, PRESETS, prefix="rack", provenance={"rack": "x.yaml"})
    assert str(ei.value) == "x.yaml: rack.preset: unknown preset 'huge'; valid presets: 'small', 'big'"


# ----------------------------------------------------------------------------------------------- output


def test_dump_writes_floats_that_read_back_as_floats():
    text = C.dump_yaml({"a": 1e-10, "b": 1e20, "c": 0.1, "d": [1e-10, 2.0], "e": "1e-4", "f": "yes", "g": None})
    back = yaml.safe_load(text)
    assert back == {"a": 1e-10, "b": 1e20, "c": 0.1, "d": [1e-10, 2.0], "e": "1e-4", "f": "yes", "g": None}
    assert "1.0e-10" in text
    assert list(back) == list("abcdefg")


@pytest.mark.parametrize("experiment", ["step", "weight", "limit-cycle", "stiffness"])
def test_libyamls_emitter_writes_the_same_text_as_pythons(experiment):
    """dump_yaml emits with libyaml where it exists; its text must be the pure-Python emitter's, byte for byte."""
    from dualmotor_cli import run as runner

    class PyDumper(yaml.SafeDumper):
        def ignore_aliases(self, data):
            return True

    reps = ((float, yamlio._represent_float), (list, yamlio._represent_list), (tuple, yamlio._represent_list))
    for kind, rep in reps:
        PyDumper.add_representer(kind, rep)
    plain = C.to_plain(runner.resolve(experiment, sets=["rack.gap_motor1_um=1e-3", "scenario.force_n=-1e20"]).plain())
    kw = {"sort_keys": False, "default_flow_style": False, "allow_unicode": False, "width": 110}
    assert C.dump_yaml(plain) == yaml.dump(plain, Dumper=PyDumper, **kw)


@settings(max_examples=300)
@given(st.floats(allow_nan=False))
def test_float_dump_round_trip(x):
    back = yaml.safe_load(C.dump_yaml({"x": x}))["x"]
    assert type(back) is float and back == x and math.copysign(1, back) == math.copysign(1, x)


def test_to_plain():
    r = Rack(gains=(1.0, 3.0))
    plain = C.to_plain(r)
    assert plain["gains"] == [1.0, 3.0] and plain["inner"] == {"k_n_m": 1.0, "n_teeth": 20}
    assert list(plain) == [f.name for f in dataclasses.fields(Rack)]
    assert C.to_plain({"rack": r, "simulation": Sim()})["simulation"] == {"duration_s": 1.0, "seed": 0}


finite = st.floats(allow_nan=False, allow_infinity=False)
racks = st.builds(
    Rack,
    gap_motor1_um=st.floats(min_value=1e-12, max_value=1e12),
    gap_motor2_um=st.floats(min_value=0, max_value=100),
    ratio=st.floats(min_value=0, max_value=1, exclude_max=True),
    substeps=st.integers(min_value=1, max_value=10**12),
    enabled=st.booleans(),
    mode=st.sampled_from(["fast", "exact"]),
    flavour=st.sampled_from(["a", "b"]),
    offset_mm=st.none() | finite,
    gains=st.lists(finite, max_size=4).map(tuple),
    xyz_m=st.tuples(*[st.floats(min_value=-1, max_value=1e300)] * 3),
    inner=st.builds(Inner, k_n_m=st.floats(min_value=1e-300, max_value=1e300), n_teeth=st.integers(1, 500)),
    nan_ok=finite,
    preset=st.none() | st.text(max_size=8),
)


@pytest.mark.slow
@settings(max_examples=150)
@given(r=racks, s=st.builds(Sim, duration_s=st.floats(min_value=1e-9, max_value=1e9), seed=st.integers(0, 2**63)))
def test_round_trip_dump_load_validate(r, s, tmp_path_factory):
    resolved = {"rack": r, "simulation": s}
    text = C.dump_yaml(C.to_plain(resolved))
    path = tmp_path_factory.mktemp("rt") / "resolved.yaml"
    path.write_text(text)
    cfg, prov = C.compose([path])
    assert C.validate(cfg, SCHEMA, prov) == resolved
    assert C.config_hash(C.to_plain(C.validate(cfg, SCHEMA, prov))) == C.config_hash(C.to_plain(resolved))


def test_config_hash():
    a = {"rack": {"x": 1.0, "y": [1, 2]}, "sim": {"seed": 1}}
    b = {"sim": {"seed": 1}, "rack": {"y": [1, 2], "x": 1.0}}
    h = C.config_hash(a)
    assert len(h) == 10 and all(c in "0123456789abcdef" for c in h)
    assert h == C.config_hash(b)
    assert h != C.config_hash({"rack": {"x": 1.0000000001, "y": [1, 2]}, "sim": {"seed": 1}})
    assert h != C.config_hash({"rack": {"x": 1.0, "y": [2, 1]}, "sim": {"seed": 1}})
    assert C.config_hash(Rack()) == C.config_hash(C.to_plain(Rack()))


def test_field_docs():
    rows = C.field_docs(Rack, prefix="rack")
    by_key = {r.key: r for r in rows}
    assert by_key["rack.gap_motor1_um"] == ("rack.gap_motor1_um", "float", 10.0, "um", "gap of motor 1")
    assert by_key["rack.inner.k_n_m"] == ("rack.inner.k_n_m", "float", 1.0, "N/m", "stiffness")
    assert "rack.inner" not in by_key
    assert by_key["rack.offset_mm"].type == "float | None"
    assert by_key["rack.gains"].type == "tuple[float, ...]"
    assert by_key["rack.mode"].type == "'fast' | 'exact'"
    assert C.field_docs(Required)[0].default is dataclasses.MISSING
    assert [r.key for r in C.field_docs(Sim)] == ["duration_s", "seed"]


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"gap_motor1_um": np.float64(-3.5)}, "got -3.5"),
        ({"substeps": np.float64(1.953727e-05)}, "got float 1.953727e-05"),
        ({"mode": np.str_("slow")}, "got 'slow'"),
        ({"gains": np.array([1.0, "x"], dtype=object)}, "'x'"),
    ],
)
def test_numpy_values_print_as_plain_numbers_in_messages(data, needle):
    with pytest.raises(ConfigError) as exc:
        rack(data)
    assert needle in str(exc.value) and "np." not in str(exc.value)


def test_tunable_ranges_must_lie_inside_the_parameters_valid_values():
    """config.validate_tunable: the one check of a strategy section's `tunable:` mapping."""
    from dualmotor_cli.config import ConfigError, validate_tunable

    @dataclass(frozen=True)
    class P:
        a: float = field(default=1.0, metadata={"min": 0, "max": 2})
        b: float | None = field(default=None, metadata={"gt": 0})
        name: str = field(default="x", metadata={})

    assert validate_tunable({"a": [0, 2], "b": [0.1, 5]}, P, prefix="t") == {"a": (0.0, 2.0), "b": (0.1, 5.0)}
    assert validate_tunable(None, P) == {}
    for data, needle in (
        ({"a": [0, 3]}, "t.a[1]: must be <= 2"),
        ({"b": [0, 1]}, "t.b[0]: must be > 0"),
        ({"a": [1, 1]}, "low < high"),
        ({"a": 1}, "expected a range"),
        ({"name": [0, 1]}, "only float parameters"),
        ({"c": [0, 1]}, "unknown key 'c'"),
    ):
        with pytest.raises(ConfigError) as info:
            validate_tunable(data, P, prefix="t")
        assert needle in str(info.value), str(info.value)


def test_a_file_read_twice_gives_independent_copies_and_a_rewrite_is_seen_at_once(tmp_path):
    """load_yaml parses each text once: what it hands out shares nothing, and a same-size rewrite within the
    file system's timestamp granularity still reads the new text."""
    f = tmp_path / "c.yaml"
    f.write_text("rack:\n  gap_um: 3.0\n  list: [1, 2]\n")
    first = yamlio.load_yaml(f)
    first["rack"]["gap_um"] = 99.0
    first["rack"]["list"].append(3)
    assert yamlio.load_yaml(f) == {"rack": {"gap_um": 3.0, "list": [1, 2]}}
    f.write_text("rack:\n  gap_um: 4.0\n  list: [1, 2]\n")  # same size, immediately after
    assert yamlio.load_yaml(f)["rack"]["gap_um"] == 4.0


def test_a_set_value_parsed_twice_gives_independent_copies():
    _, first = yamlio.parse_set("a.b=[1, {c: 2}]")
    first.append(9)
    first[1]["c"] = 7
    assert yamlio.parse_set("a.b=[1, {c: 2}]") == (["a", "b"], [1, {"c": 2}])
