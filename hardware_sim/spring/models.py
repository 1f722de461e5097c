"""Models of the chapter-5 spring station: the Allegro hand, a table and the extruded object.

The files ``models/allegro_hand_right.sdf``, ``models/spring_table.sdf``,
``models/extruded_object.sdf`` and ``models/extruded_object.obj`` are this module's
output; regenerate with ``python -m hardware_sim.spring.models`` (``tests/test_spring_
station.py`` checks that the committed files equal it). Every number comes from
``shared/spec/hardware-facts.md`` section 2 unless it is marked as a choice.

* **Allegro hand v4, right** (``allegro_hand_right.sdf``): 16 revolute joints. Index
  (joints 0-3), middle (4-7) and ring (8-11) fingers have their bases at y = +0.0435, 0,
  -0.0435 of the palm frame ``allegro_palm`` (origin at the top of the palm, fingers
  along +z, palm normal x), the outer two rolled -5 / +5 deg about x; link lengths
  0.0164, 0.054, 0.0384 and 0.0267 to the tip-sphere centre; the thumb (12-15) has its
  base at (-0.0182, 0.019333, -0.045987), the 12->13 offset (-0.027, 0.005, 0.0399) and
  links 0.0177, 0.0514, 0.0423. Joint limits, the 0.7 N m effort limit, the 0.015
  N m s/rad damping and the link masses are the facts'. *Not in the facts* (choices,
  following the public URDF's convention as we recall it): joint 0 of a finger turns
  about the finger's long axis z, joints 1-3 about y (positive flexes the tip towards
  +x, the palm side); the thumb base has the palm's orientation (it is only parked in
  this station), joint 12 turns about -x, 13 about z, 14 and 15 about y. Link inertias
  are solid cylinders (radius 9.8 mm, the fingers' half width) of the facts' masses
  along each link; the palm is the facts' 0.0408 x 0.113 x 0.095 m box of 0.4154 kg.
  Contact geometry: only the fingertip spheres of radius 12 mm (point contact,
  penalty stiffness 5e4 N/m); the links are visual only. Frames ``<finger>_tip`` sit at the sphere
  centres; ``hand_mount`` is the palm's bottom face centre, z along the fingers, welded
  to the WAM flange (``tool_mount``) in place of the pinch gripper.
* **Table** (``spring_table.sdf``): a fixed 0.6 x 0.6 x 0.05 m box whose top face is the
  model frame's z = 0 (point contact; choice).
* **Extruded object** (``extruded_object.sdf`` + ``.obj``): the waisted shape of
  ``drake_slide.extruded_object`` extruded ``OBJECT_DEPTH`` = 0.06 m along its
  out-of-plane axis z_B. The planar model's contact point p_fi is a point *on* the
  model's side; a fingertip is a 12 mm sphere. So that the sphere *centre* (the point the
  hand's encoders and forward kinematics give, and the point of the programmed spring)
  moves exactly on the model's side, the physical side is the model's side offset
  inward by the fingertip radius along the normal (the model's curvature radius is >=
  0.26 m, so the offset is smooth); the base is that outline cut at y_B = 0. The cap is
  never touched. Mass: the thesis' weight 10.1 N (Sec. 5.7.3.1) / 9.81 m/s^2 = 1.0296
  kg; inertia of that mass as a uniform prism of the physical outline (density 1.12e3
  kg/m^3, about acrylic's), computed by polygon moments. The OBJ mesh is the visual.
  Collision (all point contact, chosen for speed and because every contact is then a
  sphere on a flat face): each side is a stack of 4 mm-tall thin boxes whose outer
  faces are chords of the offset side (sagitta < 20 um, normals step by ~1 deg); the
  base touches the table only through four 2 mm spheres at its ends, the thesis' two
  external line contacts each approximated by its end points (Sec. 5.1). (Hydroelastic
  compliant fingertips on the rigid mesh were measured first: ~10 ms per step, 5x
  the point-contact cost.)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drake_slide.extruded_object import ExtrudedObject
from hardware_sim.common.sdf import FOOTER as _FOOTER
from hardware_sim.common.sdf import box_geometry as _box_geometry
from hardware_sim.common.sdf import box_inertia as _box_inertia
from hardware_sim.common.sdf import collision as _collision
from hardware_sim.common.sdf import cylinder_geometry as _cylinder_geometry
from hardware_sim.common.sdf import cylinder_inertia as _cylinder_inertia
from hardware_sim.common.sdf import header as _sdf_header
from hardware_sim.common.sdf import inertial as _inertial
from hardware_sim.common.sdf import number as _fmt
from hardware_sim.common.sdf import vector as _vec
from hardware_sim.common.sdf import visual as _visual
from hardware_sim.common.sdf import write_model_files

__all__ = [
    "FINGERS",
    "FINGERTIP_RADIUS",
    "FINGER_LINK_LENGTHS",
    "FINGER_LIMITS",
    "FINGER_MASSES",
    "HAND_URL",
    "JOINT_DAMPING",
    "JOINT_EFFORT",
    "OBJECT_DEPTH",
    "OBJECT_MASS",
    "OBJECT_URL",
    "PALM_MASS",
    "PALM_SIZE",
    "TABLE_URL",
    "THUMB_LIMITS",
    "THUMB_MASSES",
    "generate_models",
    "object_outline",
    "object_mass_properties",
    "write_models",
]

HAND_URL = "package://drake_slide/allegro_hand_right.sdf"
TABLE_URL = "package://drake_slide/spring_table.sdf"
OBJECT_URL = "package://drake_slide/extruded_object.sdf"

# --- Allegro hand (hardware-facts section 2) -------------------------------------------
FINGERTIP_RADIUS = 0.012  # [m]
# Joint-to-joint lengths of index/middle/ring, the last to the tip-sphere centre [m].
FINGER_LINK_LENGTHS = (0.0164, 0.054, 0.0384, 0.0267)
FINGER_BASE_Y = {"index": 0.0435, "middle": 0.0, "ring": -0.0435}
# Roll of the finger bases about the palm x axis [rad] (outer two rolled -+5 deg).
FINGER_BASE_ROLL = {"index": -0.0873, "middle": 0.0, "ring": 0.0873}
FINGER_FIRST_JOINT = {"index": 0, "middle": 4, "ring": 8, "thumb": 12}
FINGERS = ("index", "middle", "ring", "thumb")
FINGER_LIMITS = ((-0.47, 0.47), (-0.196, 1.61), (-0.174, 1.709), (-0.227, 1.618))
THUMB_LIMITS = ((0.263, 1.396), (-0.105, 1.163), (-0.189, 1.644), (-0.162, 1.719))
THUMB_BASE = (-0.0182, 0.019333, -0.045987)
THUMB_OFFSET_12_13 = (-0.027, 0.005, 0.0399)
THUMB_LINK_LENGTHS = (0.0177, 0.0514, 0.0423)
JOINT_EFFORT = 0.7  # [N m]
JOINT_DAMPING = 0.015  # [N m s/rad]
PALM_MASS = 0.4154  # [kg]
PALM_SIZE = (0.0408, 0.113, 0.095)  # [m]
PALM_BOX_CENTER = (-0.0093, 0.0, -0.0475)  # box centre in the palm frame [m]
FINGER_MASSES = (0.0119, 0.065, 0.0355, 0.0264)  # [kg] links 0-3
THUMB_MASSES = (0.0176, 0.0119, 0.038, 0.0556)  # [kg] links 12-15
LINK_RADIUS = 0.0098  # cylinder radius of a finger link (choice: half the width) [m]
# Fingertip contact (choices, measured in tests/test_spring_station.py): point contact
# stiff enough that the sphere centre sinks < 0.2 mm under 10 N.
FINGERTIP_CONTACT_STIFFNESS = 5.0e4  # point contact penalty stiffness [N/m]
FINGERTIP_DISSIPATION = 5.0  # Hunt-Crossley [s/m]

# --- table and object --------------------------------------------------------------------
TABLE_SIZE = (0.6, 0.6, 0.05)  # [m] (choice)
TABLE_DISSIPATION = 5.0  # [s/m]
OBJECT_DEPTH = 0.06  # extrusion length along z_B [m] (choice)
GRAVITY = 9.81  # [m/s^2] Drake's default
OBJECT_WEIGHT = 10.1  # [N] Sec. 5.7.3.1
OBJECT_MASS = OBJECT_WEIGHT / GRAVITY  # 1.0296 kg
# Default friction written in the files; the station overrides it from the scenario.
DEFAULT_FRICTION = 1.0


def object_outline(obj: ExtrudedObject | None = None, *, radius: float = FINGERTIP_RADIUS,
                   samples: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """The physical cross-section: the model's sides offset inward by ``radius``.

    Returns (left, right, cap) stacked as an outline polygon (N, 2) in B, counter-
    clockwise, and the model heights of the side samples. The base is the cut y_B = 0.
    """
    obj = ExtrudedObject() if obj is None else obj
    y = np.linspace(0.0, obj.side_height, samples)
    sides = []
    for finger in (1, 2):
        points = obj.contact_point(finger, y) + radius * obj.normal(finger, y)
        # Cut at y_B = 0: keep points at or above, starting with the interpolated crossing.
        above = points[:, 1] >= 0.0
        first = int(np.argmax(above))
        if first > 0:
            a, b = points[first - 1], points[first]
            s = -a[1] / (b[1] - a[1])
            start = a + s * (b - a)
            points = np.vstack([start, points[first:]])
        sides.append(points)
    left, right = sides
    # Cap: the model's cap lowered by the radius (never touched by a finger).
    model_outline = obj.outline(samples)
    n_side = samples
    cap = model_outline[n_side:-n_side - 1].copy()
    cap[:, 1] -= radius
    cap = cap[(cap[:, 0] > left[-1, 0]) & (cap[:, 0] < right[-1, 0])]
    polygon = np.vstack([right, cap, left[::-1]])
    return polygon, y


def _polygon_moments(poly: np.ndarray):
    """Area, centroid and second moments (Ixx = int y^2, Iyy = int x^2, Ixy) about it."""
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = 0.5 * cross.sum()
    cx = ((x + x1) * cross).sum() / (6 * area)
    cy = ((y + y1) * cross).sum() / (6 * area)
    iyy = ((x * x + x * x1 + x1 * x1) * cross).sum() / 12  # int x^2 about the origin
    ixx = ((y * y + y * y1 + y1 * y1) * cross).sum() / 12  # int y^2
    ixy = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * cross).sum() / 24
    return (area, np.array([cx, cy]), ixx - area * cy * cy, iyy - area * cx * cx,
            ixy - area * cx * cy)


def object_mass_properties(obj: ExtrudedObject | None = None):
    """Mass [kg], centre of mass in B [m] and inertia about it in B [kg m^2] (3 x 3)."""
    poly, _ = object_outline(obj)
    area, c, sxx, syy, sxy = _polygon_moments(poly)  # sxx = int y^2 dA etc., about c
    density = OBJECT_MASS / (area * OBJECT_DEPTH)
    m = OBJECT_MASS
    ext = m * OBJECT_DEPTH**2 / 12  # int z^2 dm over the extrusion
    per_area = density * OBJECT_DEPTH
    iy2, ix2, ixy = per_area * sxx, per_area * syy, per_area * sxy
    inertia = np.array([[iy2 + ext, -ixy, 0.0], [-ixy, ix2 + ext, 0.0],
                        [0.0, 0.0, ix2 + iy2]])
    return m, np.array([c[0], c[1], 0.0]), inertia, density


SIDE_BOX_HEIGHT = 0.004  # model-height span of one side box [m]
SIDE_BOX_THICKNESS = 0.01  # [m]


def side_boxes(obj: ExtrudedObject | None = None):
    """(centre (2,), yaw [rad], chord length [m]) of the side boxes, both sides, in B."""
    obj = ExtrudedObject() if obj is None else obj
    low = max(obj.min_contact_height - 0.004, 0.0)
    count = int(np.ceil((obj.side_height - low) / SIDE_BOX_HEIGHT))
    y = np.linspace(low, obj.side_height, count + 1)
    boxes = []
    for finger in (1, 2):
        points = obj.contact_point(finger, y) + FINGERTIP_RADIUS * obj.normal(finger, y)
        for a, b in zip(points[:-1], points[1:]):
            d = (b - a) / np.linalg.norm(b - a)
            inward = np.array([d[1], -d[0]]) if finger == 1 else np.array([-d[1], d[0]])
            center = 0.5 * (a + b) + 0.5 * SIDE_BOX_THICKNESS * inward
            yaw = math.atan2(d[1], d[0]) - math.pi / 2
            boxes.append((center, yaw, float(np.linalg.norm(b - a))))
    return boxes


def _base_extent() -> tuple[float, float]:
    poly, _ = object_outline()
    base = poly[np.abs(poly[:, 1]) < 1e-12]
    return float(base[:, 0].min()), float(base[:, 0].max())


BASE_SPHERE_RADIUS = 0.002  # [m]
BASE_CONTACT_STIFFNESS = 2.0e5  # point contact penalty stiffness [N/m]


def base_contact_points() -> list[tuple[float, float]]:
    """(x_B, z_B) of the four base spheres: the base's ends, 2 mm in from its edges."""
    left, right = _base_extent()
    inset = BASE_SPHERE_RADIUS
    half = OBJECT_DEPTH / 2 - inset
    return [(left + inset, -half), (left + inset, half), (right - inset, -half),
            (right - inset, half)]


