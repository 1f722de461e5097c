"""The extruded object of the planar regrasp of Sec. 5.7 (our definition; the thesis has none).

The thesis does not give the object's shape, only that it is extruded, has smooth
edges, sits on a fixed table and that its finger contacts are fixed by their
y-coordinates in the object frame B (Figs. 5.8-5.11). We define a *waisted vase*: two
smooth parabolic sides that are vertical at a waist and flare out above and below it,

    left side (finger 1):   x_1(y) = -(a + k_1 (y - y_w)^2),   0 <= y <= h,
    right side (finger 2):  x_2(y) =   a + k_2 (y - y_w)^2,

with a = 0.04 m, waist height y_w = 0.13 m, k_1 = 1.59 /m, k_2 = 1.958 /m, h = 0.2 m,
a flat base on the table (y = 0, 14.0 cm wide) and a cap tangent to both sides at y = h.
Frame B has its origin on the table below the waist's centre, x to the right, y up; the
object is stationary and B coincides with the world frame W.

Why this shape:

* *Thesis' travel distances.* Both contacts slide in -y of B from S = [0.1684, 0.169] m
  to G = [0.055, 0.035] m, over 114.2 mm and 136.3 mm: 0.8 mm and 2.3 mm more than the
  y-travel (113.4 and 134.0 mm). That excess fixes only the mean squared slope of each
  side over its range (0.12^2 and 0.19^2). The flares above give arc lengths S -> G of
  114.20 mm and 136.30 mm (the contacts move 6.6 mm and 14.7 mm outwards in x).
* *S and G meaningful.* With Table 5.1's fingers (rest points 2.6 cm apart, so the
  object's width compresses both springs by ~4 cm), mu_e = 1 and 10.1 N weight, both S
  and G are inside the FCmap's feasible region (robustness d = 0.058 and 0.054, the most
  robust curve has d ~ 0.070): S is 0.7 mm above the most robust curve, G 2 cm below it. The
  flare below the waist widens the base (tipping resistance) and tilts the lower
  normals down, so the low, unequal contacts of G still push the object into the table.
* *Identifiable from the thesis' experiment.* The normals turn through the vertical
  between S and G (finger 1 from -7.0 to +13.4 deg, finger 2 from -8.7 to +20.4 deg).
  With the hand moving straight down (Sec. 5.7.2) the data only show each finger's
  contact height as a function of the hand height, and on a side whose slope is
  linear in y and one-signed the friction coefficient, the stiffness ratio and the
  rest point are nearly confounded: a bell with its vertical part at the top (same arc
  lengths) gives a 1-sigma of 0.09 on mu from 5000 samples with 0.5 mm noise; this
  waist gives 0.007. (A barrel, widest in the middle, identifies even better but its
  narrow base makes G infeasible.)
* *Curved, so the general mechanics matter:* the dn/dp terms of Eqs. (5.18)-(5.20)
  are exercised everywhere.
* *Smooth and analytic.* Points, inward unit normals n(y), dn/dy, curvature and arc
  length are closed form and accept AutoDiffXd arrays (for the planners).

Normals point into the object: ``n_1 = (1, -x_1') / s``, ``n_2 = (-1, x_2') / s`` with
``s = sqrt(1 + x'^2)``; ``dn/dy = sigma x'' (-x', -1) / s^3`` (sigma = +1 left, -1 right).
As a field on B we extend n to depend on y only, so ``dn^B/dp^B = [0 | dn/dy]``; any
extension gives the same derivative along the surface, which is all the mechanics use.

External contacts (Sec. 5.4): the flat base's line contact on the table is approximated
by its two end points (Sec. 5.1), (x_1(0), 0) and (x_2(0), 0), with normal +y.
"""

# No ``from __future__ import annotations``: yaml_load_typed needs real field types.

import dataclasses

import numpy as np

from drake_slide.checks import check_in_range, check_positive

__all__ = ["ExtrudedObject"]


