from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import pytest
import yaml

from slam.config import ConfigDeprecation, SlamConfig, load_config, write_config
from slam.errors import SlamError

DEFAULT_YAML = Path(__file__).resolve().parents[3] / "configs" / "default.yaml"
MOST_USER_KEYS = 26  # what a newcomer reads in configs/default.yaml


def test_defaults_file_and_overrides_layer(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text(
        "input:\n  scan_topic: /a\n  stamp_marks: end\nodometry:\n  advanced: {refine_voxel: 0.3}\n"
    )
    cfg = load_config(
        f, input={"scan_topic": "/b", "imu_topic": None}, odometry={"advanced": {"threads": 2}}
    )
    assert (cfg.input.scan_topic, cfg.input.stamp_marks, cfg.input.imu_topic) == ("/b", "end", None)
    assert (cfg.odometry.advanced.refine_voxel, cfg.odometry.advanced.threads) == (0.3, 2)
    assert load_config().input.advanced.reorder_window == 1.0


@pytest.mark.parametrize(
    "text,match",
    [
        ("inptu: {}\n", "inptu: unknown key"),
        ("input:\n  stamp_marks: middle\n", "input.stamp_marks"),
        ("input:\n  time_field: {name: t}\n", "input.time_field.scale"),
        ("odometry:\n  advanced: {refine_vox: 1}\n", "odometry.advanced.refine_vox: unknown key"),
        ("odometry:\n  refine_vox: 1\n", "odometry.refine_vox: unknown key"),
        ("odometry:\n  advanced: {refine_voxel: 0}\n", "odometry.advanced.refine_voxel"),
        ("- a\n", "must be a mapping"),
        ("input: [\n", "not valid YAML"),
        (
            "imu: {gravity_window: 2}\n",
            "imu: gravity_window was removed: input.advanced.gravity_window",
        ),
    ],
)
def test_bad_config_is_named(tmp_path: Path, text: str, match: str) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(SlamError, match=match):
        load_config(f)


def test_old_top_level_names_work_with_a_warning_naming_the_new_key(tmp_path: Path) -> None:
    old, new = tmp_path / "old.yaml", tmp_path / "new.yaml"
    old.write_text("odometry:\n  max_range: 60\n  refine_voxel: 0.3\nsubmaps: {distance: 5}\n")
    new.write_text("odometry:\n  max_range: 60\n  advanced: {refine_voxel: 0.3}\n")
    new.write_text(new.read_text() + "submaps: {advanced: {distance: 5}}\n")
    with pytest.warns(ConfigDeprecation) as caught:
        from_old = load_config(old)
    assert [str(w.message) for w in caught] == [
        "config: odometry.refine_voxel is odometry.advanced.refine_voxel; the old name still works",
        "config: submaps.distance is submaps.advanced.distance; the old name still works",
    ]
    assert from_old == load_config(new)
    assert from_old.odometry.advanced.refine_voxel == 0.3


def test_an_old_name_is_warned_about_once() -> None:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")  # Python's own: once per message
        for _ in range(3):
            SlamConfig.model_validate({"loops": {"gate": 4.0, "max_candidates": 2}})
    assert sorted(str(w.message).split(" is ")[0] for w in caught) == [
        "config: loops.gate",
        "config: loops.max_candidates",
    ]


def test_old_and_new_name_together_is_an_error_naming_both(tmp_path: Path) -> None:
    f = tmp_path / "both.yaml"
    f.write_text("gnss:\n  kernel_width: 3\n  advanced: {kernel_width: 2}\n")
    with pytest.raises(SlamError, match="gnss.kernel_width and gnss.advanced.kernel_width"):
        load_config(f)


def _user_leaves(tree: dict[str, Any], prefix: str = "") -> list[str]:
    """The keys of `tree` outside every `advanced` block that hold a value (not a section)."""
    leaves: list[str] = []
    for key, value in tree.items():
        if key == "advanced":
            continue
        if isinstance(value, dict):
            leaves += _user_leaves(value, f"{prefix}{key}.")
        else:
            leaves.append(prefix + key)
    return leaves


def test_default_yaml_lists_every_user_key_at_its_default_and_no_more_than_26() -> None:
    listed = yaml.safe_load(DEFAULT_YAML.read_text())
    defaults = SlamConfig().model_dump(mode="json")
    user = {
        name: {key: value for key, value in section.items() if key != "advanced"}
        for name, section in defaults.items()
    }
    assert listed == {name: keys for name, keys in user.items() if keys}
    assert len(_user_leaves(listed)) <= MOST_USER_KEYS, _user_leaves(listed)


def test_effective_config_round_trips_in_the_advanced_layout(tmp_path: Path) -> None:
    cfg = load_config(None, input={"gnss_topic": "/fix"}, odometry={"advanced": {"threads": 3}})
    write_config(cfg, tmp_path / "config.yaml")
    written = yaml.safe_load((tmp_path / "config.yaml").read_text())
    assert written["odometry"]["advanced"]["threads"] == 3
    assert "threads" not in written["odometry"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigDeprecation)  # no old name is written
        again = SlamConfig.model_validate(written)
    assert again == cfg


def _documented_keys(page: str) -> dict[str, set[str]]:
    """The keys in each `### section` (or `### section.advanced`) table of the page."""
    keys: dict[str, set[str]] = {}
    heading = ""
    for line in page.splitlines():
        if line.startswith("### "):
            heading = line.removeprefix("### ").split(":")[0]
        elif line.startswith("| `") and heading:
            keys.setdefault(heading, set()).add(line.split("`")[1])
    return keys


def test_configuration_page_documents_every_key_in_its_section() -> None:
    page = (DEFAULT_YAML.parents[1] / "docs" / "configuration.md").read_text()
    expected: dict[str, set[str]] = {}
    for name, section in SlamConfig().model_dump().items():
        user = set(section) - {"advanced"}
        if user:
            expected[name] = user
        expected[f"{name}.advanced"] = set(section["advanced"])
    assert _documented_keys(page) == expected
