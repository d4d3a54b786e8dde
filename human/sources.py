"""Feedback sources: where a session's steering or head signal comes from.

* ``KeyboardSource`` — arrow keys turn a virtual wheel (steer channel).
* ``JoystickSource`` — an SDL joystick through pygame: a gamepad or a wheel (steer channel),
  read from ``JOYAXISMOTION`` events, mapped by an ``AxisProfile``.
* ``OpenTrackSource`` — opentrack's "UDP over network" output (head channel): each datagram
  is six little-endian doubles, x, y, z [cm], yaw, pitch, roll [deg] (opentrack's
  ``proto-udp`` writes its pose array of six doubles as is).
* ``SimulatedSource`` — the simulated human's channel (oracle → wheel or head) as a device:
  sessions recorded from it have known constants, so ``calibrate`` can be checked.

Every source reads its device without blocking. ``handle`` sees each pygame event once,
``read`` is called once per env step with the true state (real devices ignore it).
"""

from __future__ import annotations

import math
import socket
import struct
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from hfbench.human.axes import AxisProfile, load_profile
from hfbench.oracles.controllers.lateral_lqr import LateralLQR
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.experts.driving_expert import gaze_yaw
from hfbench.oracles.human_model.channels import (
    HeadChannel,
    HeadChannelConfig,
    SteerChannel,
    SteerChannelConfig,
)
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_env import DrivingState

DEVICES = ("keyboard", "gamepad", "wheel", "opentrack", "simulated")
DEVICE_CHANNEL = {"keyboard": "steer", "gamepad": "steer", "wheel": "steer", "opentrack": "head"}
DEFAULT_OPENTRACK_PORT = 4242  # opentrack's default UDP output port
OPENTRACK_PACKET = struct.Struct("<6d")  # x, y, z [cm], yaw, pitch, roll [deg]
OPENTRACK_NAMES = ("x", "y", "z", "yaw", "pitch", "roll")
UNOPENED_AXES = 6  # axes recorded for events without an opened device (SDL pads have <= 6)
PAUSE = "pause"  # what ``handle`` returns for a pause request


class Reading(NamedTuple):
    """One read of a device.

    Attributes:
        raw: The device's values as it reported them (NaN where none has come yet).
        signal: The channel's signal: a steering command [-1, 1] (steer channel) or a head
            yaw [rad], positive left (head channel).
    """

    raw: tuple[float, ...]
    signal: float


class Source(Protocol):
    """A feedback device."""

    name: str
    channel: str
    raw_names: tuple[str, ...]

    def handle(self, event: Any) -> str | None:
        """See one pygame event; returns ``PAUSE`` for a pause request, else None."""

    def read(self, state: DrivingState) -> Reading:
        """The device now (real devices ignore ``state``)."""

    def reset(self, rng: np.random.Generator) -> None:
        """An episode starts."""

    def close(self) -> None:
        """Release the device."""


@dataclass(frozen=True)
class DeviceSpec:
    """What ``--human`` names.

    Attributes:
        kind: One of ``DEVICES``.
        host: opentrack only: the address to listen on (loopback unless given).
        port: opentrack only: the UDP port, 0..65535 (0 = any free port).
        joystick: gamepad and wheel only: which joystick (``--joystick``: an index or part
            of its name, ``pick_joystick``); None takes the first.
    """

    kind: str
    host: str = "127.0.0.1"
    port: int = DEFAULT_OPENTRACK_PORT
    joystick: str | None = None

    def __str__(self) -> str:
        return f"opentrack:{self.port}" if self.kind == "opentrack" else self.kind


def parse_device(text: str) -> DeviceSpec:
    """``keyboard``, ``gamepad``, ``wheel``, ``simulated``, or ``opentrack[:[HOST:]PORT]``.

    Raises:
        UserError: Unknown device or a bad port.
    """
    kind, _, rest = text.partition(":")
    if kind not in DEVICES:
        raise UserError(f"unknown --human device {text!r} (choose from: {', '.join(DEVICES)})")
    if kind != "opentrack":
        if rest:
            raise UserError(f"--human {kind} takes no ':...' part, got {text!r}")
        return DeviceSpec(kind)
    if not rest:
        return DeviceSpec(kind)
    host, _, port_text = rest.rpartition(":")
    try:
        port = int(port_text)
    except ValueError:
        raise UserError(
            f"--human opentrack:PORT needs an integer port, got {port_text!r}"
        ) from None
    if not 0 <= port <= 65535:
        raise UserError(f"--human opentrack port must be in 0..65535, got {port}")
    return DeviceSpec(kind, host or "127.0.0.1", port)


def device_channel(spec: DeviceSpec, condition_channel: str) -> str:
    """The channel the device feeds; the simulated human feeds whichever the condition has."""
    return DEVICE_CHANNEL.get(spec.kind, condition_channel)


