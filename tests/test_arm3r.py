"""Tests of the planar 3R model of WAM joints 1, 4, 6 (planning/arm3r.py)."""

import math

import numpy as np
import pytest
from reference import wam_dh_frames

from drake_slide.dual import seed
from planning.pinch.arm3r import WAM_PLANAR_OFFSETS, Arm3R


@pytest.fixture
def exact_arm():
    """The arm with the DH link lengths (not the rounded Table 4.2 values)."""
    return Arm3R(link_lengths=(math.hypot(0.55, 0.045), math.hypot(0.30, 0.045), 0.287))


@pytest.mark.parametrize("seed_value", range(5))
def test_planar_model_matches_wam_dh_kinematics(exact_arm, seed_value):
    rng = np.random.default_rng(seed_value)
    q146 = rng.uniform([-1.5, 0.3, -1.2], [1.5, 2.5, 1.2])
    frames = wam_dh_frames(exact_arm.wam_configuration(q146))
    wrist_dh = frames[5][:2, 3]  # origin of DH frame 5 lies on the joint-6 axis
    flange_axis = frames[6][:3, 2]
    np.testing.assert_allclose(frames[5][2, 3], 0.0, atol=1e-12, err_msg="motion leaves plane")
    np.testing.assert_allclose(
        exact_arm.wrist_position(q146), wrist_dh, atol=1e-12,
        err_msg="joint-6 axis position differs from the DH forward kinematics",
    )
    pose = exact_arm.forward_kinematics(q146)
    flange_angle = math.atan2(flange_axis[1], flange_axis[0])
    angle_error = math.remainder(pose[2] - exact_arm.finger_frame_angle - flange_angle, 2 * math.pi)
    assert abs(angle_error) < 1e-12, "finger frame is not finger_frame_angle from the flange axis"
    np.testing.assert_allclose(
        pose[:2], wrist_dh + 0.287 * flange_axis[:2], atol=1e-12,
        err_msg="pad centre is not 0.287 m along the flange axis from the joint-6 axis",
    )


def test_table_link_lengths_agree_with_dh_to_half_a_millimetre():
    lengths = Arm3R().link_lengths
    dh = (math.hypot(0.55, 0.045), math.hypot(0.30, 0.045))
    # Table 4.2 rounds the DH-derived lengths to the millimetre.
    np.testing.assert_allclose(lengths[:2], dh, atol=5e-4, err_msg="Table 4.2 vs DH lengths")
    assert WAM_PLANAR_OFFSETS[0] == pytest.approx(math.atan2(0.045, 0.55))


@pytest.mark.parametrize("base", [((0.0, 0.0), 0.0), ((0.1, -0.2), 0.3)])
def test_inverse_kinematics_round_trip(base):
    arm = Arm3R(base_xy=base[0], base_angle=base[1])
    rng = np.random.default_rng(1)
    q = rng.uniform([-2.0, 0.5, -1.3], [2.0, 2.8, 1.3], size=(50, 3))
    poses = arm.forward_kinematics(q)
    q_back = arm.inverse_kinematics(poses, continuous=False)
    # The IK residual is measured in task space (the answer is a pose), at float precision.
    np.testing.assert_allclose(arm.forward_kinematics(q_back), poses, atol=1e-12,
                               err_msg="FK(IK(pose)) != pose")
    np.testing.assert_allclose(q_back, q, atol=1e-9, err_msg="elbow branch not the +1 branch")


def test_unreachable_pose_is_refused_with_its_value():
    with pytest.raises(ValueError, match="out of the arm's reach"):
        Arm3R().inverse_kinematics(np.array([2.0, 0.0, 0.0]))


def test_jacobian_matches_finite_differences():
    arm = Arm3R()
    q = np.array([0.3, 1.2, -0.4])
    step = 1e-6
    numeric = np.column_stack(
        [(arm.forward_kinematics(q + step * e) - arm.forward_kinematics(q - step * e)) / (2 * step)
         for e in np.eye(3)]
    )
    # Central differences with h = 1e-6 are accurate to ~1e-9 here.
    np.testing.assert_allclose(arm.jacobian(q), numeric, atol=1e-8, err_msg="analytic Jacobian")
    qd = np.array([0.5, -1.0, 2.0])
    jd_numeric = (arm.jacobian(q + step * qd) - arm.jacobian(q - step * qd)) / (2 * step)
    np.testing.assert_allclose(arm.jacobian_dot(q, qd), jd_numeric, atol=1e-8,
                               err_msg="Jacobian time derivative")


def test_joint_motion_matches_differentiated_inverse_kinematics():
    arm = Arm3R()
    t = np.linspace(0.0, 1.0, 2001)
    pose = np.stack([0.6 + 0.05 * np.sin(3 * t), 0.2 + 0.04 * np.cos(2 * t), 0.3 * t**2], axis=1)
    pose_d = np.stack([0.15 * np.cos(3 * t), -0.08 * np.sin(2 * t), 0.6 * t], axis=1)
    pose_dd = np.stack([-0.45 * np.sin(3 * t), -0.16 * np.cos(2 * t), 0.6 + 0 * t], axis=1)
    motion = arm.joint_motion(pose, pose_d, pose_dd)
    dt = t[1] - t[0]
    qd_numeric = np.gradient(motion.q, dt, axis=0)
    qdd_numeric = np.gradient(motion.qd, dt, axis=0)
    # Second-order finite differences on a 0.5 ms grid: errors ~1e-6 in the interior.
    np.testing.assert_allclose(motion.qd[5:-5], qd_numeric[5:-5], atol=1e-5, err_msg="qd")
    np.testing.assert_allclose(motion.qdd[5:-5], qdd_numeric[5:-5], atol=1e-4, err_msg="qdd")
    jq = arm.jacobian(motion.q)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", jq, motion.qd), pose_d, atol=1e-12,
                               err_msg="J qd != pose velocity")


def test_dual_derivatives_of_joint_motion_match_finite_differences():
    arm = Arm3R()
    x0 = np.array([0.6, 0.2, 0.3, 0.1, -0.2, 1.0, 0.5, 0.4, -3.0])

    def motion_of(x):
        pose, vel, acc = x[0:3], x[3:6], x[6:9]
        m = arm.joint_motion(pose, vel, acc)
        return m

    d = motion_of(seed(x0))
    step = 1e-6
    for i in range(9):
        e = np.zeros(9)
        e[i] = step
        plus, minus = motion_of(x0 + e), motion_of(x0 - e)
        for key in ("q", "qd", "qdd"):
            numeric = (getattr(plus, key) - getattr(minus, key)) / (2 * step)
            np.testing.assert_allclose(getattr(d, key).grad[:, i], numeric, atol=1e-6,
                                       err_msg=f"d {key} / dx[{i}]")
