"""The layout contract: every subcommand, benchmark module and package is registered,
and the layer contract covers every mechanics module (DESIGN.md, issue 9)."""

import pkgutil
import tomllib
from pathlib import Path

import pytest

import drake_slide
import drake_slide.app.bench
import drake_slide.app.commands
from drake_slide.app import cli
from drake_slide.app.bench import catalog

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _modules(package) -> set[str]:
    return {info.name for info in pkgutil.iter_modules(package.__path__)}


def test_every_command_module_is_a_registered_subcommand(capsys):
    registered = {module.__name__.rsplit(".", 1)[1] for _, module, _ in cli.SUBCOMMANDS}
    assert registered == _modules(drake_slide.app.commands), (
        "drake_slide/app/commands and cli.SUBCOMMANDS differ")
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    shown = capsys.readouterr().out
    for name, _, _ in cli.SUBCOMMANDS:
        assert f"    {name}" in shown, f"'drake-slide --help' does not list {name}"


def test_every_benchmark_module_is_in_the_catalog():
    listed = {module.__name__.rsplit(".", 1)[1] for module in catalog.MODULES}
    assert listed == _modules(drake_slide.app.bench) - {"harness", "catalog"}
    registry = catalog.registry()
    assert len(registry) >= 10, sorted(registry)
    for name, (description, func) in registry.items():
        assert description and callable(func), name


def test_pyproject_lists_every_package_of_the_tree():
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"]) - {"drake_slide.models"}
    found = set()
    for top in ("drake_slide", "planning", "hardware_sim"):
        for folder in [ROOT / top, *(ROOT / top).rglob("*")]:
            if folder.is_dir() and "__pycache__" not in folder.parts and (
                    (folder / "__init__.py").exists() or folder.name == "scenarios"):
                found.add(".".join(folder.relative_to(ROOT).parts))
    assert listed == found, f"missing {sorted(found - listed)}, stale {sorted(listed - found)}"


def test_the_layer_contract_covers_every_mechanics_module():
    contracts = {c["name"]: c for c in PYPROJECT["tool"]["importlinter"]["contracts"]}
    listed = set(contracts["Only the app imports the app"]["source_modules"])
    mechanics = {f"drake_slide.{name}" for name in _modules(drake_slide)} - {"drake_slide.app"}
    assert listed == mechanics, (
        f"add {sorted(mechanics - listed)}, remove {sorted(listed - mechanics)} in pyproject")
