"""Generate the SDFormat models of the pinch station's gripper and plate.

Regenerate after a change with ``python -m hardware_sim.regenerate_models`` (rewrites
``models/pinch_gripper.sdf`` and ``models/laminar_object.sdf``); ``tests/test_models.py``
checks that the committed files equal this output. The SDF text is written with
:mod:`hardware_sim.common.sdf`.

* **Pinch gripper** (``pinch_gripper.sdf``, Fig. 4.8-4.9, App. B): 0.25 kg in total.
  Frame G: origin at the flange centre, +x along the flange axis, +z along the pad
  normal (up in the planar configuration with q7 = 0). The bottom pad (finger 2) is
  part of the base body; its contact face is the plane z = 0 and its centre
  ``pad_center`` (the finger contact frame of the 3R model) is 0.227 m out, so the pad
  centre is 0.06 + 0.227 = 0.287 m from the joint-6 axis (Table 4.2, L3). The top pad
  (finger 1) rides on a prismatic joint along z (the hinged arm of length L = 0.17 m
  moves it by micrometres, so its arc is a vertical translation) and a universal joint
  (two tilt axes) whose centre is the pad's contact-face centre: the thesis puts the
  finger-1 hinge right above the contact (App. B, "distance zero"), so the pad carries
  no moment and its pressure is uniform (Eqs. B.1-B.2). A soft preloaded spring on the
  prismatic joint supplies the pad force: together with the weight of the moving
  finger-1 parts it presses with |f_N1| = L_S |S| / L = 2.06 N (Eq. B.1) at the 3 mm
  gap of the thesis object, changing by only 20 mN per mm of gap (constant-ish, as a
  long spring arm is). Pads are discs of radius a = 0.0254 m with compliant
  hydroelastic contact.
* **Laminar object** (``laminar_object.sdf``, Table 4.2): a 0.12 m x 0.09 m x 3 mm
  rigid-hydroelastic plate of 0.049 kg. Table 4.2's I = 2.78e-4 kg m^2 about the CM is
  3x what a uniform plate of that size has (9.2e-5): the real object carried motion
  capture markers on a tree. We keep Izz = 2.78e-4 for the in-plane dynamics, split
  the in-plane second moment sum_m (x^2 + y^2) = Izz between x and y in the plate's
  aspect ratio, and add an out-of-plane second moment sum_m z^2 = 5e-6 kg m^2 (about
  10 g of markers 2.2 cm off the plate), giving Ixx = 1.05e-4, Iyy = 1.83e-4:
  Ixx + Iyy > Izz, so the body is physically valid.
"""


from __future__ import annotations

import dataclasses
import math

import numpy as np

from hardware_sim.common.sdf import (
    FOOTER,
    box_geometry,
    box_inertia,
    collision,
    composite_inertia,
    cylinder_geometry,
    cylinder_inertia,
    header,
    inertial,
    number,
    vector,
    visual,
)

__all__ = [
    "GRIPPER_PAD_OFFSET",
    "OBJECT_INERTIA",
    "PLATE_THICKNESS",
    "generate_models",
]

GENERATOR = "hardware_sim/pinch/model_sources.py"

# --- gripper --------------------------------------------------------------------------

# Distance from the flange (DH frame 7) to the pad centre along the flange axis [m]:
# Table 4.2's L3 = 0.287 minus the wrist's d7 = 0.06.
GRIPPER_PAD_OFFSET = 0.287 - 0.06
# Orientation of the finger contact frame F about the pad normal: planning/arm3r.py puts
# F's y-axis along the gripper (out from the wrist) and its x-axis along the top finger's
# hinge axis, i.e. F is G turned by finger_frame_angle = -pi/2 about z [rad].
FINGER_FRAME_YAW = -math.pi / 2
# Pad radius a [m] (Table 4.2) and pad thickness [m] (choice: 6 mm rubber-faced disc).
PAD_RADIUS = 0.0254
PAD_THICKNESS = 0.006
# App. B gripper: arm length L, spring location L_S [m], spring load S [N].
GRIPPER_ARM_LENGTH = 0.17
SPRING_LOCATION = 0.05
SPRING_LOAD = -7.0
# Masses [kg]: base (mount, hinge/spring block, lower arm, bottom pad), the moving
# finger-1 carrier (distal part of the hinged arm) and the finger-1 pad: 0.25 in total.
GRIPPER_PART_MASSES = {"mount": 0.07, "hinge_block": 0.05, "lower_arm": 0.06,
                       "bottom_pad": 0.035}
