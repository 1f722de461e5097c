"""Models of the soft-catch demo (thesis Sec. 3.4): a plastic palm board and a pressure ball.

The thesis replaced the Allegro hand by "a 1 x 1 ft plastic pad" to lighten the end of
the arm and caught "a pressure ball with a diameter of 2.5 in". Neither is specified
further, so the numbers below are choices, each stated with its reason. The files
``models/palm_board.sdf`` and ``models/ball.sdf`` are this module's output; regenerate
with ``python -m hardware_sim.regenerate_models`` (``tests/test_soft_catch_models.py``
checks the committed files equal it).

* **Palm board** (``palm_board.sdf``): a 0.3048 m x 0.3048 m x 4 mm polypropylene sheet
  (905 kg/m^3: 0.336 kg) held at its near edge by an aluminium clamp bracket (0.08 kg)
  on the WAM flange, like a paddle: mounted where the Allegro hand was, with its normal
  across the flange axis as the Allegro palm's is. The model frame ``palm_mount`` is
  welded to the WAM's ``tool_mount`` (frame G of ``hardware_sim/pinch/model_sources.py``: +x
  along the flange axis, +z across it); the bracket pitches the board 30 deg up from the
  flange axis (about G's y), so that a level palm leaves WAM joint 6 mid-range in the
  catch postures (with the board in the flange axis, q6 = pi/2 - q2 - q4 sits at its
  -1.6 rad stop below the shoulder). The board's near edge is 20 mm out from the flange.
  Frame ``palm_surface``: the centre of the board's top face, z its outward normal. The
  board collides as a rigid hydroelastic box.
* **Ball** (``ball.sdf``): a pressurised rubber ball (tennis-ball-like) of diameter
  2.5 in = 0.0635 m and 0.06 kg, a shell with a 4 mm wall (inertia of a thick spherical
  shell, 0.59 m r^2). It collides as a *compliant* hydroelastic sphere: for a compliant
  sphere on a rigid plane Drake's pressure field gives a force F = pi E delta^2 at
  penetration delta, and E = 6e5 Pa reproduces the ITF deformation test of a pressure
  ball (6.5 mm under 80 N); under its own weight that field would sink it 0.56 mm, the
  10 mm tetrahedral mesh of it sinks it 0.77 mm (measured). Hunt-Crossley dissipation
  0.05 s/m: measured restitution 0.50 at 3 m/s (the 1 ms "lagged" contact step itself
  dissipates; a real pressure ball rebounds with ~0.75); friction 0.6 (rubber on
  plastic). Measured in ``tests/test_soft_catch_models.py``, which also checks that the
  ball rests without chattering and rolls down a tilted board at g sin(theta) / (1 + 0.59).

Contact choice: hydroelastic (compliant ball, rigid board) with the "lagged"
approximation at 1 ms. Point contact sphere-box also rests and rolls but is plastic
(restitution 0.01 with "lagged", none with "sap"); "sap" with hydroelastic damps the
bounce to nothing too and rolls 40 % slow. Measured with the drop and tilt tests.
"""

from __future__ import annotations

import math

import numpy as np

from hardware_sim.common.sdf import (
    FOOTER,
    box_geometry,
    box_inertia,
    collision,
    composite_inertia,
    cylinder_geometry,
    header,
    inertial,
    number,
    vector,
    visual,
)

__all__ = [
    "BALL_DIAMETER",
    "BALL_MASS",
    "BALL_RADIUS",
    "BALL_URL",
    "BOARD_SIZE",
    "BOARD_THICKNESS",
    "MOUNT_PITCH",
    "PALM_SURFACE_OFFSET",
    "PALM_URL",
    "generate_models",
]

PALM_URL = "package://drake_slide/palm_board.sdf"
BALL_URL = "package://drake_slide/ball.sdf"

# --- palm board ---------------------------------------------------------------------------

