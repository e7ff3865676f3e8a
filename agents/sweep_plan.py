"""The trials of a sweep, without Ray: grid parsing, config overrides, names, commands.

A trial is one ``agents.train`` run: a training seed and one point of the grid (the cartesian
product of the ``--grid KEY=V1,V2`` options), whose overrides are written into a config file
of its own (``<out>/configs/g<k>.yaml``), so that its command — recorded in the run's
``state.json`` and in ``sweep.json`` — reruns it plainly, bit for bit.
"""

from __future__ import annotations

import copy
import itertools
import math
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import ALGOS, ENV_ID

GRID_FORM = "KEY=V1,V2,... (KEY a config key, dotted for nested ones: reward.force_weight)"


@dataclass(frozen=True)
class Trial:
    """One training run of the sweep: ``name`` is its folder in the sweep's ``out``."""

    name: str
    seed: int
    grid_index: int
    overrides: dict[str, Any]
    config_file: Path
    run_dir: Path
    argv: tuple[str, ...] = field(default=())

    @property
    def command(self) -> str:
        """The plain command of the same run."""
        return "python -m agents.train " + shlex.join(self.argv)


def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets (``[0.0,0.5],[0.0]`` is two values)."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += {"[": 1, "{": 1, "]": -1, "}": -1}.get(ch, 0)
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts]


def parse_value(text: str) -> Any:
    """A YAML value, with numbers such as ``1e-4`` read as numbers (PyYAML reads them as
    strings, which the config would then refuse)."""
    import yaml

    def num(v: Any) -> Any:
        if isinstance(v, list):
            return [num(x) for x in v]
        if isinstance(v, dict):
            return {k: num(x) for k, x in v.items()}
        if isinstance(v, str):
            try:
                f = float(v)
            except ValueError:
                return v
            return f if math.isfinite(f) else v  # "nan", "inf": left to the config to refuse
        return v

    return num(yaml.safe_load(text))


def parse_grid(items: Sequence[str]) -> dict[str, list[Any]]:
    """``["KEY=V1,V2", ...]`` -> ``{KEY: [v1, v2]}`` (keys in the given order)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        key, eq, values = item.partition("=")
        key = key.strip()
        if not eq or not key or any(not p for p in key.split(".")):
            raise ValueError(f"--grid {item!r} must be {GRID_FORM}")
        if key in grid:
            raise ValueError(f"--grid {key!r} given twice; give every value of a key in one "
                             f"option ({GRID_FORM})")
        texts = split_values(values)
        if any(t == "" for t in texts):
            raise ValueError(f"--grid {item!r}: an empty value; must be {GRID_FORM}")
        parsed = [parse_value(t) for t in texts]
        if len({repr(v) for v in parsed}) != len(parsed):
            raise ValueError(f"--grid {item!r}: a value is given twice")
        grid[key] = parsed
    return grid


def grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values (one empty point for an empty grid)."""
    keys = list(grid)
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(grid[k] for k in keys))]


def apply_overrides(section: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of the config ``section`` with each dotted key set to its value. A nested key
    needs its parent to be a mapping in the section (the config then checks the key itself:
    unknown keys raise there)."""
    out = copy.deepcopy(dict(section))
    for key, value in overrides.items():
        *parents, leaf = key.split(".")
        node: Any = out
        for i, part in enumerate(parents):
            where = ".".join(parents[:i + 1])
            if not isinstance(node.get(part), dict):
                raise ValueError(f"--grid {key}: {where} is {node.get(part)!r} in the config, "
                                 "not a mapping; override the whole key instead")
            node = node[part]
        node[leaf] = copy.deepcopy(value)
    return out


def read_section(path: Path) -> dict[str, Any]:
    """The ``FireTruckAttitude-v0`` section of a config file, as plain YAML values."""
    from ._deps import require_module

    yaml = require_module("yaml", "reading a training config")
    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    if not isinstance(data, Mapping) or set(data) != {ENV_ID}:
        raise ValueError(f"{path}: must hold exactly one section {ENV_ID!r} (found "
                         f"{list(data or {}) if isinstance(data, Mapping) else data!r})")
    return dict(data[ENV_ID])


def infer_algo(config: Path, algo: str | None) -> str:
    """``algo``, or the one the config file's name starts with (``ppo_robust.yaml``: ppo)."""
    if algo is not None:
        return algo
    head = Path(config).stem.split("_")[0].lower()
    if head not in ALGOS:
        raise ValueError(f"--algo not given and the config name {Path(config).name!r} does not "
                         f"start with one of {ALGOS}; give --algo")
    return head


def plan(config: Path, algo: str, base: str, seeds: Sequence[int],
         grid: Mapping[str, Sequence[Any]], out: Path, timesteps: int | None = None,
         final_eval: bool = True) -> tuple[list[Trial], list[dict[str, Any]]]:
    """The trials (grid point major, seed minor) and each grid point's config section, every
    section checked as ``agents.train`` would check it (unknown keys, env kwargs) before any
    run starts. Writes nothing."""
    import baselines

    from .config import validate_section
    from .train import TrainError, env_kwargs_for

    bases = (*baselines.CONTROLLERS, "none")
    if base not in bases:
        raise ValueError(f"--base {base!r} is not one of {bases}")
    if not seeds:
        raise ValueError("--seeds: give at least one training seed")
    bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if bad or len(set(seeds)) != len(seeds):
        raise ValueError(f"--seeds {list(seeds)}: must be distinct ints >= 0")
    section = read_section(config)
    points = grid_points(grid)
    sections = []
    for k, point in enumerate(points):
        derived = apply_overrides(section, point)
        label = f"grid point {k} {point}" if point else str(config)
        try:
            cfg = validate_section(algo, derived)
            if cfg.vec_env == "subproc":
                raise ValueError("vec_env = 'subproc' starts n_envs processes in each trial, "
                                 "more than its one CPU; use native or dummy in a sweep")
            env_kwargs_for(cfg, None if base == "none" else base, log=lambda _msg: None)
        except (TrainError, ValueError) as exc:
            raise ValueError(f"{label}: {exc}") from exc
        sections.append(derived)
    out = Path(out).resolve()
    trials = []
    for k, point in enumerate(points):
        cfg_file = out / "configs" / f"g{k}.yaml"
        for seed in seeds:
            name = f"g{k}_s{seed}" if grid else f"s{seed}"
            argv = ["--algo", algo, "--base", base, "--seed", str(seed), "--config",
                    str(cfg_file), "--out", str(out / name), "--no-progress"]
            if timesteps is not None:
                argv += ["--timesteps", str(timesteps)]
            if not final_eval:
                argv.append("--no-final-eval")
            trials.append(Trial(name, int(seed), k, dict(point), cfg_file, out / name,
                                tuple(argv)))
    return trials, sections


def write_configs(sections: Sequence[Mapping[str, Any]], out: Path) -> list[Path]:
    """One config file per grid point, ``<out>/configs/g<k>.yaml``."""
    import yaml

    folder = Path(out).resolve() / "configs"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, section in enumerate(sections):
        path = folder / f"g{k}.yaml"
        path.write_text(yaml.safe_dump({ENV_ID: dict(section)}, sort_keys=False),
                        encoding="utf-8")
        paths.append(path)
    return paths
