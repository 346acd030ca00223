"""The pinhole camera of gr.render: eye, view direction, up, vertical fov."""
from dataclasses import dataclass

import numpy as np


class CameraError(ValueError):
    """A view or up vector that gives no frame; `argument` is which ("view" or "up")."""
    def __init__(self, argument: str, message: str):
        super().__init__(message)
        self.argument = argument


@dataclass(frozen=True)
class Camera:
    """eye (3,), forward/right/up (3,) orthonormal, tan_half_fov = tan(fov/2)."""
    eye: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    tan_half_fov: float

    @staticmethod
    def look(eye, view, up, fov_degrees: float) -> "Camera":
        """Build the frame; `view` is a direction, not a point. Raises CameraError."""
        view, up = np.asarray(view, float), np.asarray(up, float)
        if not np.abs(view).max() > 0:
            raise CameraError("view", "has zero length")
        if not np.abs(up).max() > 0:
            raise CameraError("up", "has zero length")
        # each over its largest coordinate first, so that no norm below overflows
        # ({0, 1e308, -1e308}) or underflows ({0, 0, -1e-320})
        view, up = view / np.abs(view).max(), up / np.abs(up).max()
        forward = view / np.linalg.norm(view)
        right = np.cross(forward, up)
        if not np.linalg.norm(right) > 1e-12 * np.linalg.norm(up):
            raise CameraError("up", "is parallel to the view direction")
        right /= np.linalg.norm(right)
        true_up = np.cross(right, forward)
        return Camera(np.asarray(eye, float), forward, right, true_up,
                      float(np.tan(np.radians(fov_degrees) / 2)))
