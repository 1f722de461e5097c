"""Where the project's data files live, in a source checkout and in an installed wheel."""

from __future__ import annotations

from pathlib import Path

__all__ = ["models_dir", "package_xml"]


def models_dir() -> Path:
    """The ``models/`` folder (SDFormat files + package.xml of the ``drake_slide`` package).

    A wheel installs it as ``drake_slide/models``; an editable install or a source
    checkout has it at the repository top level.
    """
    here = Path(__file__).resolve().parent
    for candidate in (here / "models", here.parent / "models"):
        if (candidate / "package.xml").is_file():
            return candidate
    raise FileNotFoundError(
        f"models/package.xml not found next to {here} or in {here.parent}; "
        "reinstall drake-slide"
    )


def package_xml() -> Path:
    """Path of models/package.xml, for ``parser.package_map().AddPackageXml``."""
    return models_dir() / "package.xml"