class KeyboardSource:
    """Arrow keys turn a virtual wheel (left: positive), which springs back when released.

    Key state comes from ``KEYDOWN``/``KEYUP`` events, so posted events drive it as real ones.

    Args:
        profile: ``rate`` and ``return_rate`` of the virtual wheel.
    """

    channel = "steer"
    raw_names: tuple[str, ...] = ("left", "right", "wheel")

    def __init__(self, profile: AxisProfile | None = None) -> None:
        import pygame

        self._pygame = pygame
        self.profile = profile or load_profile("keyboard")
        self.name = self.profile.name
        self._left = self._right = False
        self._wheel = 0.0

    def handle(self, event: Any) -> str | None:
        pg = self._pygame
        if event.type in (pg.KEYDOWN, pg.KEYUP):
            down = event.type == pg.KEYDOWN
            if event.key == pg.K_LEFT:
                self._left = down
            elif event.key == pg.K_RIGHT:
                self._right = down
        return None

    def read(self, state: DrivingState) -> Reading:
        step = state.dt
        direction = float(self._left) - float(self._right)
        if direction != 0.0:
            self._wheel += direction * self.profile.rate * step
        else:
            back = self.profile.return_rate * step
            self._wheel = math.copysign(max(abs(self._wheel) - back, 0.0), self._wheel)
        self._wheel = min(max(self._wheel, -1.0), 1.0)
        return Reading((float(self._left), float(self._right), self._wheel), self._wheel)

    def reset(self, rng: np.random.Generator) -> None:
        self._wheel = 0.0

    def close(self) -> None:
        pass


@dataclass(frozen=True)
class JoystickInfo:
    """One joystick, gamepad or wheel as SDL (through pygame) sees it.

    Attributes:
        index: SDL's device index (``--joystick N``).
        name: The device's name (``--joystick NAME`` matches a part of it).
        guid: SDL's GUID of the device model.
        axes: Axes [-].
        buttons: Buttons [-].
        hats: Hats (d-pads) [-].
    """

    index: int
    name: str
    guid: str
    axes: int
    buttons: int
    hats: int


def list_joysticks() -> list[JoystickInfo]:
    """Every joystick pygame sees now (an empty list is a normal answer: none plugged in).

    Works without a display (``SDL_VIDEODRIVER=dummy``): only SDL's joystick subsystem is
    started.
    """
    import pygame

    pygame.joystick.init()
    out = []
    for index in range(pygame.joystick.get_count()):
        device = pygame.joystick.Joystick(index)
        out.append(
            JoystickInfo(
                index,
                device.get_name(),
                device.get_guid(),
                device.get_numaxes(),
                device.get_numbuttons(),
                device.get_numhats(),
            )
        )
    return out


def pick_joystick(devices: list[JoystickInfo], choice: str | None) -> JoystickInfo:
    """The device ``--joystick`` names: an index, or a case-insensitive part of one name;
    None takes the first.

    Raises:
        UserError: No device, no such index, or a name matching none or several.
    """
    seen = "; ".join(f"{d.index}: {d.name}" for d in devices) or "none"
    if not devices:
        raise UserError("no joystick found (pygame sees none; hfbench human devices lists them)")
    if choice is None:
        return devices[0]
    if choice.strip().isdigit():
        by_index = [d for d in devices if d.index == int(choice)]
        if not by_index:
            raise UserError(f"--joystick {choice}: no such device (pygame sees {seen})")
        return by_index[0]
    matches = [d for d in devices if choice.casefold() in d.name.casefold()]
    if len(matches) != 1:
        which = "no device" if not matches else f"{len(matches)} devices"
        raise UserError(f"--joystick {choice!r} matches {which} (pygame sees {seen})")
    return matches[0]


class JoystickSource:
    """A gamepad or wheel: the profile's axis, from ``JOYAXISMOTION`` events.

    Args:
        profile: Axis, sign, deadzone, scale and pause button.
        open_device: Open a joystick pygame sees (needed for a real device's events to
            arrive); False listens to events only (tests post them).
        joystick: Which one (``pick_joystick``: an index or part of its name); None takes
            the first.

    Raises:
        UserError: ``open_device`` and pygame sees no joystick, or none ``joystick`` names.
    """

    channel = "steer"

    def __init__(
        self, profile: AxisProfile, open_device: bool = True, joystick: str | None = None
    ) -> None:
        import pygame

        self._pygame = pygame
        self.profile = profile
        self.name = profile.name
        self._device = None
        self._instance: int | None = None
        n_axes = max(profile.axis + 1, UNOPENED_AXES)
        if open_device:
            chosen = pick_joystick(list_joysticks(), joystick)
            self._device = pygame.joystick.Joystick(chosen.index)
            self._instance = self._device.get_instance_id()
            self.name = f"{profile.name} ({self._device.get_name()})"
            n_axes = max(n_axes, self._device.get_numaxes())
        self._axes = [math.nan] * n_axes
        self.raw_names = tuple(f"axis{k}" for k in range(n_axes))

    def handle(self, event: Any) -> str | None:
        pg = self._pygame
        if event.type not in (pg.JOYAXISMOTION, pg.JOYBUTTONDOWN):
            return None
        if self._instance is not None and getattr(event, "instance_id", None) != self._instance:
            return None  # another device plugged in beside the chosen one
        if event.type == pg.JOYAXISMOTION and 0 <= event.axis < len(self._axes):
            self._axes[event.axis] = float(event.value)
        elif event.type == pg.JOYBUTTONDOWN and event.button == self.profile.pause_button:
            return PAUSE
        return None

    def read(self, state: DrivingState) -> Reading:
        value = self._axes[self.profile.axis]
        signal = 0.0 if math.isnan(value) else self.profile.apply(value)
        return Reading(tuple(self._axes), min(max(signal, -1.0), 1.0))

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def close(self) -> None:
        if self._device is not None:
            self._device.quit()
            self._device = None