BOARD_SIZE = 0.3048  # 1 ft square [m] (Sec. 3.4)
BOARD_THICKNESS = 0.004  # [m] (choice: 4 mm polypropylene sheet)
BOARD_DENSITY = 905.0  # polypropylene [kg/m^3]
BOARD_MASS = BOARD_SIZE**2 * BOARD_THICKNESS * BOARD_DENSITY  # 0.336 kg
BRACKET_LENGTH = 0.02  # flange face to the board's near edge [m] (choice)
BRACKET_SIZE = (BRACKET_LENGTH + 0.03, 0.08, 0.016)  # aluminium clamp block [m]
BRACKET_MASS = 0.08  # [kg]
# Palm centre (top face centre) in the board's own frame (x along the board, z its
# normal, origin at the flange) [m].
PALM_SURFACE_OFFSET = (BRACKET_LENGTH + BOARD_SIZE / 2, 0.0, BOARD_THICKNESS / 2)
# The bracket pitches the board up by this angle from the flange axis [rad] (choice): a
# level palm then has the flange pointing 30 deg down, which puts WAM joint 6 near the
# middle of its range (+-1.6 rad) in the catch postures instead of at its stop.
MOUNT_PITCH = math.radians(30.0)

# --- ball ---------------------------------------------------------------------------------

BALL_DIAMETER = 2.5 * 0.0254  # 2.5 in [m] (Sec. 3.4)
BALL_RADIUS = BALL_DIAMETER / 2
BALL_MASS = 0.06  # [kg] (choice: a pressure ball of this size weighs 0.055-0.06 kg)
BALL_WALL = 0.004  # rubber wall thickness [m] (choice)
# Compliant hydroelastic modulus [Pa]: F = pi E delta^2 gives 6.5 mm at 80 N (ITF test).
BALL_HYDROELASTIC_MODULUS = 80.0 / (math.pi * 0.0065**2)
BALL_RESOLUTION_HINT = 0.01  # tetrahedral mesh of the ball [m]
BALL_HUNT_CROSSLEY_DISSIPATION = 0.05  # [s/m]
BALL_FRICTION = 0.6  # rubber on polypropylene [-] (choice)


def _shell_inertia(mass: float, outer: float, wall: float) -> float:
    """Moment of inertia of a thick spherical shell about a diameter [kg m^2]."""
    inner = outer - wall
    return 0.4 * mass * (outer**5 - inner**5) / (outer**3 - inner**3)


BALL_INERTIA = _shell_inertia(BALL_MASS, BALL_RADIUS, BALL_WALL)
GENERATOR = "hardware_sim/soft_catch/models.py"


def _palm_sdf() -> str:
    bracket_centre = (BRACKET_SIZE[0] / 2 - 0.015, 0.0, 0.0)
    board_centre = (PALM_SURFACE_OFFSET[0], 0.0, 0.0)
    board_size = (BOARD_SIZE, BOARD_SIZE, BOARD_THICKNESS)
    mass, com, inertia = composite_inertia([
        (BRACKET_MASS, bracket_centre, box_inertia(BRACKET_MASS, BRACKET_SIZE)),
        (BOARD_MASS, board_centre, box_inertia(BOARD_MASS, board_size)),
    ])
    out = [header(
        "palm_board",
        "  The 1 x 1 ft plastic palm of the soft-catch demo (thesis Sec. 3.4): a 4 mm\n"
        f"  polypropylene sheet ({BOARD_MASS:.3f} kg) on an aluminium clamp bracket "
        f"({BRACKET_MASS:g} kg).\n"
        "  Frame palm_mount = the WAM tool_mount G (+x along the flange axis); the board is\n"
        f"  pitched {math.degrees(MOUNT_PITCH):g} deg up from it. palm_surface = the centre "
        "of the board's top face, z its normal.\n"
        "  Rigid hydroelastic box.\n",
        generator=GENERATOR)]
    out.append("    <link name=\"palm_board\">\n")
    out.append(inertial(mass, com, inertia))
    out.append(visual("bracket_visual", (*bracket_centre, 0, 0, 0),
                       box_geometry(BRACKET_SIZE), (0.6, 0.62, 0.65, 1.0)))
    out.append(visual("board_visual", (*board_centre, 0, 0, 0), box_geometry(board_size),
                       (0.95, 0.95, 0.9, 1.0)))
    props = (
        "        <drake:rigid_hydroelastic/>\n"
        f"        <drake:mu_dynamic>{number(BALL_FRICTION)}</drake:mu_dynamic>\n"
        f"        <drake:mu_static>{number(BALL_FRICTION)}</drake:mu_static>\n"
    )
    out.append(collision("board_collision", (*board_centre, 0, 0, 0),
                          box_geometry(board_size), props))
    # A centre mark so the replay shows where the palm centre is.
    out.append(visual("centre_mark", (*PALM_SURFACE_OFFSET, 0, 0, 0),
                       cylinder_geometry(0.01, 0.0005), (0.8, 0.1, 0.1, 1.0)))
    out.append("    </link>\n")
    out.append(
        "    <frame name=\"palm_mount\" attached_to=\"palm_board\">\n"
        f"      <pose relative_to=\"palm_board\">{vector(0, 0, 0, 0, MOUNT_PITCH, 0)}</pose>\n"
        "    </frame>\n"
        "    <frame name=\"palm_surface\" attached_to=\"palm_board\">\n"
        f"      <pose relative_to=\"palm_board\">{vector(*PALM_SURFACE_OFFSET, 0, 0, 0)}"
        "</pose>\n"
        "    </frame>\n"
    )
    out.append(FOOTER)
    return "".join(out)


