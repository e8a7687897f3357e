"""A study spec expanded into its grid: the bags to make or read, the GNSS scenarios, and one
cell per bag x pre-filter x GNSS scenario."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slam.errors import SlamError
from slam.study.spec import BagEntry, GnssEntry, StudySpec

ROWS = "{rows}"  # in a dropout rule: the bag's rows.geojson (a simulated bag has one)
BAG_SUFFIXES = (".bag", ".mcap")


def slug(text: str) -> str:
    """A file-name-safe label: 'min_height,dbscan' -> 'min_height+dbscan'."""
    text = text.replace(",", "+").replace("/", "_")
    return re.sub(r"[^A-Za-z0-9_.+=-]+", "-", text).strip("-") or "x"


@dataclass(frozen=True)
class GnssScenario:
    """What the mapper gets of the GNSS: nothing, everything, or everything but the outages."""

    name: str
    enabled: bool = True
    rules: tuple[str, ...] = ()  # `--gnss-dropout` forms, maybe with ROWS
    outage: tuple[float, float] | None = None  # s after the first scan: the one studied outage

    def dropout_specs(self, rows: Path | None, bag: str) -> list[str]:
        if any(ROWS in r for r in self.rules) and rows is None:
            raise SlamError(f"{bag}: GNSS scenario {self.name} needs the bag's rows.geojson")
        return [r.replace(ROWS, str(rows)) for r in self.rules]

    @property
    def outage_seconds(self) -> float | None:
        return None if self.outage is None else self.outage[1] - self.outage[0]


@dataclass(frozen=True)
class BagPlan:
    """A bag as the spec names it: read from `path`, or simulated from `entry` with `seed`."""

    name: str
    entry: BagEntry
    path: Path | None = None
    seed: int | None = None


@dataclass(frozen=True)
class BagInput:
    """A bag ready to map: its files, its reference (none: its own GNSS), its rows polygon, the
    hash of its content."""

    name: str
    paths: tuple[Path, ...]
    reference: tuple[Path, ...]
    rows: Path | None
    simulated: bool
    content: str


@dataclass(frozen=True)
class Cell:
    bag: str
    filter: str
    gnss: GnssScenario

    @property
    def id(self) -> str:
        return f"{slug(self.bag)}__{slug(self.filter)}__{slug(self.gnss.name)}"

    def row(self, status: str) -> dict[str, Any]:
        """The start of the cell's table row: what it is, and how it went."""
        return {
            "cell": self.id,
            "bag": self.bag,
            "filter": self.filter,
            "gnss": self.gnss.name,
            "outage_s": self.gnss.outage_seconds,
            "status": status,
        }


def gnss_scenarios(spec: StudySpec) -> list[GnssScenario]:
    scenarios: list[GnssScenario] = []
    for entry in spec.gnss:
        if entry == "none":
            scenarios.append(GnssScenario("none", enabled=False))
        elif entry == "all":
            scenarios.append(GnssScenario("all"))
        else:
            scenarios.extend(_expanded(entry, spec))
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise SlamError(f"study {spec.name}: GNSS scenario names repeat ({', '.join(names)})")
    return scenarios


def _expanded(entry: GnssEntry, spec: StudySpec) -> list[GnssScenario]:
    rules = list(entry.dropout)
    if entry.outside is not None:
        where = ROWS if entry.outside == "rows" else str(spec.resolve(entry.outside))
        rules.append(f"region:{where}")
    if entry.periodic is not None:
        rules.append(f"periodic:{entry.periodic}")
    if not entry.outages:
        return [GnssScenario(entry.name, entry.gnss, tuple(rules))]
    start = entry.outage_start
    return [
        GnssScenario(
            f"{entry.name}_{length:g}s",
            entry.gnss,
            (*rules, f"time:{start:g}-{start + length:g}"),
            (start, start + length),
        )
        for length in sorted(entry.outages)
    ]


def bag_plans(spec: StudySpec) -> list[BagPlan]:
    plans: list[BagPlan] = []
    for entry in spec.bags:
        if entry.simulate is not None:
            base = entry.name or entry.simulate.stem
            seeds = spec.seeds if spec.seeds else [None]
            plans.extend(
                BagPlan(base if seed is None else f"{base}-seed{seed}", entry, None, seed)
                for seed in seeds
            )
        else:
            assert entry.path is not None
            found = bags_in(spec.resolve(entry.path))
            for path in found:
                name = entry.name if entry.name and len(found) == 1 else None
                plans.append(BagPlan(name or _bag_name(path), entry, path))
    names = [p.name for p in plans]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise SlamError(f"study {spec.name}: bag names repeat ({', '.join(repeated)}); name them")
    return plans


def _bag_name(path: Path) -> str:
    """run.bag of a simulation folder is named by its folder; other bags by their stem."""
    return path.parent.name if path.stem in ("run", "bag") else path.stem


def bags_in(path: Path) -> list[Path]:
    """A bag file or ROS2 bag folder is one bag; any other folder holds the bags directly in it."""
    if not path.exists():
        raise SlamError(f"{path}: no such bag or folder")
    if path.is_file() or (path / "metadata.yaml").exists():
        return [path]
    found = sorted(
        p
        for p in path.iterdir()
        if (p.is_file() and p.suffix in BAG_SUFFIXES) or (p / "metadata.yaml").exists()
    )
    if not found:
        raise SlamError(f"{path}: no bags in this folder (.bag, .mcap or ROS2 bag folders)")
    return found


def cells(plans: list[BagPlan], spec: StudySpec, scenarios: list[GnssScenario]) -> list[Cell]:
    return [Cell(p.name, f, s) for p in plans for f in spec.filters for s in scenarios]
