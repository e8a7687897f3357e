from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from slam.config import SlamConfig, load_config, write_config
from slam.errors import SlamError


def test_defaults_file_and_overrides_layer(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("input:\n  scan_topic: /a\n  stamp_marks: end\n")
    cfg = load_config(f, input={"scan_topic": "/b", "imu_topic": None})
    assert (cfg.input.scan_topic, cfg.input.stamp_marks, cfg.input.imu_topic) == ("/b", "end", None)
    assert load_config().input.reorder_window == 1.0


@pytest.mark.parametrize(
    "text,match",
    [
        ("inptu: {}\n", "inptu: unknown key"),
        ("input:\n  stamp_marks: middle\n", "input.stamp_marks"),
        ("input:\n  time_field: {name: t}\n", "input.time_field.scale"),
        ("- a\n", "must be a mapping"),
        ("input: [\n", "not valid YAML"),
        ("imu: {gravity_window: 2}\n", "imu: gravity_window was removed: input.gravity_window"),
    ],
)
def test_bad_config_is_named(tmp_path: Path, text: str, match: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(SlamError, match=match):
        load_config(f)


def test_effective_config_round_trips(tmp_path: Path) -> None:
    cfg = load_config(None, input={"gnss_topic": "/fix"})
    write_config(cfg, tmp_path / "config.yaml")
    again = SlamConfig.model_validate(yaml.safe_load((tmp_path / "config.yaml").read_text()))
    assert again == cfg
