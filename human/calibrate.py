"""A person's simulated twin: the channel model's constants fitted to a session recording.

The recording holds, per step, the person's signal and the oracle's command (and gaze) on
the same true state. Least squares against them:

* steer channel — ``signal[t] = gain * oracle[t - d] + bias + noise``: for each delay of
  ``d`` whole steps (0 .. ``MAX_DELAY``), ``gain`` and ``bias`` by linear least squares; the
  delay with the smallest residual wins, ``noise_std`` is the residual's standard
  deviation. These are ``SteerChannelConfig``'s ``delay``, ``noise_std``, ``gain``, ``bias``.
* head channel — ``yaw[t] = k * h[t] + noise``, ``h`` the gaze through a first-order lag of
  time constant ``tau`` (``HeadChannel``'s model, started at the episode's first gaze): for
  each ``tau`` on a grid, ``k`` by least squares; the best ``tau`` wins. The twin is
  ``HeadChannelConfig(time_constant=tau, measurement_noise=noise, gain=head_gain * k)``.
  The twin's Kalman filter then smooths that noise, which a person's tracker output
  (already filtered by opentrack) does not get again.

Steps where the person's signal or the oracle's command sits at full lock (|value| >=
``SATURATION``) are left out: clipping is not part of the linear model. Episodes are fitted
together, never across their boundaries.

A twin is only as good as its fit: ``calibrate`` refuses a session whose best fit explains
less than ``MIN_R2`` = 0.2 of the signal's variance (R² < 0.2), or whose gain is not
positive (the person steered against the road, or the device's axis is inverted): such a
session shows no relation between the input and the road (uniform random input fits with
R² of 0.003-0.07, the best of the delays tried), and its "twin" would be noise. The simulated
human with a 0.3 s delay and 0.05 noise fits with R² 0.97.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.oracles.human_model.channels import HeadChannelConfig, SteerChannelConfig
from hfbench.scenarios.common.errors import UserError

MAX_DELAY = 2.0  # [s] longest reaction delay tried
SATURATION = 0.98  # [-] steering commands beyond this are at the clip
TAU_GRID = np.round(np.arange(0.05, 2.0001, 0.01), 4)  # [s] head time constants tried
MIN_SAMPLES = 20  # fewer usable steps than this cannot be fitted
MIN_R2 = 0.2  # [-] a fit explaining less of the signal's variance is refused (no relation)


@dataclass(frozen=True)
class Fit:
    """The fitted constants of one channel.

    Attributes:
        channel: ``"steer"`` or ``"head"``.
        params: Fields of ``SteerChannelConfig`` or ``HeadChannelConfig`` and their values.
        samples: Steps used [-].
        rmse: Root-mean-square residual (steering command, or head yaw [rad]).
        r2: Share of the signal's variance the model explains [-], <= 1.
        delay_steps: Steer: the fitted delay in env steps; head: None.
    """

    channel: str
    params: dict[str, float]
    samples: int
    rmse: float
    r2: float
    delay_steps: int | None = None


def _episodes(table: Any) -> list[np.ndarray]:
    """Row indices of each episode, in step order."""
    episode = np.asarray(table.column("episode").to_numpy(), dtype=np.int64)
    return [np.flatnonzero(episode == e) for e in np.unique(episode)]


def fit_steer(signal: np.ndarray, oracle: np.ndarray, episodes: list[np.ndarray], dt: float) -> Fit:
    """Fit delay, gain, bias and noise of the wheel.

    Args:
        signal: The person's steering command per step, shape (n,).
        oracle: The oracle's command on the same states, shape (n,).
        episodes: Row indices of each episode (step order).
        dt: Env step [s], > 0.

    Raises:
        UserError: Too few usable steps.
    """
    best: tuple[float, int, float, float, float, int, float] | None = None
    for d in range(round(MAX_DELAY / dt) + 1):
        ys, xs = [], []
        for rows in episodes:
            if len(rows) > d:
                ys.append(signal[rows[d:]])
                xs.append(oracle[rows[: len(rows) - d]])
        if not ys:
            break
        y, x = np.concatenate(ys), np.concatenate(xs)
        ok = np.isfinite(y) & np.isfinite(x) & (np.abs(y) < SATURATION) & (np.abs(x) < SATURATION)
        y, x = y[ok], x[ok]
        if y.size < MIN_SAMPLES:
            continue
        design = np.stack([x, np.ones_like(x)], axis=1)
        (gain, bias), *_ = np.linalg.lstsq(design, y, rcond=None)
        residual = y - design @ np.array([gain, bias])
        ssr = float(residual @ residual)
        rmse = math.sqrt(ssr / y.size)
        if best is None or rmse < best[0]:
            sst = float(((y - y.mean()) ** 2).sum())
            r2 = 1.0 - ssr / sst if sst > 0 else 0.0
            noise = math.sqrt(ssr / max(y.size - 2, 1))
            best = (rmse, d, float(gain), float(bias), noise, y.size, r2)
    if best is None:
        raise UserError(f"too few usable steps to fit the steer channel (need {MIN_SAMPLES})")
    rmse, d, gain, bias, noise, n, r2 = best
    params = {"delay": round(d * dt, 6), "noise_std": noise, "gain": gain, "bias": bias}
    return Fit("steer", params, n, rmse, r2, delay_steps=d)


def _lag(gaze: np.ndarray, decay: float) -> np.ndarray:
    h = np.empty_like(gaze)
    h[0] = gaze[0]
    for t in range(1, gaze.size):
        h[t] = decay * h[t - 1] + (1.0 - decay) * gaze[t]
    return h


def fit_head(
    yaw: np.ndarray, gaze: np.ndarray, episodes: list[np.ndarray], dt: float, head_gain: float
) -> Fit:
    """Fit lag, gain and noise of the head.

    Args:
        yaw: The person's head yaw per step [rad], shape (n,).
        gaze: The gaze yaw to the oracle's look-ahead point on the same states [rad], (n,).
        episodes: Row indices of each episode (step order).
        dt: Env step [s], > 0.
        head_gain: The session's steering command per radian of yaw [1/rad].

    Raises:
        UserError: Too few usable steps.
    """
    best: tuple[float, float, float, float, int, float] | None = None
    for tau in TAU_GRID:
        decay = math.exp(-dt / tau)
        hs, ys = [], []
        for rows in episodes:
            g, y = gaze[rows], yaw[rows]
            if rows.size and np.isfinite(g).all():
                hs.append(_lag(g, decay))
                ys.append(y)
        if not hs:
            break
        h, y = np.concatenate(hs), np.concatenate(ys)
        ok = np.isfinite(y) & (np.abs(head_gain * h) < SATURATION)
        h, y = h[ok], y[ok]
        if y.size < MIN_SAMPLES or not (h @ h) > 0:
            continue
        k = float(h @ y / (h @ h))
        residual = y - k * h
        ssr = float(residual @ residual)
        rmse = math.sqrt(ssr / y.size)
        if best is None or rmse < best[0]:
            sst = float(((y - y.mean()) ** 2).sum())
            r2 = 1.0 - ssr / sst if sst > 0 else 0.0
            best = (rmse, float(tau), k, math.sqrt(ssr / max(y.size - 1, 1)), y.size, r2)
    if best is None:
        raise UserError(f"too few usable steps to fit the head channel (need {MIN_SAMPLES})")
    rmse, tau, k, noise, n, r2 = best
    params = {"time_constant": tau, "measurement_noise": noise, "gain": head_gain * k}
    return Fit("head", params, n, rmse, r2)


def calibrate(table: Any, meta: dict[str, Any], min_r2: float = MIN_R2) -> Fit:
    """Fit the twin of a session (``recording.read_session``'s table and metadata).

    Args:
        table: The session's rows.
        meta: Its metadata.
        min_r2: The least share of the signal's variance the fit must explain [-].

    Raises:
        UserError: Too few usable steps, or no relation between input and road: R² below
            ``min_r2`` or a gain that is not positive.
    """
    episodes = _episodes(table)
    signal = np.asarray(table.column("signal").to_numpy(), dtype=np.float64)
    dt = float(meta["dt"])
    if meta["channel"] == "steer":
        oracle = np.asarray(table.column("oracle_steer").to_numpy(), dtype=np.float64)
        fit = fit_steer(signal, oracle, episodes, dt)
    else:
        gaze = np.asarray(table.column("gaze_yaw").to_numpy(), dtype=np.float64)
        fit = fit_head(signal, gaze, episodes, dt, float(meta["head_gain"]))
    gain = fit.params["gain"]
    if not fit.r2 >= min_r2 or not gain > 0:
        raise UserError(
            f"no relation between the {fit.channel} input and the road in this session "
            f"(R² {fit.r2:.3f}, needs >= {min_r2}; gain {gain:+.3f}, needs > 0): "
            "no channel profile written"
        )
    return fit


# ---------------------------------------------------------------------- channel profiles

CONFIG_OF: dict[str, type[SteerChannelConfig] | type[HeadChannelConfig]] = {
    "steer": SteerChannelConfig,
    "head": HeadChannelConfig,
}


def write_channel_profile(path: Path, fit: Fit, source: str) -> None:
    """Write the twin as a channel profile (TOML) for ``hfbench run --channel-profile``."""
    lines = [
        "# A person's simulated twin, fitted by `hfbench human calibrate`.",
        "# Use it with: hfbench run --channel-profile THIS_FILE",
        f'channel = "{fit.channel}"',
        f"session = {_toml_string(source)}",
        "",
        "[params]",
        *[f"{k} = {v!r}" for k, v in fit.params.items()],
        "",
        "[fit]",
        f"samples = {fit.samples}",
        f"rmse = {fit.rmse!r}",
        f"r2 = {fit.r2!r}",
        "",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def load_channel_profile(path: Path) -> tuple[str, dict[str, float]]:
    """A channel profile: its channel and the channel constants.

    Raises:
        UserError: Missing file, bad TOML, unknown channel or keys, bad values.
    """
    import tomllib

    if not path.is_file():
        raise UserError(f"no such channel profile: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UserError(f"channel profile {path}: {error}") from None
    channel = data.get("channel")
    if channel not in CONFIG_OF:
        raise UserError(f"channel profile {path}: channel must be 'steer' or 'head'")
    params = data.get("params")
    if not isinstance(params, dict) or not params:
        raise UserError(f"channel profile {path}: needs a [params] table")
    known = {f.name for f in fields(CONFIG_OF[channel])}
    unknown = sorted(set(params) - known)
    if unknown:
        raise UserError(
            f"channel profile {path}: unknown {channel} constants {', '.join(unknown)} "
            f"(known: {', '.join(sorted(known))})"
        )
    values: dict[str, float] = {}
    for key, value in params.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise UserError(f"channel profile {path}: {key} must be a finite number")
        values[key] = float(value)
    try:
        CONFIG_OF[channel](**values)
    except ValueError as error:
        raise UserError(f"channel profile {path}: {error}") from None
    return channel, values