@dataclasses.dataclass
class ExtrudedObject:
    """The waisted extruded object of Sec. 5.7 (see the module docstring)."""

    # Half-width a of the object at its waist (y = waist_height) [m].
    waist_half_width: float = 0.04
    # Height y_w of the waist, where both sides are vertical [m].
    waist_height: float = 0.13
    # Flare k_1 of the left side (finger 1): x_1(y) = -(a + k_1 (y - y_w)^2) [1/m].
    left_flare: float = 1.59
    # Flare k_2 of the right side (finger 2): x_2(y) = a + k_2 (y - y_w)^2 [1/m].
    right_flare: float = 1.958
    # Height h of the sides (the cap sits above) [m].
    side_height: float = 0.2
    # Height c of the cap above the sides [m].
    cap_height: float = 0.02
    # Lowest fingertip contact height the fingers may use (keeps clear of the base
    # corners) [m].
    min_contact_height: float = 0.005

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first out-of-range field."""
        for name in ("waist_half_width", "waist_height", "side_height", "cap_height"):
            check_positive(name, getattr(self, name))
        for name in ("left_flare", "right_flare"):
            check_positive(name, getattr(self, name), allow_zero=True)
        check_in_range("min_contact_height", self.min_contact_height, 0.0, self.side_height,
                       high_open=True)

    # ----------------------------------------------------------------------- geometry
    def _flare_and_sign(self, finger: int) -> tuple[float, float]:
        if finger == 1:
            return self.left_flare, 1.0
        if finger == 2:
            return self.right_flare, -1.0
        raise ValueError(f"finger = {finger!r} breaks 'finger in (1, 2)'")

    def check_contact_height(self, finger: int, y) -> None:
        """Raise unless every contact height is on the side: min_contact_height <= y <= h."""
        self._flare_and_sign(finger)
        values = _values(y)
        low, high = self.min_contact_height, self.side_height
        bad = values[~np.isfinite(values) | (values < low - 1e-12) | (values > high + 1e-12)]
        if bad.size:
            raise ValueError(
                f"y_f{finger} = {bad[:4]} breaks '{low:g} <= y_f{finger} <= {high:g}' "
                f"(fingertip contacts must be on side {finger} of the object)"
            )

    def side_x(self, finger: int, y):
        """x coordinate in B of side ``finger`` (1 left, 2 right) at height y [m]."""
        k, sign = self._flare_and_sign(finger)
        u = self.waist_height - y
        return -sign * (self.waist_half_width + k * u * u)

    def side_slope(self, finger: int, y):
        """Slope dx/dy of side ``finger`` at height y."""
        k, sign = self._flare_and_sign(finger)
        return sign * 2.0 * k * (self.waist_height - y)

    def side_second_derivative(self, finger: int, y):
        """d^2x/dy^2 of side ``finger`` (constant for the parabolic sides)."""
        k, sign = self._flare_and_sign(finger)
        return -sign * 2.0 * k + 0.0 * y

    def contact_point(self, finger: int, y):
        """Contact point p_fi^B = [x_i(y), y] (..., 2) for contact height(s) y."""
        return np.stack(np.broadcast_arrays(self.side_x(finger, y), y), axis=-1)

    def normal(self, finger: int, y):
        """Unit inward contact normal n_i(y) in B (..., 2), Eq. (5.2)."""
        _, sign = self._flare_and_sign(finger)
        slope = self.side_slope(finger, y)
        s = np.sqrt(1.0 + slope * slope)
        return np.stack(np.broadcast_arrays(sign / s, -sign * slope / s), axis=-1)

    def normal_y_derivative(self, finger: int, y):
        """dn_i/dy along the side (..., 2): sigma x'' (-x', -1) / s^3."""
        _, sign = self._flare_and_sign(finger)
        slope = self.side_slope(finger, y)
        curv = self.side_second_derivative(finger, y)
        s = np.sqrt(1.0 + slope * slope)
        scale = sign * curv / (s * s * s)
        return np.stack(np.broadcast_arrays(-scale * slope, -scale + 0.0 * slope), axis=-1)

    def normal_jacobian_B(self, finger: int, y):
        """dn^B/dp^B (..., 2, 2) = [0 | dn/dy] (n extended to depend on y only)."""
        dn = np.asarray(self.normal_y_derivative(finger, y), dtype=float)
        out = np.zeros(dn.shape + (2,))
        out[..., :, 1] = dn
        return out

    def contact_geometry(self, heights):
        """Both fingers at once: heights (..., 2) -> points, normals, dn/dy, each (..., 2, 2).

        Axis -2 is the finger (1, 2), axis -1 the coordinate (x, y). Float arrays only
        (the fast path of the quasistatic simulator).
        """
        y = np.asarray(heights, dtype=float)
        k = np.array([self.left_flare, self.right_flare])
        sign = np.array([1.0, -1.0])
        u = self.waist_height - y
        x = -sign * (self.waist_half_width + k * u * u)
        slope = sign * 2.0 * k * u
        inv_s = 1.0 / np.sqrt(1.0 + slope * slope)
        points = np.stack([x, y], axis=-1)
        normals = np.stack([sign * inv_s, -sign * slope * inv_s], axis=-1)
        scale = sign * (-sign * 2.0 * k) * inv_s**3
        dn_dy = np.stack([-scale * slope, -scale], axis=-1)
        return points, normals, dn_dy

    def tangent_down(self, finger: int, y):
        """Unit tangent of side ``finger`` pointing towards -y (the sliding direction)."""
        slope = self.side_slope(finger, y)
        s = np.sqrt(1.0 + slope * slope)
        return np.stack(np.broadcast_arrays(-slope / s, -1.0 / s), axis=-1)

    def arc_length(self, finger: int, y_from, y_to):
        """Arc length along side ``finger`` between heights y_from and y_to (>= 0) [m]."""
        k, _ = self._flare_and_sign(finger)
        y_from = np.asarray(y_from, dtype=float)
        y_to = np.asarray(y_to, dtype=float)
        if k == 0.0:
            return np.abs(y_to - y_from)

        def primitive(y):
            u = 2.0 * k * (self.waist_height - y)
            return 0.5 * (u * np.sqrt(1.0 + u * u) + np.arcsinh(u)) / (2.0 * k)

        return np.abs(primitive(y_from) - primitive(y_to))

    # ----------------------------------------------------------------- whole object
    def base_half_widths(self) -> tuple[float, float]:
        """|x_1(0)| and x_2(0): how far the base reaches left and right of B's origin [m]."""
        return float(-self.side_x(1, 0.0)), float(self.side_x(2, 0.0))

    def external_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """External contact points (2, 2) in B and their unit normals into the object."""
        left, right = self.base_half_widths()
        points = np.array([[-left, 0.0], [right, 0.0]])
        normals = np.array([[0.0, 1.0], [0.0, 1.0]])
        return points, normals

    def outline(self, samples: int = 80) -> np.ndarray:
        """Closed outline polygon (N, 2) in B: base, right side, cap, left side.

        The cap is a cubic Bezier curve tangent to both sides at y = h (so the outline is
        C^1 there) rising ``cap_height`` above them.
        """
        y = np.linspace(0.0, self.side_height, samples)
        right = self.contact_point(2, y)
        left = self.contact_point(1, y[::-1])
        p0, p3 = right[-1], left[0]
        up_right = -self.tangent_down(2, self.side_height)
        up_left = -self.tangent_down(1, self.side_height)
        # Control points: along each side's upward tangent, then inwards at the cap height.
        reach = 4.0 / 3.0 * self.cap_height
        p1 = p0 + reach * up_right / max(up_right[1], 1e-9)
        p2 = p3 + reach * up_left / max(up_left[1], 1e-9)
        s = np.linspace(0.0, 1.0, samples)[1:-1, None]
        cap = ((1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s**2 * p2
               + s**3 * p3)
        return np.concatenate([right, cap, left, right[:1]])

    def area(self) -> float:
        """Cross-section area [m^2] (shoelace formula on a fine outline)."""
        pts = self.outline(400)
        x, y = pts[:-1, 0], pts[:-1, 1]
        x1, y1 = pts[1:, 0], pts[1:, 1]
        return float(0.5 * np.sum(x * y1 - x1 * y))

    def center_of_mass(self) -> np.ndarray:
        """Area centroid of the cross-section in B (uniform density extrusion) [m]."""
        pts = self.outline(400)
        x, y = pts[:-1, 0], pts[:-1, 1]
        x1, y1 = pts[1:, 0], pts[1:, 1]
        cross = x * y1 - x1 * y
        area = 0.5 * np.sum(cross)
        return np.array([np.sum((x + x1) * cross), np.sum((y + y1) * cross)]) / (6.0 * area)


def _values(x) -> np.ndarray:
    """Float values (flattened) of a float or AutoDiffXd array."""
    arr = np.asarray(x)
    if arr.dtype != object:
        return np.asarray(arr, dtype=float).ravel()
    return np.array([v.value() if hasattr(v, "value") else float(v) for v in arr.ravel()])
