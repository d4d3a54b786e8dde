"""Configuration of the front camera (no pybullet import, so ``DrivingConfig`` can hold it).

``hfbench.scenarios.render.camera`` re-exports ``CameraConfig``; import it from there.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CameraConfig:
    """The ego car's front camera.

    Attributes:
        width: Image width [px], ≥ 8.
        height: Image height [px], ≥ 8.
        elevation: Height of the lens above the road [m], > 0.
        pitch: Tilt of the optical axis, negative looks down [deg], in (-90, 90).
        fov: Vertical field of view [deg], in (0, 180); the pixels are square.
        forward_offset: Lens position ahead of the car's centre [m].
        far: Far clipping distance [m]; the road beyond it is not drawn.
        renderer: ``"auto"`` (EGL on an NVIDIA machine with pybullet's plugin, else the
            CPU TinyRenderer), ``"tiny"`` or ``"egl"``.
    """

    width: int = 64
    height: int = 64
    elevation: float = 2.0
    pitch: float = -18.0
    fov: float = 70.0
    forward_offset: float = 1.0
    far: float = 100.0
    renderer: str = "auto"

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8:
            raise ValueError(
                f"camera image must be at least 8x8 px, got {self.width}x{self.height}"
            )
        if self.elevation <= 0.0:
            raise ValueError(f"camera elevation must be > 0 m, got {self.elevation}")
        if not -90.0 < self.pitch < 90.0:
            raise ValueError(f"camera pitch must lie in (-90, 90) deg, got {self.pitch}")
        if not 0.0 < self.fov < 180.0:
            raise ValueError(f"camera fov must lie in (0, 180) deg, got {self.fov}")