TOP_CARRIER_MASS = 0.025
TOP_PAD_MASS = 0.010
# Soft spring on the finger-1 prismatic joint [N/m]; its reference position is chosen
# so the pad force is L_S |S| / L at the nominal gap (the plate thickness).
SPRING_STIFFNESS = 20.0
GRAVITY = 9.81  # Drake's default gravity [m/s^2]
# Pad contact defaults (the station's scenario may override them at build time).
PAD_HYDROELASTIC_MODULUS = 1.0e6  # [Pa]
PAD_RESOLUTION_HINT = 0.02  # [m] (chosen for real time; see scenario.ContactConfig)
PAD_HUNT_CROSSLEY_DISSIPATION = 3.0  # [s/m]
DEFAULT_FRICTION = 0.17  # [-], the station's "true" friction (see scenario.py)

# --- object ---------------------------------------------------------------------------

OBJECT_MASS = 0.049  # [kg] Table 4.2
OBJECT_SIZE = (0.12, 0.09)  # [m] Table 4.2
PLATE_THICKNESS = 0.003  # [m] choice (thin acrylic plate)
OBJECT_IZZ = 2.78e-4  # [kg m^2] Table 4.2
OBJECT_OUT_OF_PLANE_MOMENT = 5.0e-6  # sum m z^2 of the marker tree [kg m^2] (choice)


def _object_inertia() -> tuple[float, float, float]:
    """(Ixx, Iyy, Izz) about the CM keeping Table 4.2's Izz (see the module notes)."""
    lx, ly = OBJECT_SIZE
    share_x = lx**2 / (lx**2 + ly**2)  # sum m x^2 / Izz, in the plate's aspect ratio
    sum_x2 = OBJECT_IZZ * share_x
    sum_y2 = OBJECT_IZZ - sum_x2
    return (sum_y2 + OBJECT_OUT_OF_PLANE_MOMENT, sum_x2 + OBJECT_OUT_OF_PLANE_MOMENT,
            OBJECT_IZZ)


OBJECT_INERTIA = _object_inertia()


# --- gripper --------------------------------------------------------------------------

def _pad_force() -> float:
    """|f_N1| = L_S |S| / L, Eq. (B.1) [N]."""
    return SPRING_LOCATION * abs(SPRING_LOAD) / GRIPPER_ARM_LENGTH


def _spring_reference() -> float:
    """Prismatic spring reference so spring + finger-1 weight press |f_N1| at the gap.

    The joint coordinate is zero at the design gap (the plate thickness): the top pad's
    face is then PLATE_THICKNESS above the bottom pad's.
    """
    spring_force = _pad_force() - (TOP_CARRIER_MASS + TOP_PAD_MASS) * GRAVITY
    return -spring_force / SPRING_STIFFNESS


def _hydro_properties(indent: str) -> str:
    return (
        f"{indent}  <drake:compliant_hydroelastic/>\n"
        f"{indent}  <drake:hydroelastic_modulus>{number(PAD_HYDROELASTIC_MODULUS)}"
        f"</drake:hydroelastic_modulus>\n"
        f"{indent}  <drake:mesh_resolution_hint>{number(PAD_RESOLUTION_HINT)}"
        f"</drake:mesh_resolution_hint>\n"
        f"{indent}  <drake:hunt_crossley_dissipation>{number(PAD_HUNT_CROSSLEY_DISSIPATION)}"
        f"</drake:hunt_crossley_dissipation>\n"
        f"{indent}  <drake:mu_dynamic>{number(DEFAULT_FRICTION)}</drake:mu_dynamic>\n"
        f"{indent}  <drake:mu_static>{number(DEFAULT_FRICTION)}</drake:mu_static>\n"
    )


@dataclasses.dataclass(frozen=True)
class _Part:
    name: str
    mass: float
    centre: tuple
    shape: str  # "box" or "cylinder"
    size: tuple  # box size, or (radius, length) of a z-axis cylinder

    def inertia(self) -> np.ndarray:
        if self.shape == "box":
            return box_inertia(self.mass, self.size)
        return cylinder_inertia(self.mass, self.size[0], self.size[1], "z")

    def geometry(self) -> str:
        if self.shape == "box":
            return box_geometry(self.size)
        return cylinder_geometry(*self.size)


