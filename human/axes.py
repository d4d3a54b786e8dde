"""Device profiles: which axis of a device steers, its sign, deadzone and scale (TOML).

Shipped profiles live in ``hfbench/human/profiles/``: ``gamepad``, ``logitech_wheel``,
``opentrack`` and ``keyboard``. A user profile is any TOML file with the same keys.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

from hfbench.scenarios.common.errors import UserError

SHIPPED = ("gamepad", "logitech_wheel", "opentrack", "keyboard")


@dataclass(frozen=True)
class AxisProfile:
    """How one device axis becomes the channel's signal.

    Attributes:
        name: What the profile is for (shown in the HUD and recorded).
        axis: Index of the axis (SDL joystick axis; opentrack: 0..5 of x, y, z, yaw, pitch,
            roll), >= 0.
        invert: Flip the sign (the benchmark's steering and yaw are positive to the left).
        deadzone: Raw values with ``|value| < deadzone`` read as 0 [device units], >= 0.
        scale: Signal per device unit beyond the deadzone (joysticks: steering command;
            opentrack: radians per degree).
        pause_button: Joystick button that pauses the session, or -1 for none.
        rate: Keyboard only: steering rate while an arrow key is held [1/s], > 0.
        return_rate: Keyboard only: rate back to centre with no key held [1/s], >= 0.
    """

    name: str = "device"
    axis: int = 0
    invert: bool = False
    deadzone: float = 0.0
    scale: float = 1.0
    pause_button: int = -1
    rate: float = 2.5
    return_rate: float = 4.0

    def __post_init__(self) -> None:
        if self.axis < 0 or self.deadzone < 0.0 or self.rate <= 0.0 or self.return_rate < 0.0:
            raise UserError(
                f"device profile {self.name!r}: need axis >= 0, deadzone >= 0, rate > 0 and "
                "return_rate >= 0"
            )
        if not math.isfinite(self.scale):
            raise UserError(f"device profile {self.name!r}: scale must be finite")

    def apply(self, raw: float) -> float:
        """The signal of a raw axis value: deadzone (rescaled so the output stays
        continuous at its edge), sign, scale. NaN stays NaN."""
        if math.isnan(raw):
            return raw
        magnitude = abs(raw) - self.deadzone
        if magnitude <= 0.0:
            return 0.0
        value = math.copysign(magnitude, raw) * self.scale
        return -value if self.invert else value


def load_profile(name_or_path: str | Path) -> AxisProfile:
    """A shipped profile by name (``"gamepad"``, ...) or a TOML file.

    Raises:
        UserError: No such profile or file, bad TOML, unknown keys or bad values.
    """
    text: str
    path = Path(name_or_path)
    if str(name_or_path) in SHIPPED:
        text = (
            resources.files("hfbench.human").joinpath(f"profiles/{name_or_path}.toml").read_text()
        )
    elif path.is_file():
        text = path.read_text()
    else:
        raise UserError(
            f"no device profile {str(name_or_path)!r} "
            f"(a TOML file, or one of: {', '.join(SHIPPED)})"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"device profile {name_or_path}: {error}") from None
    known = {f.name: f.type for f in fields(AxisProfile)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise UserError(f"device profile {name_or_path}: unknown keys {', '.join(unknown)}")
    kinds = {"name": str, "axis": int, "invert": bool, "pause_button": int}
    for key, value in data.items():
        want = kinds.get(key, float)
        ok = isinstance(value, want) if want is not float else isinstance(value, int | float)
        if not ok or (want is int and isinstance(value, bool)):
            raise UserError(f"device profile {name_or_path}: {key} must be a {want.__name__}")
    checked: dict[str, Any] = {
        k: (float(v) if kinds.get(k, float) is float else v) for k, v in data.items()
    }
    return AxisProfile(**checked)
