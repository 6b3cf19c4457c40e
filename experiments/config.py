"""Experiment configs (TOML): scenarios × solvers (with options) × seeds, checked before any work.

A config looks like::

    name = "paper-quick"              # optional; the file's stem by default
    description = "..."
    seeds = [0, 1, 2]                 # or a count: seeds = 3 means 0, 1, 2

    [scenarios.dual_arm_reach]        # a table per scenario: options of problems.get
    steps = 50

    [scenarios.my_reach]              # or a robot and a task of one's own (problems.define;
    robot = "panda_pair"              # URDF paths relative to the config file)
    theta0 = [...]
    targets = [...]

    [solvers.PSO]                     # a table per solver: a label, its type and options
    type = "ConstrainedPSO"
    max_evaluations = 4000

    [solvers.IPOPT]
    type = "Ipopt"
    seeds = [0]                       # optional: this solver's own seeds (a deterministic one)

Errors name the file and the field (``paper.toml: solvers.PSO.max_evaluations: ...``).
The bundled experiments live in ``experiments/configs/``; :func:`load` takes their name or a path.
"""

from __future__ import annotations

import hashlib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import solvers
from experiments.scenario_tables import is_definition, resolve_paths, table_statement
from problems.catalog import SCENARIOS
from problems.options import make_options

CONFIG_DIR = Path(__file__).parent / "configs"
TOP_LEVEL = ("name", "description", "seeds", "scenarios", "solvers")
RUNNER_OWNED = ("callback", "progress")  # solver options the runner sets itself
LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9 ._+-]{0,63}")  # what a file name can hold anywhere


class ConfigError(ValueError):
    """A config that cannot run; the message names the file and the field."""


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario (with options), a solver (type, options) and a seed."""

    scenario: str
    scenario_options: dict
    solver: str
    solver_type: str
    solver_options: dict
    seed: int

    @property
    def id(self) -> str:
        """File-name-safe identifier, unique within an experiment."""
        return run_id(self.scenario, self.solver, self.seed)


def run_id(scenario: str, solver: str, seed) -> str:
    """The identifier (and file stem) of the run of ``solver`` on ``scenario`` with ``seed``."""
    return f"{scenario}__{solver}__seed{seed}"


@dataclass(frozen=True)
class Experiment:
    """A validated config: its runs in a fixed order and the text it was read from."""

    name: str
    description: str
    path: Path
    text: str
    runs: list[RunSpec] = field(default_factory=list)

    @property
    def digest(self) -> str:
        """SHA-256 of the config text: a run directory belongs to one config."""
        return hashlib.sha256(self.text.encode()).hexdigest()


def bundled() -> dict[str, Path]:
    """The experiments shipped in ``experiments/configs/``, by name."""
    return {p.stem: p for p in sorted(CONFIG_DIR.glob("*.toml"))}


def resolve(experiment: str | Path) -> Path:
    """The config file of ``experiment``: a bundled name or a path to a TOML file."""
    if str(experiment) in bundled():
        return bundled()[str(experiment)]
    path = Path(experiment)
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file, and not a bundled experiment; "
                          f"bundled experiments: {list(bundled())}")
    return path


def load(experiment: str | Path) -> Experiment:
    """Read and check a config; raises :class:`ConfigError` naming the file and the field."""
    path = resolve(experiment)
    text = path.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: invalid TOML: {error}") from None

    def fail(where: str, message: str) -> ConfigError:
        return ConfigError(f"{path.name}: {where}: {message}")

    unknown = sorted(set(data) - set(TOP_LEVEL))
    if unknown:
        raise fail(unknown[0], f"unknown field; valid fields: {list(TOP_LEVEL)}")
    name = data.get("name", path.stem)
    description = data.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise fail(key, f"must be a string, got {value!r}")
    _label(name, "name", fail)
    seeds = _seeds(data.get("seeds", [0]), "seeds", fail)
    scenarios = _table(data, "scenarios", fail)
    for scenario, options in scenarios.items():
        where = f"scenarios.{scenario}"
        if not isinstance(options, dict):
            raise fail(where, f"must be a table of scenario options, got {options!r}")
        if is_definition(options):
            _label(scenario, where, fail)
            scenarios[scenario] = options = resolve_paths(options, path.resolve().parent)
        elif scenario not in SCENARIOS:
            raise fail(where, f"unknown scenario; valid scenarios: {list(SCENARIOS)}, or a "
                              "table with a robot, theta0 and targets")
        try:
            if is_definition(options):
                table_statement(scenario, options)
            else:
                make_options(SCENARIOS[scenario].defaults, options)
        except (ValueError, TypeError, FileNotFoundError) as error:
            raise fail(where, str(error)) from None
    runs_by_solver = []
    for label, entry in _table(data, "solvers", fail).items():
        where = f"solvers.{label}"
        _label(label, where, fail)
        if not isinstance(entry, dict):
            raise fail(where, f"must be a table with a type and options, got {entry!r}")
        options = dict(entry)
        kind = options.pop("type", None)
        if kind not in solvers.TYPES:
            raise fail(f"{where}.type", f"unknown solver type {kind!r}; valid types: "
                                        f"{list(solvers.TYPES)}")
        own_seeds = _seeds(options.pop("seeds"), f"{where}.seeds", fail) \
            if "seeds" in options else seeds
        owned = sorted(set(options) & set(RUNNER_OWNED))
        if owned:
            raise fail(f"{where}.{owned[0]}", "is set by the runner, not by a config")
        try:
            solvers.make(kind, **options)
        except (ValueError, TypeError, ImportError) as error:
            raise fail(where, str(error)) from None
        runs_by_solver.append((label, kind, options, own_seeds))
    runs = [RunSpec(scenario, scenario_options, label, kind, options, seed)
            for scenario, scenario_options in scenarios.items()
            for label, kind, options, own_seeds in runs_by_solver
            for seed in own_seeds]
    return Experiment(name, description, path, text, runs)


def _label(value: str, where: str, fail) -> None:
    """``value`` names files and directories: letters, digits, spaces and ``. _ + -``, no
    ``__`` (it separates the parts of a run id)."""
    if not LABEL.fullmatch(value) or "__" in value:
        raise fail(where, f"{value!r} cannot name a file: use 1-64 letters, digits, spaces "
                          "and . _ + - (starting with a letter or digit, no '__')")


def _table(data: dict, key: str, fail) -> dict:
    value = data.get(key)
    if not isinstance(value, dict) or not value:
        raise fail(key, f"must be a non-empty table, got {value!r}")
    return value


def _seeds(value, where: str, fail) -> list[int]:
    def integer(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    if integer(value) and value >= 1:
        return list(range(value))
    if isinstance(value, list) and value and all(integer(v) and v >= 0 for v in value) \
            and len(set(value)) == len(value):
        return list(value)
    raise fail(where, f"must be a count >= 1 or a list of distinct integers >= 0, got {value!r}")
