"""Generate the SDFormat models of the simulated ERIN pinch station (``models/*.sdf``).

The model files are data, but the numbers in them are derived, so the derivation lives
here as code and the files are its output. Regenerate after a change with::

    python -m hardware_sim.common.model_sources          # rewrites models/{wam7,pinch_gripper,
                                                  #   laminar_object}.sdf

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
from pathlib import Path

import numpy as np

from drake_slide.atomic import atomic_path

__all__ = [
    "DH_TABLE",
    "GRIPPER_PAD_OFFSET",
    "OBJECT_INERTIA",
    "PLATE_THICKNESS",
    "generate_models",
    "write_models",
]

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


# --- helpers --------------------------------------------------------------------------

def _fmt(x: float) -> str:
    """The shortest decimal that round-trips the double exactly (pi/2 stays pi/2)."""
    if x == 0:
        return "0"
    return repr(float(x))


def _vec(*xs) -> str:
    return " ".join(_fmt(float(x)) for x in xs)


def _cylinder_inertia(mass: float, radius: float, length: float, axis: str) -> np.ndarray:
    """Inertia of a solid cylinder about its centre, long axis ``axis`` [kg m^2]."""
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12.0
    diag = {"x": (axial, transverse, transverse), "y": (transverse, axial, transverse),
            "z": (transverse, transverse, axial)}[axis]
    return np.diag(diag)


def _box_inertia(mass: float, size) -> np.ndarray:
    sx, sy, sz = size
    return np.diag([mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12,
                    mass * (sx**2 + sy**2) / 12])


def _composite(parts) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of rigid parts (mass, centre, I_centre)."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * np.asarray(c, float) for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        d = np.asarray(c, float) - com
        inertia += i_c + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _inertial(mass: float, com, inertia: np.ndarray, indent: str = "      ") -> str:
    i = inertia
    return (
        f"{indent}<inertial>\n"
        f"{indent}  <pose>{_vec(*com)} 0 0 0</pose>\n"
        f"{indent}  <mass>{_fmt(mass)}</mass>\n"
        f"{indent}  <inertia>\n"
        f"{indent}    <ixx>{_fmt(i[0, 0])}</ixx><ixy>{_fmt(i[0, 1])}</ixy>"
        f"<ixz>{_fmt(i[0, 2])}</ixz>\n"
        f"{indent}    <iyy>{_fmt(i[1, 1])}</iyy><iyz>{_fmt(i[1, 2])}</iyz>"
        f"<izz>{_fmt(i[2, 2])}</izz>\n"
        f"{indent}  </inertia>\n"
        f"{indent}</inertial>\n"
    )


_AXIS_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


def _cylinder_geometry(radius: float, length: float) -> str:
    return (f"<geometry><cylinder><radius>{_fmt(radius)}</radius>"
            f"<length>{_fmt(length)}</length></cylinder></geometry>")


def _box_geometry(size) -> str:
    return f"<geometry><box><size>{_vec(*size)}</size></box></geometry>"


def _visual(name: str, pose, geometry: str, rgba, indent="      ") -> str:
    return (f"{indent}<visual name=\"{name}\">\n"
            f"{indent}  <pose>{_vec(*pose)}</pose>\n"
            f"{indent}  {geometry}\n"
            f"{indent}  <material><diffuse>{_vec(*rgba)}</diffuse></material>\n"
            f"{indent}</visual>\n")


def _collision(name: str, pose, geometry: str, properties: str = "", indent="      ") -> str:
    props = ""
    if properties:
        props = f"{indent}  <drake:proximity_properties>\n{properties}" \
                f"{indent}  </drake:proximity_properties>\n"
    return (f"{indent}<collision name=\"{name}\">\n"
            f"{indent}  <pose>{_vec(*pose)}</pose>\n"
            f"{indent}  {geometry}\n{props}"
            f"{indent}</collision>\n")


def _header(name: str, comment: str) -> str:
    return (
        "<?xml version=\"1.0\"?>\n"
        f"<!-- GENERATED by hardware_sim/model_sources.py; do not edit by hand.\n{comment}"
        "-->\n"
        "<sdf version=\"1.9\" xmlns:drake=\"http://drake.mit.edu\">\n"
        f"  <model name=\"{name}\">\n"
    )


_FOOTER = "  </model>\n</sdf>\n"


# --- WAM ------------------------------------------------------------------------------

def _wam_sdf() -> str:
    out = [_header(
        "wam7",
        "  Barrett WAM 7-DOF. Link frames are the Spong DH frames of the WAM manual; the\n"
        "  model frame wam_base is DH frame 0 (at the shoulder). Masses and COMs from\n"
        "  libbarrett wam7w.conf; inertias of solid cylinders of those masses (see the\n"
        "  generator's docstring). Limits: manual Table 6 (position), continuous joint\n"
        "  torque (effort), theoretical no-load speed (velocity).\n",
    )]
    grey, dark = (0.75, 0.75, 0.78, 1.0), (0.25, 0.25, 0.28, 1.0)
    # The fixed base: pedestal housing below the shoulder (visual only; welded).
    out.append("    <link name=\"wam_base\">\n")
    out.append(_inertial(10.0, (0, 0, -0.31), _box_inertia(10.0, (0.2, 0.2, 0.07))))
    out.append(_visual("base_plate", (0, 0, -0.31, 0, 0, 0), _box_geometry((0.2, 0.2, 0.07)),
                       dark))
    out.append("    </link>\n")
    parent = "wam_base"
    for i, ((a, alpha, d), mass, com, (axis, radius, length)) in enumerate(
        zip(DH_TABLE, LINK_MASSES, LINK_COMS, LINK_CYLINDERS), start=1
    ):
        name = f"wam_link{i}"
        inertia = _cylinder_inertia(mass, radius, length, axis)
        rpy = _AXIS_RPY[axis]
        out.append(f"    <link name=\"{name}\">\n")
        out.append(f"      <pose relative_to=\"{parent}\">{_vec(a, 0, d, alpha, 0, 0)}</pose>\n")
        out.append(_inertial(mass, com, inertia))
        geometry = _cylinder_geometry(radius, length)
        out.append(_visual(f"{name}_visual", (*com, *rpy), geometry,
                           grey if i % 2 else dark))
        out.append(_collision(f"{name}_collision", (*com, *rpy), geometry))
        out.append("    </link>\n")
        low, high = POSITION_LIMITS[i - 1]
        out.append(
            f"    <joint name=\"wam_joint{i}\" type=\"revolute\">\n"
            f"      <pose relative_to=\"{parent}\">0 0 0 0 0 0</pose>\n"
            f"      <parent>{parent}</parent>\n"
            f"      <child>{name}</child>\n"
            f"      <axis>\n"
            f"        <xyz>0 0 1</xyz>\n"
            f"        <limit><lower>{_fmt(low)}</lower><upper>{_fmt(high)}</upper>"
            f"<effort>{_fmt(EFFORT_LIMITS[i - 1])}</effort>"
            f"<velocity>{_fmt(VELOCITY_LIMITS[i - 1])}</velocity></limit>\n"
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
    out.append(_FOOTER)
    return "".join(out)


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
        f"{indent}  <drake:hydroelastic_modulus>{_fmt(PAD_HYDROELASTIC_MODULUS)}"
        f"</drake:hydroelastic_modulus>\n"
        f"{indent}  <drake:mesh_resolution_hint>{_fmt(PAD_RESOLUTION_HINT)}"
        f"</drake:mesh_resolution_hint>\n"
        f"{indent}  <drake:hunt_crossley_dissipation>{_fmt(PAD_HUNT_CROSSLEY_DISSIPATION)}"
        f"</drake:hunt_crossley_dissipation>\n"
        f"{indent}  <drake:mu_dynamic>{_fmt(DEFAULT_FRICTION)}</drake:mu_dynamic>\n"
        f"{indent}  <drake:mu_static>{_fmt(DEFAULT_FRICTION)}</drake:mu_static>\n"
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
            return _box_inertia(self.mass, self.size)
        return _cylinder_inertia(self.mass, self.size[0], self.size[1], "z")

    def geometry(self) -> str:
        if self.shape == "box":
            return _box_geometry(self.size)
        return _cylinder_geometry(*self.size)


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
    out = [_header(
        "pinch_gripper",
        "  The lightweight passive pinch gripper of thesis Fig. 4.8-4.9 / App. B (0.25 kg).\n"
        "  Frame G (gripper_base): origin at the flange, +x along the flange axis, +z the\n"
        "  pad normal. pad_center is the finger contact frame (bottom pad face centre).\n"
        f"  Finger-1 force at the {PLATE_THICKNESS * 1e3:g} mm gap: L_S |S| / L = "
        f"{_pad_force():.4f} N (Eq. B.1).\n",
    )]
    metal, rubber = (0.55, 0.57, 0.6, 1.0), (0.1, 0.1, 0.1, 1.0)
    parts = _gripper_base_parts()
    mass, com, inertia = _composite([(p.mass, p.centre, p.inertia()) for p in parts])
    out.append("    <link name=\"gripper_base\">\n")
    out.append(_inertial(mass, com, inertia))
    for p in parts:
        colour = rubber if p.name == "bottom_pad" else metal
        out.append(_visual(f"{p.name}_visual", (*p.centre, 0, 0, 0), p.geometry(), colour))
    # Only the pads collide: the plate lies between them, 6 mm clear of the lower arm, and
    # cannot reach the mount (a structure collision shape without a hydroelastic
    # representation would also break contact_model = "hydroelastic").
    pad = parts[-1]
    out.append(_collision("bottom_pad_collision", (*pad.centre, 0, 0, 0), pad.geometry(),
                          _hydro_properties("      ")))
    out.append("    </link>\n")
    out.append(
        "    <frame name=\"pad_center\" attached_to=\"gripper_base\">\n"
        f"      <pose relative_to=\"gripper_base\">"
        f"{_vec(GRIPPER_PAD_OFFSET, 0, 0, 0, 0, FINGER_FRAME_YAW)}</pose>\n"
        "    </frame>\n"
    )
    # Finger-1 carrier: distal end of the hinged arm; frame at the top pad's face centre.
    arm_len = 0.10
    carrier = _Part("upper_arm", TOP_CARRIER_MASS, (-arm_len / 2 + 0.01, 0.0,
                                                    PAD_THICKNESS + 0.003), "box",
                    (arm_len, 0.03, 0.006))
    out.append("    <link name=\"top_pad_carrier\">\n")
    out.append(f"      <pose relative_to=\"pad_center\">{_vec(0, 0, PLATE_THICKNESS, 0, 0, 0)}"
               "</pose>\n")
    out.append(_inertial(carrier.mass, carrier.centre, carrier.inertia()))
    out.append(_visual("upper_arm_visual", (*carrier.centre, 0, 0, 0), carrier.geometry(),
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
        f"        <limit><lower>{_fmt(0.0005 - PLATE_THICKNESS)}</lower>"
        f"<upper>{_fmt(0.03 - PLATE_THICKNESS)}</upper><effort>0</effort></limit>\n"
        f"        <dynamics><damping>1</damping><spring_reference>{_fmt(spring_ref)}"
        f"</spring_reference><spring_stiffness>{_fmt(SPRING_STIFFNESS)}</spring_stiffness>"
        "</dynamics>\n"
        "      </axis>\n"
        "    </joint>\n"
    )
    # Finger-1 pad: tilts freely about its face centre (App. B: the hinge is at the pad).
    pad_centre = (0.0, 0.0, PAD_THICKNESS / 2)
    pad_inertia = _cylinder_inertia(TOP_PAD_MASS, PAD_RADIUS, PAD_THICKNESS, "z")
    geometry = _cylinder_geometry(PAD_RADIUS, PAD_THICKNESS)
    out.append("    <link name=\"top_pad\">\n")
    out.append("      <pose relative_to=\"top_pad_carrier\">0 0 0 0 0 0</pose>\n")
    out.append(_inertial(TOP_PAD_MASS, (0, 0, 0), pad_inertia))
    out.append(_visual("top_pad_visual", (*pad_centre, 0, 0, 0), geometry, rubber))
    out.append(_collision("top_pad_collision", (*pad_centre, 0, 0, 0), geometry,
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
    out.append(_FOOTER)
    return "".join(out)


# --- object ---------------------------------------------------------------------------

def _object_sdf() -> str:
    ixx, iyy, izz = OBJECT_INERTIA
    out = [_header(
        "laminar_object",
        "  The laminar object of thesis Table 4.2: 0.12 m x 0.09 m, 0.049 kg, Izz = 2.78e-4\n"
        "  kg m^2 about the CM (kept; Ixx, Iyy from a marker tree, see the generator).\n"
        "  Body frame B at the CM, x along the 0.12 m side, z the plate normal.\n",
    )]
    size = (*OBJECT_SIZE, PLATE_THICKNESS)
    out.append("    <link name=\"object\">\n")
    out.append(_inertial(OBJECT_MASS, (0, 0, 0), np.diag([ixx, iyy, izz])))
    out.append(_visual("plate_visual", (0, 0, 0, 0, 0, 0), _box_geometry(size),
                       (0.9, 0.55, 0.15, 0.9)))
    for k, (x, y) in enumerate(((0.05, 0.035), (-0.05, 0.035), (-0.05, -0.035),
                                (0.02, -0.035))):
        out.append(_visual(f"marker{k}", (x, y, 0.0065, 0, 0, 0),
                           "<geometry><sphere><radius>0.005</radius></sphere></geometry>",
                           (0.85, 0.85, 0.85, 1.0)))
    props = (
        "        <drake:rigid_hydroelastic/>\n"
        f"        <drake:mu_dynamic>{_fmt(DEFAULT_FRICTION)}</drake:mu_dynamic>\n"
        f"        <drake:mu_static>{_fmt(DEFAULT_FRICTION)}</drake:mu_static>\n"
    )
    out.append(_collision("plate_collision", (0, 0, 0, 0, 0, 0), _box_geometry(size), props))
    out.append("    </link>\n")
    out.append(_FOOTER)
    return "".join(out)


# --- entry points ---------------------------------------------------------------------

def generate_models() -> dict[str, str]:
    """File name -> SDFormat text of every generated model."""
    return {
        "wam7.sdf": _wam_sdf(),
        "pinch_gripper.sdf": _gripper_sdf(),
        "laminar_object.sdf": _object_sdf(),
    }


def write_models(directory: str | Path, models: dict[str, str] | None = None) -> list[Path]:
    """Write ``models`` (file name -> text; default: every model generated here) into
    ``directory``, atomically file by file."""
    directory = Path(directory)
    written = []
    for name, text in (generate_models() if models is None else models).items():
        path = directory / name
        with atomic_path(path) as tmp:
            tmp.write_text(text)
        written.append(path)
    return written


def main() -> None:
    from drake_slide.resources import models_dir

    for path in write_models(models_dir()):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
