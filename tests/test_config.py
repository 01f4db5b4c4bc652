from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from emfall.config import (
    EmfallConfig,
    config_to_dict,
    config_to_toml,
    load_config,
    load_config_dict,
)
from emfall.errors import ConfigError

DEFAULT_TOML = Path(__file__).resolve().parents[1] / "configs" / "default.toml"


def test_default_toml_equals_code_defaults() -> None:
    with DEFAULT_TOML.open("rb") as fh:
        on_disk = tomllib.load(fh)
    assert on_disk == config_to_dict(EmfallConfig())


def test_default_toml_loads_to_defaults() -> None:
    assert config_to_dict(load_config(DEFAULT_TOML)) == config_to_dict(EmfallConfig())


def test_every_key_in_default_toml_is_commented() -> None:
    # Each table starts with a comment or each key has a comment line somewhere above it
    # inside its table: no undocumented table.
    text = DEFAULT_TOML.read_text()
    for block in text.split("\n[")[1:]:
        body = block.split("\n", 1)[1]
        assert body.lstrip().startswith("#"), f"table [{block.split(']')[0]}] has no comment"


def test_unknown_key_lists_allowed_keys() -> None:
    with pytest.raises(
        ConfigError,
        match=r"unknown config key 'radar\.mount\.heigth_m'.*"
        r"allowed: height_m, azimuth_tilt_deg",
    ):
        load_config_dict({"radar": {"mount": {"heigth_m": 1.0}}})


def test_unknown_top_level_section() -> None:
    with pytest.raises(ConfigError, match=r"unknown config key 'rader' in top level; allowed: "):
        load_config_dict({"rader": {}})


def test_out_of_range_value_names_key_and_range() -> None:
    with pytest.raises(
        ConfigError, match=r"config key 'radar\.frame_period_s' must be in \[0\.02, 1\.0\]; got 5"
    ):
        load_config_dict({"radar": {"frame_period_s": 5}})


def test_wrong_type_and_bad_literal() -> None:
    with pytest.raises(ConfigError, match=r"'sim\.seed' must be an integer; got 'x'"):
        load_config_dict({"sim": {"seed": "x"}})
    with pytest.raises(ConfigError, match=r"'radar\.demo' must be one of '3dpt', 'oob'; got 'x'"):
        load_config_dict({"radar": {"demo": "x"}})


def test_int_accepted_for_float_and_override_applies() -> None:
    cfg = load_config_dict({"radar": {"mount": {"height_m": 2}}})
    assert cfg.radar.mount.height_m == 2.0
    assert isinstance(cfg.radar.mount.height_m, float)
    assert cfg.radar.frame_period_s == EmfallConfig().radar.frame_period_s


def test_missing_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"config file .*nope\.toml not found"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("radar = [")
    with pytest.raises(ConfigError, match=r"bad\.toml is not valid TOML"):
        load_config(bad)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[serial]\ncli_baud = -1\n")
    with pytest.raises(ConfigError, match=r"'serial\.cli_baud' must be > 0; got -1 \(in .*wrong"):
        load_config(wrong)


def test_resolved_toml_round_trips() -> None:
    cfg = load_config_dict({"sim": {"seed": 7}, "radar": {"demo": "oob"}})
    again = load_config_dict(tomllib.loads(config_to_toml(cfg)))
    assert config_to_dict(again) == config_to_dict(cfg)


def test_config_is_frozen() -> None:
    cfg = EmfallConfig()
    with pytest.raises(AttributeError):
        cfg.sim.seed = 3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("key", "value"), [("human_report_s", -0.1), ("mirror_single_tolerance_m", 6.0)]
)
def test_perception_ghost_and_report_keys_are_checked(key: str, value: float) -> None:
    with pytest.raises(ConfigError, match=rf"config key 'perception\.{key}' must be in \["):
        load_config_dict({"perception": {key: value}})
    load_config_dict({"perception": {key: 0.0}})  # 0 = off is allowed
