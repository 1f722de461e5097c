"""Regenerate every SDFormat file in ``models/`` from its generator.

    python -m hardware_sim.regenerate_models

The numbers in the model files are derived in code (one generator per station plus the
shared WAM); the tests check that the committed files equal the generators' output.
"""

from __future__ import annotations

from drake_slide.resources import models_dir
from hardware_sim.common import model_sources as wam
from hardware_sim.common.sdf import write_model_files
from hardware_sim.pinch import model_sources as pinch
from hardware_sim.soft_catch import models as soft_catch
from hardware_sim.spring import models as spring

__all__ = ["GENERATORS", "generate_all", "main"]

# (what, generate_models) of every generator.
GENERATORS = (
    ("WAM", wam.generate_models),
    ("pinch gripper and plate", pinch.generate_models),
    ("soft-catch palm and ball", soft_catch.generate_models),
    ("Allegro hand, table and extruded object", spring.generate_models),
)


def generate_all() -> dict[str, str]:
    """File name -> SDFormat text of every generated model."""
    out: dict[str, str] = {}
    for _, generate in GENERATORS:
        out.update(generate())
    return out


def main() -> None:
    for path in write_model_files(models_dir(), generate_all()):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