def _gripper_base_parts() -> list[_Part]:
    x_pad = GRIPPER_PAD_OFFSET
    hinge_x = x_pad - GRIPPER_ARM_LENGTH  # the finger-1 arm hinge, L behind the pad
    m = GRIPPER_PART_MASSES
    return [
        _Part("mount", m["mount"], (0.006, 0.0, 0.0), "box", (0.012, 0.08, 0.08)),
        _Part("hinge_block", m["hinge_block"], (hinge_x - 0.02, 0.0, 0.012), "box",
              (0.04, 0.04, 0.05)),
        _Part("lower_arm", m["lower_arm"], ((hinge_x + x_pad + 0.02) / 2, 0.0,
                                            -PAD_THICKNESS - 0.003), "box",
              (x_pad + 0.02 - hinge_x, 0.03, 0.006)),
        _Part("bottom_pad", m["bottom_pad"], (x_pad, 0.0, -PAD_THICKNESS / 2), "cylinder",
              (PAD_RADIUS, PAD_THICKNESS)),
    ]


def _gripper_sdf() -> str:
    out = [header(
        "pinch_gripper",
        "  The lightweight passive pinch gripper of thesis Fig. 4.8-4.9 / App. B (0.25 kg).\n"
        "  Frame G (gripper_base): origin at the flange, +x along the flange axis, +z the\n"
        "  pad normal. pad_center is the finger contact frame (bottom pad face centre).\n"
        f"  Finger-1 force at the {PLATE_THICKNESS * 1e3:g} mm gap: L_S |S| / L = "
        f"{_pad_force():.4f} N (Eq. B.1).\n", generator=GENERATOR)]
    metal, rubber = (0.55, 0.57, 0.6, 1.0), (0.1, 0.1, 0.1, 1.0)
    parts = _gripper_base_parts()
    mass, com, inertia = composite_inertia([(p.mass, p.centre, p.inertia()) for p in parts])
    out.append("    <link name=\"gripper_base\">\n")
    out.append(inertial(mass, com, inertia))
    for p in parts:
        colour = rubber if p.name == "bottom_pad" else metal
        out.append(visual(f"{p.name}_visual", (*p.centre, 0, 0, 0), p.geometry(), colour))
    # Only the pads collide: the plate lies between them, 6 mm clear of the lower arm, and
    # cannot reach the mount (a structure collision shape without a hydroelastic
    # representation would also break contact_model = "hydroelastic").
    pad = parts[-1]
    out.append(collision("bottom_pad_collision", (*pad.centre, 0, 0, 0), pad.geometry(),
                          _hydro_properties("      ")))
    out.append("    </link>\n")
    out.append(
        "    <frame name=\"pad_center\" attached_to=\"gripper_base\">\n"
        f"      <pose relative_to=\"gripper_base\">"
        f"{vector(GRIPPER_PAD_OFFSET, 0, 0, 0, 0, FINGER_FRAME_YAW)}</pose>\n"
        "    </frame>\n"
    )
    # Finger-1 carrier: distal end of the hinged arm; frame at the top pad's face centre.
    arm_len = 0.10
    carrier = _Part("upper_arm", TOP_CARRIER_MASS, (-arm_len / 2 + 0.01, 0.0,
                                                    PAD_THICKNESS + 0.003), "box",
                    (arm_len, 0.03, 0.006))
    out.append("    <link name=\"top_pad_carrier\">\n")
    out.append(f"      <pose relative_to=\"pad_center\">{vector(0, 0, PLATE_THICKNESS, 0, 0, 0)}"
               "</pose>\n")
    out.append(inertial(carrier.mass, carrier.centre, carrier.inertia()))
    out.append(visual("upper_arm_visual", (*carrier.centre, 0, 0, 0), carrier.geometry(),
                       metal))
    out.append("    </link>\n")
    spring_ref = _spring_reference()
    out.append(
        "    <joint name=\"finger1_slide\" type=\"prismatic\">\n"
        "      <pose relative_to=\"pad_center\">0 0 0 0 0 0</pose>\n"
        "      <parent>gripper_base</parent>\n"
        "      <child>top_pad_carrier</child>\n"
        "      <axis>\n"
        "        <xyz>0 0 1</xyz>\n"
        f"        <limit><lower>{number(0.0005 - PLATE_THICKNESS)}</lower>"
        f"<upper>{number(0.03 - PLATE_THICKNESS)}</upper><effort>0</effort></limit>\n"
        f"        <dynamics><damping>1</damping><spring_reference>{number(spring_ref)}"
        f"</spring_reference><spring_stiffness>{number(SPRING_STIFFNESS)}</spring_stiffness>"
        "</dynamics>\n"
        "      </axis>\n"
        "    </joint>\n"
    )
    # Finger-1 pad: tilts freely about its face centre (App. B: the hinge is at the pad).
    pad_centre = (0.0, 0.0, PAD_THICKNESS / 2)
    pad_inertia = cylinder_inertia(TOP_PAD_MASS, PAD_RADIUS, PAD_THICKNESS, "z")
    geometry = cylinder_geometry(PAD_RADIUS, PAD_THICKNESS)
    out.append("    <link name=\"top_pad\">\n")
    out.append("      <pose relative_to=\"top_pad_carrier\">0 0 0 0 0 0</pose>\n")
    out.append(inertial(TOP_PAD_MASS, (0, 0, 0), pad_inertia))
    out.append(visual("top_pad_visual", (*pad_centre, 0, 0, 0), geometry, rubber))
    out.append(collision("top_pad_collision", (*pad_centre, 0, 0, 0), geometry,
                          _hydro_properties("      ")))
    out.append("    </link>\n")
    out.append(
        "    <joint name=\"finger1_hinge\" type=\"universal\">\n"
        "      <pose relative_to=\"top_pad_carrier\">0 0 0 0 0 0</pose>\n"
        "      <parent>top_pad_carrier</parent>\n"
        "      <child>top_pad</child>\n"
        "      <axis><xyz>1 0 0</xyz><limit><effort>0</effort></limit>"
        "<dynamics><damping>0.0001</damping></dynamics></axis>\n"
        "      <axis2><xyz>0 1 0</xyz><limit><effort>0</effort></limit>"
        "<dynamics><damping>0.0001</damping></dynamics></axis2>\n"
        "    </joint>\n"
    )
    out.append(FOOTER)
    return "".join(out)