def _base_properties(indent: str) -> str:
    return (
        f"{indent}  <drake:point_contact_stiffness>{_fmt(BASE_CONTACT_STIFFNESS)}"
        f"</drake:point_contact_stiffness>\n"
        f"{indent}  <drake:hunt_crossley_dissipation>{_fmt(TABLE_DISSIPATION)}"
        f"</drake:hunt_crossley_dissipation>\n" + _friction_properties(indent)
    )


def _obj_mesh(poly: np.ndarray) -> str:
    """OBJ text of the outline extruded over z in [-depth/2, depth/2], outward faces."""
    n = poly.shape[0]
    half = OBJECT_DEPTH / 2
    lines = ["# GENERATED by hardware_sim/spring/models.py; do not edit by hand.",
             "# The extruded object's physical outline (model side offset inward by the",
             "# fingertip radius) extruded along z_B; units m, frame B."]
    for z in (-half, half):
        for x, y in poly:
            lines.append(f"v {x:.9f} {y:.9f} {z:.9f}")
    c = poly.mean(axis=0)
    lines.append(f"v {c[0]:.9f} {c[1]:.9f} {-half:.9f}")
    lines.append(f"v {c[0]:.9f} {c[1]:.9f} {half:.9f}")
    back, front = 2 * n + 1, 2 * n + 2  # 1-based centre vertices
    for i in range(n):
        j = (i + 1) % n
        a, b = i + 1, j + 1  # back ring
        a2, b2 = i + 1 + n, j + 1 + n  # front ring
        lines.append(f"f {a} {b} {b2}")
        lines.append(f"f {a} {b2} {a2}")
        lines.append(f"f {front} {a2} {b2}")
        lines.append(f"f {back} {b} {a}")
    return "\n".join(lines) + "\n"


