"""Rigid transforms and elementary rotations (right-handed, angles in degrees, lengths in metres).

World and base frames follow REP 103: x forward, y left, z up. Camera frames follow OpenCV:
x right, y down, z along the optical axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from saccade_core.units import radians

__all__ = ["FLU_FROM_OPENCV", "Pose", "rot_x", "rot_y", "rot_z", "rotation_from_ypr"]

FloatArray = npt.NDArray[np.float64]


def rot_x(angle_deg: float) -> FloatArray:
    """Rotation by ``angle_deg`` about +x (right-handed)."""
    c, s = math.cos(radians(angle_deg)), math.sin(radians(angle_deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_deg: float) -> FloatArray:
    """Rotation by ``angle_deg`` about +y (right-handed; with y left, positive tips +x down)."""
    c, s = math.cos(radians(angle_deg)), math.sin(radians(angle_deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_deg: float) -> FloatArray:
    """Rotation by ``angle_deg`` about +z (right-handed; with z up, positive turns +x to the left)."""
    c, s = math.cos(radians(angle_deg)), math.sin(radians(angle_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_ypr(yaw_deg: float, pitch_deg: float, roll_deg: float) -> FloatArray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (intrinsic z-y-x, the aerospace/ROS RPY convention)."""
    return rot_z(yaw_deg) @ rot_y(pitch_deg) @ rot_x(roll_deg)


# x_flu = FLU_FROM_OPENCV @ x_opencv; columns: the OpenCV axes (right, down, forward) in forward-left-up.
FLU_FROM_OPENCV: FloatArray = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class Pose:
    """Rigid transform ``x_parent = rotation @ x_child + translation`` (metres); compared by identity."""

    rotation: FloatArray  # (3, 3) orthonormal, det +1
    translation: FloatArray  # (3,) metres

    @staticmethod
    def identity() -> Pose:
        """The identity transform."""
        return Pose(np.eye(3), np.zeros(3))

    @staticmethod
    def from_rotation(rotation: FloatArray) -> Pose:
        """A pure rotation."""
        return Pose(np.asarray(rotation, dtype=np.float64), np.zeros(3))

    @staticmethod
    def from_translation(translation: npt.ArrayLike) -> Pose:
        """A pure translation (metres)."""
        return Pose(np.eye(3), np.asarray(translation, dtype=np.float64).reshape(3))

    def __matmul__(self, other: Pose) -> Pose:
        """Composition: ``(self @ other)(x) = self(other(x))``."""
        return Pose(self.rotation @ other.rotation, self.rotation @ other.translation + self.translation)

    def inverse(self) -> Pose:
        """The inverse transform."""
        rotation_t = self.rotation.T
        return Pose(rotation_t, -rotation_t @ self.translation)

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Transform points ``(..., 3)`` from the child to the parent frame."""
        array = np.asarray(points, dtype=np.float64)
        return array @ self.rotation.T + self.translation

    def as_matrix(self) -> FloatArray:
        """The ``(4, 4)`` homogeneous matrix."""
        matrix = np.eye(4)
        matrix[:3, :3] = self.rotation
        matrix[:3, 3] = self.translation
        return matrix