class OpenTrackSource:
    """Head yaw from opentrack's "UDP over network" output.

    Args:
        profile: Which of the six values is the yaw, its sign, deadzone [deg] and scale
            (degrees to radians).
        host: Address to listen on (loopback: opentrack on this machine).
        port: UDP port, 0 = a free one (see ``port``).

    Raises:
        UserError: The port cannot be bound.
    """

    channel = "head"
    raw_names: tuple[str, ...] = OPENTRACK_NAMES

    def __init__(self, profile: AxisProfile, host: str = "127.0.0.1", port: int = 4242) -> None:
        self.profile = profile
        self.name = profile.name
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.bind((host, port))
        except OSError as error:
            self._socket.close()
            raise UserError(
                f"cannot listen for opentrack on {host}:{port}: {error.strerror}"
            ) from None
        self._socket.setblocking(False)
        self.port: int = self._socket.getsockname()[1]
        """The bound port."""
        self._pose = (math.nan,) * 6
        self.packets = 0
        """Datagrams received and used so far (six finite doubles)."""
        self.bad_packets = 0
        """Datagrams received and dropped so far (the sum of ``bad_packet_kinds``)."""
        self.bad_packet_kinds: dict[str, int] = {"size": 0, "non_finite": 0}
        """Dropped datagrams by why: ``size`` (not the 48 bytes of six doubles: short, long,
        empty; every 48-byte datagram decodes as six doubles, so this is also the count of
        undecodable ones) and ``non_finite`` (a NaN or infinite value)."""

    def handle(self, event: Any) -> str | None:
        return None

    def _drain(self) -> None:
        while True:
            try:
                data = self._socket.recv(1024)
            except (BlockingIOError, InterruptedError):
                return
            if len(data) != OPENTRACK_PACKET.size:  # recv truncates a longer one to 1024
                self._drop("size")
                continue
            pose = OPENTRACK_PACKET.unpack(data)
            if all(math.isfinite(v) for v in pose):
                self._pose = pose
                self.packets += 1
            else:
                self._drop("non_finite")

    def _drop(self, kind: str) -> None:
        self.bad_packets += 1
        self.bad_packet_kinds[kind] += 1

    def read(self, state: DrivingState) -> Reading:
        self._drain()
        value = self._pose[self.profile.axis]
        return Reading(self._pose, 0.0 if math.isnan(value) else self.profile.apply(value))

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def close(self) -> None:
        self._socket.close()


class SimulatedSource:
    """The simulated human's channel used as a device (known constants, for calibration).

    Steer: the oracle's command through a ``SteerChannel`` (delay, noise, gain, bias); the
    signal is the wheel's command. Head: the gaze through a ``HeadChannel``; the signal is
    the tracked yaw [rad] (its steering command over its gain).

    Args:
        channel: ``"steer"`` or ``"head"``.
        steer_oracle: Oracle of the wheel.
        gaze: Look-ahead point of the head.
        steer_config: Wheel constants.
        head_config: Head constants.
    """

    name = "simulated human"

    def __init__(
        self,
        channel: str,
        steer_oracle: LateralLQR | PurePursuit,
        gaze: PurePursuit,
        steer_config: SteerChannelConfig | None = None,
        head_config: HeadChannelConfig | None = None,
    ) -> None:
        self.channel = channel
        self.raw_names: tuple[str, ...] = ("command",) if channel == "steer" else ("yaw",)
        self.steer_oracle = steer_oracle
        self.gaze = gaze
        self.steer_config = steer_config or SteerChannelConfig()
        self.head_config = head_config or HeadChannelConfig()
        self._signal: SteerChannel | HeadChannel | None = None
        self._rng = np.random.default_rng(0)

    def handle(self, event: Any) -> str | None:
        return None

    def read(self, state: DrivingState) -> Reading:
        if self._signal is None or self._signal.dt != state.dt:
            if self.channel == "steer":
                self._signal = SteerChannel(self.steer_config, state.dt)
            else:
                self._signal = HeadChannel(self.head_config, state.dt)
            self._signal.reset(self._rng)
        if self.channel == "steer":
            value = self._signal(self.steer_oracle.steer(state))
        else:
            command = self._signal(gaze_yaw(state, self.gaze.lookahead_point(state)))
            value = command / self.head_config.gain
        return Reading((value,), value)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        if self._signal is not None:
            self._signal.reset(rng)

    def close(self) -> None:
        pass