def _ball_sdf() -> str:
    out = [header(
        "ball",
        f"  The 2.5 in pressure ball of the soft-catch demo (thesis Sec. 3.4): "
        f"{BALL_MASS:g} kg, radius {BALL_RADIUS:g} m,\n"
        f"  a {BALL_WALL * 1e3:g} mm rubber shell. Compliant hydroelastic sphere, "
        f"E = {BALL_HYDROELASTIC_MODULUS:.4g} Pa (pi E delta^2 = 80 N\n"
        "  at 6.5 mm, the ITF deformation test).\n",
        generator=GENERATOR)]
    i = BALL_INERTIA
    sphere = f"<geometry><sphere><radius>{number(BALL_RADIUS)}</radius></sphere></geometry>"
    props = (
        "        <drake:compliant_hydroelastic/>\n"
        f"        <drake:hydroelastic_modulus>{number(BALL_HYDROELASTIC_MODULUS)}"
        "</drake:hydroelastic_modulus>\n"
        f"        <drake:mesh_resolution_hint>{number(BALL_RESOLUTION_HINT)}"
        "</drake:mesh_resolution_hint>\n"
        f"        <drake:hunt_crossley_dissipation>{number(BALL_HUNT_CROSSLEY_DISSIPATION)}"
        "</drake:hunt_crossley_dissipation>\n"
        f"        <drake:mu_dynamic>{number(BALL_FRICTION)}</drake:mu_dynamic>\n"
        f"        <drake:mu_static>{number(BALL_FRICTION)}</drake:mu_static>\n"
    )
    out.append("    <link name=\"ball\">\n")
    out.append(inertial(BALL_MASS, (0, 0, 0), np.diag([i, i, i])))
    out.append(visual("ball_visual", (0, 0, 0, 0, 0, 0), sphere, (0.8, 0.95, 0.2, 1.0)))
    # A seam stripe so the replay shows the ball rolling.
    out.append(visual("seam_visual", (0, 0, 0, 0, 0, 0),
                       cylinder_geometry(BALL_RADIUS * 1.005, 0.004), (1.0, 1.0, 1.0, 1.0)))
    out.append(collision("ball_collision", (0, 0, 0, 0, 0, 0), sphere, props))
    out.append("    </link>\n")
    out.append(FOOTER)
    return "".join(out)


def generate_models() -> dict[str, str]:
    """File name -> SDFormat text of the soft-catch models."""
    return {"palm_board.sdf": _palm_sdf(), "ball.sdf": _ball_sdf()}
