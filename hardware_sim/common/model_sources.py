"""Generate the SDFormat model of the WAM 7-DOF arm (``models/wam7.sdf``), shared by every station.

The model files are data, but the numbers in them are derived, so the derivation lives
here as code and the files are its output. Regenerate after a change with::

    python -m hardware_sim.regenerate_models

``tests/test_models.py`` checks that the committed files equal this module's output.

Sources (``shared/spec/hardware-facts.md``, thesis Table 4.2 and App. B):

* **WAM 7-DOF** (``wam7.sdf``): every link frame *is* the Spong DH frame of the WAM
  manual (Table 5 / libbarrett ``wam7w.conf``): joint i rotates about z of frame i-1
  and link i sits at Trans_z(d_i) Trans_x(a_i) Rot_x(alpha_i) from link i-1 at q = 0,
  so planner joint values (and the DH zero convention) apply unchanged. The model frame
  (``wam_base``) is DH frame 0, at the shoulder. Masses and centres of mass are
  libbarrett's (given in the DH link frames). The rotational inertias are *derived*:
  each link is taken as a solid cylinder of the libbarrett mass, centred on the
  libbarrett COM and aligned with the link's long axis, with dimensions from the WAM's
  outer shape (link 1's cylinder is sized to reproduce libbarrett's published link-1
  diagonal Ixx = 0.135, Iyy = 0.113). A solid's inertia is physically valid by
  construction (positive, triangle inequality), which the full libbarrett tensors are
  not guaranteed to be after rounding; the visual/collision geometry is that same
  cylinder, so what you see is what has the inertia. Position limits are the manual's
  mechanical stops; effort limits are the continuous joint torques derived from the
  motor ratings (motor continuous torque x j2mp); velocity limits are the theoretical
  no-load joint speeds (upper bounds only; the executor enforces Table 4.1).
"""

from __future__ import annotations

import math

from hardware_sim.common.sdf import (
    AXIS_RPY,
    FOOTER,
    box_geometry,
    box_inertia,
    collision,
    cylinder_geometry,
    cylinder_inertia,
    header,
    inertial,
    number,
    vector,
    visual,
)

__all__ = [
    "DH_TABLE",
    "generate_models",
]

GENERATOR = "hardware_sim/common/model_sources.py"

# --- WAM ------------------------------------------------------------------------------

# Spong DH table (a, alpha, d) [m, rad, m] of the WAM manual Table 5 / libbarrett.
DH_TABLE = (
    (0.0, -math.pi / 2, 0.0),
    (0.0, math.pi / 2, 0.0),
    (0.045, -math.pi / 2, 0.55),
    (-0.045, math.pi / 2, 0.0),
    (0.0, -math.pi / 2, 0.30),
    (0.0, math.pi / 2, 0.0),
    (0.0, 0.0, 0.06),
)
# libbarrett wam7w.conf (Sept 2008): link masses [kg] and COMs in the DH link frames [m].
LINK_MASSES = (10.7677, 3.8749, 1.8023, 2.1727, 0.35656, 0.40916, 0.07548)
LINK_COMS = (
    (-0.00443, 0.12189, -0.00066),
    (-0.00237, 0.03106, 0.01542),
    (-0.03826, 0.20751, 0.00003),
    (0.00553, 0.00007, 0.11928),
    (0.00005, 0.02886, 0.00148),
    (-0.00006, -0.01686, 0.02419),
    (0.00015, 0.00007, -0.00335),
)
# Solid cylinder per link for the inertia (and the geometry): (axis, radius, length).
# The axis is the link frame axis the link is long along (the DH geometry: link 1 hangs
# along y1 below the shoulder, the upper arm runs along y3, the forearm along z4).
LINK_CYLINDERS = (
    ("y", 0.145, 0.295),  # shoulder housing; reproduces libbarrett Ixx, Iyy of link 1
    ("z", 0.075, 0.14),  # shoulder pitch housing
    ("y", 0.045, 0.45),  # upper arm
    ("z", 0.045, 0.28),  # forearm (elbow housing to wrist)
    ("y", 0.04, 0.08),  # wrist yaw housing
    ("z", 0.04, 0.07),  # wrist pitch housing
    ("z", 0.045, 0.012),  # flange disc
)
# Position limits [rad] (manual Table 6, mechanical stops).
POSITION_LIMITS = (
    (-2.6, 2.6), (-2.0, 2.0), (-2.8, 2.8), (-0.9, 3.1), (-4.76, 1.24), (-1.6, 1.6),
    (-3.0, 3.0),
)
# Continuous joint torque [N m] = motor continuous torque x j2mp (hardware-facts [D]).
EFFORT_LIMITS = (62.6, 84.2, 50.1, 26.8, 6.9, 6.9, 1.4)
# Theoretical no-load joint speeds [rad/s] (upper bounds; hardware-facts [D]). Joint 6
# is raised to Table 4.1's 20 rad/s so that no plan the planner may make breaks it.
VELOCITY_LIMITS = (2.4, 3.5, 6.0, 5.6, 19.8, 20.0, 38.0)