def _header(name: str, comment: str) -> str:
    return _sdf_header(name, comment, generator="hardware_sim/spring/models.py")


def _friction_properties(indent: str) -> str:
    return (f"{indent}  <drake:mu_dynamic>{_fmt(DEFAULT_FRICTION)}</drake:mu_dynamic>\n"
            f"{indent}  <drake:mu_static>{_fmt(DEFAULT_FRICTION)}</drake:mu_static>\n")


def _fingertip_properties(indent: str) -> str:
    return (
        f"{indent}  <drake:point_contact_stiffness>{_fmt(FINGERTIP_CONTACT_STIFFNESS)}"
        f"</drake:point_contact_stiffness>\n"
        f"{indent}  <drake:hunt_crossley_dissipation>{_fmt(FINGERTIP_DISSIPATION)}"
        f"</drake:hunt_crossley_dissipation>\n" + _friction_properties(indent)
    )


def _link(name: str, parent_frame: str, pose, mass: float, length: float, rgba,
          tip: bool = False) -> str:
    """A finger link along its z axis from its joint, inertia of a solid cylinder."""
    out = [f"    <link name=\"{name}\">\n",
           f"      <pose relative_to=\"{parent_frame}\">{_vec(*pose)}</pose>\n"]
    length = max(length, 1e-3)
    com = (0.0, 0.0, length / 2)
    out.append(_inertial(mass, com, _cylinder_inertia(mass, LINK_RADIUS, length, "z")))
    out.append(_visual(f"{name}_visual", (*com, 0, 0, 0),
                       _cylinder_geometry(LINK_RADIUS, length), rgba))
    if tip:
        sphere = f"<geometry><sphere><radius>{_fmt(FINGERTIP_RADIUS)}</radius></sphere></geometry>"
        out.append(_visual(f"{name}_tip_visual", (0, 0, length, 0, 0, 0), sphere,
                           (0.95, 0.95, 0.95, 1.0)))
        out.append(_collision(f"{name}_tip_collision", (0, 0, length, 0, 0, 0), sphere,
                              _fingertip_properties("      ")))
    out.append("    </link>\n")
    return "".join(out)


