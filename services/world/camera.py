"""The rover's forward camera: view/projection matrices and TinyRenderer frames.

Rendering is kept apart from dynamics: `render` only reads the rover pose.
Background pixels (nothing hit before the far plane) are set to black, since
TinyRenderer clears to white and white is a colour the camera must report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.world.rover import CAMERA_POS

FOV_DEG = 50.0  # vertical; about 64 deg horizontal at 4:3
NEAR, FAR = 0.005, 8.0  # metres; NEAR under the camera's 1 cm set-back (rover.CAMERA_POS)
LIGHT = dict(
    lightDirection=[0.2, 0.1, 1.0],
    lightColor=[1, 1, 1],
    lightDistance=10.0,
    lightAmbientCoeff=0.75,
    lightDiffuseCoeff=0.35,
    lightSpecularCoeff=0.0,
    shadow=0,
)


@dataclass(frozen=True)
class CameraModel:
    """Pinhole model of the rover camera for one frame size."""

    width: int
    height: int
    fov_deg: float = FOV_DEG

    def matrices(self, p, pos, orn) -> tuple[list[float], list[float]]:
        """(view, projection) as pybullet 16-float column-major lists for a chassis pose."""
        eye, _ = p.multiplyTransforms(pos, orn, CAMERA_POS, [0, 0, 0, 1])
        target, _ = p.multiplyTransforms(
            pos, orn, [CAMERA_POS[0] + 1.0, 0, CAMERA_POS[2]], [0, 0, 0, 1]
        )
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        view = p.computeViewMatrix(eye, target, rot[:, 2].tolist())
        proj = p.computeProjectionMatrixFOV(self.fov_deg, self.width / self.height, NEAR, FAR)
        return list(view), list(proj)

    def project(self, view, proj, point) -> tuple[float, float, float]:
        """Pixel (u, v) of a world point and its clip w (negative = behind the camera)."""
        v = np.array(view).reshape(4, 4).T
        pm = np.array(proj).reshape(4, 4).T
        clip = pm @ v @ np.array([*point, 1.0])
        ndc = clip[:3] / clip[3]
        u = (ndc[0] + 1) / 2 * self.width
        vv = (1 - ndc[1]) / 2 * self.height
        return float(u), float(vv), float(clip[3])

    def render(self, p, pos, orn) -> np.ndarray:
        """HxWx3 uint8 RGB; background (far depth) black."""
        view, proj = self.matrices(p, pos, orn)
        _, _, rgba, depth, _ = p.getCameraImage(
            self.width,
            self.height,
            viewMatrix=view,
            projectionMatrix=proj,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            **LIGHT,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3].copy()
        far = np.asarray(depth, dtype=np.float32).reshape(self.height, self.width) >= 0.9999
        rgb[far] = 0
        return rgb