# --- WAM ------------------------------------------------------------------------------

def _wam_sdf() -> str:
    out = [header(
        "wam7",
        "  Barrett WAM 7-DOF. Link frames are the Spong DH frames of the WAM manual; the\n"
        "  model frame wam_base is DH frame 0 (at the shoulder). Masses and COMs from\n"
        "  libbarrett wam7w.conf; inertias of solid cylinders of those masses (see the\n"
        "  generator's docstring). Limits: manual Table 6 (position), continuous joint\n"
        "  torque (effort), theoretical no-load speed (velocity).\n", generator=GENERATOR)]
    grey, dark = (0.75, 0.75, 0.78, 1.0), (0.25, 0.25, 0.28, 1.0)
    # The fixed base: pedestal housing below the shoulder (visual only; welded).
    out.append("    <link name=\"wam_base\">\n")
    out.append(inertial(10.0, (0, 0, -0.31), box_inertia(10.0, (0.2, 0.2, 0.07))))
    out.append(visual("base_plate", (0, 0, -0.31, 0, 0, 0), box_geometry((0.2, 0.2, 0.07)),
                       dark))
    out.append("    </link>\n")
    parent = "wam_base"
    for i, ((a, alpha, d), mass, com, (axis, radius, length)) in enumerate(
        zip(DH_TABLE, LINK_MASSES, LINK_COMS, LINK_CYLINDERS), start=1
    ):
        name = f"wam_link{i}"
        inertia = cylinder_inertia(mass, radius, length, axis)
        rpy = AXIS_RPY[axis]
        out.append(f"    <link name=\"{name}\">\n")
        out.append(f"      <pose relative_to=\"{parent}\">{vector(a, 0, d, alpha, 0, 0)}</pose>\n")
        out.append(inertial(mass, com, inertia))
        geometry = cylinder_geometry(radius, length)
        out.append(visual(f"{name}_visual", (*com, *rpy), geometry,
                           grey if i % 2 else dark))
        out.append(collision(f"{name}_collision", (*com, *rpy), geometry))
        out.append("    </link>\n")
        low, high = POSITION_LIMITS[i - 1]
        out.append(
            f"    <joint name=\"wam_joint{i}\" type=\"revolute\">\n"
            f"      <pose relative_to=\"{parent}\">0 0 0 0 0 0</pose>\n"
            f"      <parent>{parent}</parent>\n"
            f"      <child>{name}</child>\n"
            f"      <axis>\n"
            f"        <xyz>0 0 1</xyz>\n"
            f"        <limit><lower>{number(low)}</lower><upper>{number(high)}</upper>"
            f"<effort>{number(EFFORT_LIMITS[i - 1])}</effort>"
            f"<velocity>{number(VELOCITY_LIMITS[i - 1])}</velocity></limit>\n"
            f"        <dynamics><damping>0</damping><friction>0</friction></dynamics>\n"
            f"      </axis>\n"
            f"    </joint>\n"
        )
        parent = name
    # Tool mount: gripper frame G = x along the flange axis z7, z along y7, y along x7,
    # i.e. R_7G has columns (z7, x7, y7): the quaternion (x, y, z, w) = (-1, -1, -1, 1) / 2
    # (exact; as roll-pitch-yaw it would sit at the pitch = -pi/2 singularity).
    out.append(
        "    <frame name=\"tool_mount\" attached_to=\"wam_link7\">\n"
        "      <pose relative_to=\"wam_link7\" rotation_format=\"quat_xyzw\">"
        "0 0 0 -0.5 -0.5 -0.5 0.5</pose>\n"
        "    </frame>\n"
    )
    out.append(FOOTER)
    return "".join(out)


def generate_models() -> dict[str, str]:
    """File name -> SDFormat text of the model generated here (the WAM)."""
    return {"wam7.sdf": _wam_sdf()}