def _joint(index: int, parent: str, child: str, axis, limits) -> str:
    low, high = limits
    return (
        f"    <joint name=\"joint_{index}\" type=\"revolute\">\n"
        f"      <pose relative_to=\"{child}\">0 0 0 0 0 0</pose>\n"
        f"      <parent>{parent}</parent>\n"
        f"      <child>{child}</child>\n"
        f"      <axis>\n"
        f"        <xyz>{_vec(*axis)}</xyz>\n"
        f"        <limit><lower>{_fmt(low)}</lower><upper>{_fmt(high)}</upper>"
        f"<effort>{_fmt(JOINT_EFFORT)}</effort><velocity>7</velocity></limit>\n"
        f"        <dynamics><damping>{_fmt(JOINT_DAMPING)}</damping>"
        f"<friction>0</friction></dynamics>\n"
        f"      </axis>\n"
        f"    </joint>\n"
    )


def _hand_sdf() -> str:
    out = [_header(
        "allegro_hand_right",
        "  Allegro hand v4 (right), from shared/spec/hardware-facts.md section 2: link\n"
        "  lengths, joint limits, 0.7 N m effort, 0.015 damping, masses. Joint axes and\n"
        "  the thumb base orientation are choices (see the generator's docstring). Only\n"
        "  the 12 mm fingertip spheres collide (point contact).\n",
    )]
    dark, light = (0.15, 0.15, 0.17, 1.0), (0.35, 0.35, 0.4, 1.0)
    out.append("    <link name=\"allegro_palm\">\n")
    out.append(_inertial(PALM_MASS, PALM_BOX_CENTER, _box_inertia(PALM_MASS, PALM_SIZE)))
    out.append(_visual("palm_visual", (*PALM_BOX_CENTER, 0, 0, 0), _box_geometry(PALM_SIZE),
                       dark))
    out.append("    </link>\n")
    out.append(
        "    <frame name=\"hand_mount\" attached_to=\"allegro_palm\">\n"
        f"      <pose relative_to=\"allegro_palm\">0 0 {_fmt(-PALM_SIZE[2])} 0 0 0</pose>\n"
        "    </frame>\n")
    for finger in ("index", "middle", "ring"):
        first = FINGER_FIRST_JOINT[finger]
        parent = "allegro_palm"
        base_pose = (0.0, FINGER_BASE_Y[finger], 0.0, FINGER_BASE_ROLL[finger], 0.0, 0.0)
        axes = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0))
        offsets = (0.0,) + FINGER_LINK_LENGTHS[:3]
        for k in range(4):
            name = f"link_{first + k}"
            pose = base_pose if k == 0 else (0, 0, offsets[k], 0, 0, 0)
            frame = parent
            out.append(_link(name, frame, pose, FINGER_MASSES[k], FINGER_LINK_LENGTHS[k],
                             light if k % 2 else dark, tip=(k == 3)))
            out.append(_joint(first + k, parent, name, axes[k], FINGER_LIMITS[k]))
            parent = name
        out.append(
            f"    <frame name=\"{finger}_tip\" attached_to=\"{parent}\">\n"
            f"      <pose relative_to=\"{parent}\">0 0 {_fmt(FINGER_LINK_LENGTHS[3])} 0 0 0"
            "</pose>\n    </frame>\n")
    # Thumb.
    first = FINGER_FIRST_JOINT["thumb"]
    lengths = (math.sqrt(sum(v * v for v in THUMB_OFFSET_12_13)),) + THUMB_LINK_LENGTHS
    poses = ((*THUMB_BASE, 0, 0, 0), (*THUMB_OFFSET_12_13, 0, 0, 0),
             (0, 0, THUMB_LINK_LENGTHS[0], 0, 0, 0), (0, 0, THUMB_LINK_LENGTHS[1], 0, 0, 0))
    axes = ((-1, 0, 0), (0, 0, 1), (0, 1, 0), (0, 1, 0))
    parent = "allegro_palm"
    for k in range(4):
        name = f"link_{first + k}"
        out.append(_link(name, parent, poses[k], THUMB_MASSES[k], lengths[k],
                         light if k % 2 else dark, tip=(k == 3)))
        out.append(_joint(first + k, parent, name, axes[k], THUMB_LIMITS[k]))
        parent = name
    out.append(
        f"    <frame name=\"thumb_tip\" attached_to=\"{parent}\">\n"
        f"      <pose relative_to=\"{parent}\">0 0 {_fmt(THUMB_LINK_LENGTHS[2])} 0 0 0</pose>\n"
        "    </frame>\n")
    out.append(_FOOTER)
    return "".join(out)


