"""Filters applied in config order, each to what the previous ones kept."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from frontends.base import Filter, subset_scan
from frontends.registry import get_filter
from slam.errors import SlamError
from slam.io.records import Scan

PRESETS = Path(__file__).resolve().parents[1] / "configs" / "filters"


@dataclass
class FilterChain:
    filters: list[Filter]
    seconds: dict[str, float] = field(default_factory=dict)  # total time per filter
    kept: dict[str, int] = field(default_factory=dict)  # points each filter let through
    seen: dict[str, int] = field(default_factory=dict)  # points each filter was given
    scans: int = 0

    def __call__(self, scan: Scan) -> np.ndarray:
        """Mask over `scan`'s points: kept by every filter in turn."""
        keep = np.ones(len(scan), bool)
        survivors = np.arange(len(scan))
        current = scan
        for f in self.filters:
            t0 = time.perf_counter()
            mask = f(current)
            self.seconds[f.name] = self.seconds.get(f.name, 0.0) + time.perf_counter() - t0
            self.seen[f.name] = self.seen.get(f.name, 0) + len(current)
            self.kept[f.name] = self.kept.get(f.name, 0) + int(mask.sum())
            keep[survivors[~mask]] = False
            survivors = survivors[mask]
            current = subset_scan(current, mask)
        self.scans += 1
        return keep

    def config(self) -> list[dict[str, Any]]:
        """Every filter's effective parameters, defaults included: what its output depends on."""
        return [{"name": f.name, **f.config.model_dump(mode="json")} for f in self.filters]

    def report(self) -> list[dict[str, Any]]:
        """Per filter: ms per scan and the fraction of its input it kept."""
        return [
            {
                "filter": f.name,
                "ms_per_scan": 1e3 * self.seconds.get(f.name, 0.0) / max(self.scans, 1),
                "kept_fraction": self.kept.get(f.name, 0) / max(self.seen.get(f.name, 0), 1),
            }
            for f in self.filters
        ]


def chain_spec(config: Path | None) -> list[dict[str, Any]]:
    """The `filters:` list of a preset file: [{name: ..., param: value, ...}, ...]."""
    if config is None:
        return []
    path = Path(config)
    if not path.exists() and (PRESETS / f"{config}.yaml").exists():
        path = PRESETS / f"{config}.yaml"
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except FileNotFoundError as exc:
        raise SlamError(
            f"{config}: no such filter config (presets: {', '.join(presets())})"
        ) from exc
    except yaml.YAMLError as exc:
        raise SlamError(f"{path}: not valid YAML ({exc.__class__.__name__})") from exc
    if (
        not isinstance(data, dict)
        or set(data) - {"filters"}
        or not isinstance(data.get("filters", []), list)
    ):
        raise SlamError(
            f"{path}: a filter config is a mapping with one key, 'filters', holding a list"
        )
    spec = []
    for i, entry in enumerate(data.get("filters") or []):
        if not isinstance(entry, dict) or "name" not in entry:
            raise SlamError(f"{path}: filters[{i}] needs a 'name'")
        spec.append(dict(entry))
    return spec


def presets() -> list[str]:
    return sorted(p.stem for p in PRESETS.glob("*.yaml"))


def build_chain(names: list[str] | None = None, config: Path | None = None) -> FilterChain:
    """Filters by name (in this order) with parameters from the config; or the config's whole list."""
    spec = chain_spec(config)
    if not names:
        entries = spec
    else:
        by_name = {e["name"]: e for e in spec}
        entries = [by_name.get(n, {"name": n}) for n in names]
    return _chain_of(entries)


def _chain_of(entries: list[dict[str, Any]]) -> FilterChain:
    return FilterChain(
        [get_filter(e["name"], {k: v for k, v in e.items() if k != "name"}) for e in entries]
    )


def split_names(text: str) -> list[str]:
    """'min_height, dbscan' -> ['min_height', 'dbscan']: a chain as the command line writes it."""
    return [n.strip() for n in text.split(",") if n.strip()]


def chain_entries(names: list[str]) -> list[dict[str, Any]]:
    """Filters named on a command line: a preset name (configs/filters/) or a filter config file
    (`.yaml`) stands for its whole list with its parameters, any other name for that filter
    with its defaults."""
    known = set(presets())
    entries: list[dict[str, Any]] = []
    for name in names:
        is_file = name.endswith((".yaml", ".yml"))
        entries.extend(chain_spec(Path(name)) if name in known or is_file else [{"name": name}])
    return entries


def chain_from_names(names: list[str]) -> FilterChain:
    """The chain of `chain_entries(names)`."""
    return _chain_of(chain_entries(names))