# --- object ---------------------------------------------------------------------------

def _object_sdf() -> str:
    ixx, iyy, izz = OBJECT_INERTIA
    out = [header(
        "laminar_object",
        "  The laminar object of thesis Table 4.2: 0.12 m x 0.09 m, 0.049 kg, Izz = 2.78e-4\n"
        "  kg m^2 about the CM (kept; Ixx, Iyy from a marker tree, see the generator).\n"
        "  Body frame B at the CM, x along the 0.12 m side, z the plate normal.\n",
        generator=GENERATOR)]
    size = (*OBJECT_SIZE, PLATE_THICKNESS)
    out.append("    <link name=\"object\">\n")
    out.append(inertial(OBJECT_MASS, (0, 0, 0), np.diag([ixx, iyy, izz])))
    out.append(visual("plate_visual", (0, 0, 0, 0, 0, 0), box_geometry(size),
                       (0.9, 0.55, 0.15, 0.9)))
    for k, (x, y) in enumerate(((0.05, 0.035), (-0.05, 0.035), (-0.05, -0.035),
                                (0.02, -0.035))):
        out.append(visual(f"marker{k}", (x, y, 0.0065, 0, 0, 0),
                           "<geometry><sphere><radius>0.005</radius></sphere></geometry>",
                           (0.85, 0.85, 0.85, 1.0)))
    props = (
        "        <drake:rigid_hydroelastic/>\n"
        f"        <drake:mu_dynamic>{number(DEFAULT_FRICTION)}</drake:mu_dynamic>\n"
        f"        <drake:mu_static>{number(DEFAULT_FRICTION)}</drake:mu_static>\n"
    )
    out.append(collision("plate_collision", (0, 0, 0, 0, 0, 0), box_geometry(size), props))
    out.append("    </link>\n")
    out.append(FOOTER)
    return "".join(out)


def generate_models() -> dict[str, str]:
    """File name -> SDFormat text of the pinch gripper and the laminar object."""
    return {"pinch_gripper.sdf": _gripper_sdf(), "laminar_object.sdf": _object_sdf()}