def _table_sdf() -> str:
    out = [_header(
        "spring_table",
        "  A fixed table, 0.6 x 0.6 x 0.05 m; the model frame is the centre of its top\n"
        "  face (point contact; choices).\n")]
    size = TABLE_SIZE
    pose = (0, 0, -size[2] / 2, 0, 0, 0)
    props = _base_properties("      ")
    out.append("    <link name=\"table\">\n")
    out.append(_inertial(20.0, pose[:3], _box_inertia(20.0, size)))
    out.append(_visual("table_visual", pose, _box_geometry(size), (0.55, 0.42, 0.3, 1.0)))
    out.append(_collision("table_collision", pose, _box_geometry(size), props))
    out.append("    </link>\n")
    out.append(_FOOTER)
    return "".join(out)


def _object_sdf() -> str:
    mass, com, inertia, density = object_mass_properties()
    out = [_header(
        "extruded_object",
        "  The waisted extruded object of drake_slide/extruded_object.py (Sec. 5.7), its\n"
        "  sides offset inward by the 12 mm fingertip radius so that the fingertip sphere\n"
        "  centres ride on the model's sides, extruded 0.06 m along z_B. Frame B: origin on\n"
        "  the base below the waist centre, x across, y up, z the extrusion axis.\n"
        f"  Mass {mass:.4f} kg = the thesis' 10.1 N weight / 9.81 (Sec. 5.7.3.1); inertia of\n"
        f"  a uniform prism of the outline (density {density:.0f} kg/m^3, acrylic-like).\n")]
    out.append("    <link name=\"extruded_object\">\n")
    out.append(_inertial(mass, com, inertia))
    mesh = "<geometry><mesh><uri>extruded_object.obj</uri></mesh></geometry>"
    out.append(_visual("object_visual", (0, 0, 0, 0, 0, 0), mesh, (0.9, 0.55, 0.15, 1.0)))
    # Sides: point contact with the fingertips on a stack of thin boxes whose outer
    # faces are chords of the physical side (sagitta < 20 um), see the docstring.
    for k, (center, yaw, length) in enumerate(side_boxes()):
        size = (SIDE_BOX_THICKNESS, length, OBJECT_DEPTH)
        out.append(_collision(f"side_collision_{k}", (center[0], center[1], 0, 0, 0, yaw),
                              _box_geometry(size), _friction_properties("      ")))
    # Base: four small spheres at the ends of the base (the thesis' two external line
    # contacts, each approximated by its two end points, Sec. 5.1), point contact.
    sphere = f"<geometry><sphere><radius>{_fmt(BASE_SPHERE_RADIUS)}</radius></sphere></geometry>"
    for k, (x, z) in enumerate(base_contact_points()):
        out.append(_collision(f"base_collision_{k}", (x, BASE_SPHERE_RADIUS, z, 0, 0, 0),
                              sphere, _base_properties("      ")))
    out.append("    </link>\n")
    out.append(_FOOTER)
    return "".join(out)


def generate_models() -> dict[str, str]:
    """File name -> text of every model generated here."""
    poly, _ = object_outline()
    return {
        "allegro_hand_right.sdf": _hand_sdf(),
        "spring_table.sdf": _table_sdf(),
        "extruded_object.sdf": _object_sdf(),
        "extruded_object.obj": _obj_mesh(poly),
    }


def write_models(directory: str | Path) -> list[Path]:
    """Write every model generated here into ``directory`` (atomically, file by file)."""
    return write_model_files(directory, generate_models())


def main() -> None:
    from drake_slide.resources import models_dir

    for path in write_models(models_dir()):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
