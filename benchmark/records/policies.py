"""Saved agents: every run's final policy, in Stable-Baselines3's zip format.

The convention every trainer of the suite follows: the policy of the run whose file is
``DIR/runs/<stem>.json`` lives at ``DIR/policies/<stem>.zip`` and loads with
``stable_baselines3.SAC.load``; the run file's ``"policy_file"`` holds that path relative
to ``DIR`` (``"policies/<stem>.zip"``), or ``null`` when the sweep ran with
``--no-save-policy``. The zip is written before the run file and atomically (temp file,
then rename), so a complete run file never names a half-written policy.

A policy zip comes from a results folder, so it is not trusted (``SECURITY.md``): SB3's
``data`` member pickles classes and spaces with cloudpickle, and ``SAC.load`` unpickles
them, which runs whatever code the file carries. The zip therefore also holds
``hfbench_policy.json`` (``SETTINGS_MEMBER``), plain JSON: the policy class's SB3 alias,
its keyword arguments and both spaces. ``load_policy`` rebuilds the policy from that and
the weights of ``policy.pth`` (``torch.load(..., weights_only=True)``) and never reads
``data``; ``stable_baselines3.SAC.load`` still reads the zip for those who trust it.
"""

from __future__ import annotations

import base64
import io
import json
import math
import pickle
import zipfile
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hfbench.records.held_signals import stop_signals_held
from hfbench.records.pickle_scan import unknown_globals
from hfbench.records.untrusted_files import MAX_POLICY_BYTES, read_bytes
from hfbench.scenarios.common.atomic_file import atomic_open
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json

if TYPE_CHECKING:
    import gymnasium
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.policies import BasePolicy

    from hfbench.protocol.config import RunConfig

POLICIES_FOLDER = "policies"
POLICY_SUFFIX = ".zip"
SETTINGS_MEMBER = "hfbench_policy.json"  # plain settings beside SB3's members in the zip
WEIGHTS_MEMBER = "policy.pth"  # SB3's state_dict of the policy (actor and critics)
SB3_DATA_MEMBER = "data"  # SB3's settings, partly cloudpickled: checked, never unpickled
SETTINGS_VERSION = 1
# The policy keyword arguments a plain setting may carry (SB3 2.9 ``SACPolicy.__init__``);
# the others name classes, which plain JSON cannot (and a file must not) choose.
PLAIN_POLICY_KWARGS = frozenset(
    {
        "net_arch",
        "use_sde",
        "log_std_init",
        "use_expln",
        "clip_mean",
        "normalize_images",
        "n_critics",
        "share_features_extractor",
    }
)
POLICY_ALIASES = ("MlpPolicy", "CnnPolicy")
# Bounds that keep a crafted file from allocating what no run of the suite has.
MAX_SETTINGS_BYTES = 1 << 20  # [bytes]
MAX_WEIGHTS_BYTES = 1 << 31  # [bytes] uncompressed policy.pth
MAX_SB3_DATA_BYTES = 1 << 28  # [bytes] uncompressed data (it holds the last observation)
MAX_SPACE_ELEMENTS = 1 << 24  # elements of an observation or action
MAX_LAYERS = 16
MAX_LAYER_WIDTH = 1 << 14  # units of one hidden layer


def policy_file(config: RunConfig) -> str:
    """The run record's ``"policy_file"``: ``policies/<run file stem>.zip`` (relative to DIR)."""
    stem = config.file_name().removesuffix(".json")
    return f"{POLICIES_FOLDER}/{stem}{POLICY_SUFFIX}"


def policy_bytes(model: BaseAlgorithm) -> bytes:
    """The model in SB3's zip format (``model.save``) with its plain settings
    (``SETTINGS_MEMBER``) added, as bytes (to write or send)."""
    settings = json.dumps(policy_settings(model), allow_nan=False, sort_keys=True)
    buffer = io.BytesIO()
    with stop_signals_held():  # a stop inside SB3's zip writer would read as a crash
        model.save(buffer)
        with zipfile.ZipFile(buffer, "a", compression=zipfile.ZIP_DEFLATED) as archive:
            member = zipfile.ZipInfo(SETTINGS_MEMBER)  # a fixed date: equal runs, equal bytes
            member.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(member, settings)
    return buffer.getvalue()


def policy_settings(model: BaseAlgorithm) -> dict[str, Any]:
    """What rebuilds the model's policy without unpickling: the SB3 alias of its class,
    its (plain) keyword arguments and both spaces.

    Raises:
        ValueError: The policy is not one the suite trains (an alias of
            ``POLICY_ALIASES``, plain keyword arguments, ``Box`` spaces).
    """
    aliases = [a for a in POLICY_ALIASES if model.policy_aliases.get(a) is model.policy_class]
    kwargs = dict(model.policy_kwargs)
    if not aliases or not set(kwargs) <= PLAIN_POLICY_KWARGS:
        raise ValueError(f"not a policy the suite saves: {model.policy_class}, {kwargs}")
    if json.loads(json.dumps(kwargs)) != kwargs:
        raise ValueError(f"policy keyword arguments are not plain JSON: {kwargs}")
    return {
        "version": SETTINGS_VERSION,
        "algorithm": "SAC",  # FeedbackSAC saves as a plain SAC zip
        "policy": aliases[0],
        "policy_kwargs": kwargs,
        "observation_space": space_to_json(model.observation_space),
        "action_space": space_to_json(model.action_space),
    }


def _plain_number(value: float) -> float | str:
    return value if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def space_to_json(space: gymnasium.spaces.Space) -> dict[str, Any]:
    """A ``Box`` as plain JSON: shape, dtype, bounds (one number where all are equal,
    ``"inf"``/``"-inf"`` for infinite ones).

    Raises:
        ValueError: Not a ``Box``.
    """
    import gymnasium
    import numpy as np

    if not isinstance(space, gymnasium.spaces.Box):
        raise ValueError(f"only Box spaces are saved as plain settings, not {space}")

    def bound(values: np.ndarray) -> float | str | list[float | str]:
        flat = values.astype(np.float64).ravel()
        if flat.size and np.all(flat == flat[0]):
            return _plain_number(float(flat[0]))
        return [_plain_number(float(v)) for v in flat]

    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": np.dtype(space.dtype).name,
        "low": bound(space.low),
        "high": bound(space.high),
    }


def _number(value: Any, where: str) -> float:
    if value in ("inf", "-inf"):
        return float(value)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{where}: not a number")
    return float(value)


def space_from_json(data: Any, where: str) -> gymnasium.spaces.Box:
    """Inverse of ``space_to_json``, checked field by field and bounded in size.

    Raises:
        ValueError: A field is missing, of the wrong type, out of range or too large.
    """
    import gymnasium
    import numpy as np

    if not isinstance(data, dict) or data.get("type") != "Box":
        raise ValueError(f"{where}: not a Box")
    shape = data.get("shape")
    if (
        not isinstance(shape, list)
        or not 1 <= len(shape) <= 4
        or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in shape)
        or math.prod(shape) > MAX_SPACE_ELEMENTS
    ):
        raise ValueError(
            f"{where}: shape is not 1 to 4 positive sizes of at most {MAX_SPACE_ELEMENTS} elements"
        )
    dtype = data.get("dtype")
    if dtype not in ("float32", "float64", "uint8"):
        raise ValueError(f"{where}: dtype must be float32, float64 or uint8")
    bounds = []
    for name in ("low", "high"):
        value = data.get(name)
        if isinstance(value, list):
            if len(value) != math.prod(shape):
                raise ValueError(f"{where}: {name} does not fit the shape")
            numbers = [_number(v, f"{where}.{name}") for v in value]
            array = np.array(numbers, dtype=dtype).reshape(shape)
        else:
            array = np.full(shape, _number(value, f"{where}.{name}"), dtype=dtype)
        bounds.append(array)
    if np.any(bounds[0] > bounds[1]):
        raise ValueError(f"{where}: low is above high")
    return gymnasium.spaces.Box(bounds[0], bounds[1], shape=tuple(shape), dtype=np.dtype(dtype))


def _policy_kwargs(data: Any) -> dict[str, Any]:
    if not isinstance(data, dict) or not set(data) <= PLAIN_POLICY_KWARGS:
        raise ValueError(f"policy_kwargs may hold only {sorted(PLAIN_POLICY_KWARGS)}")
    arch = data.get("net_arch", [])
    layers = arch if isinstance(arch, list) else [arch]
    if isinstance(arch, dict):  # SB3's {"pi": [...], "qf": [...]}
        if not set(arch) <= {"pi", "qf"}:
            raise ValueError("net_arch may name only pi and qf")
        layers = [w for part in arch.values() for w in (part if isinstance(part, list) else [0])]
    if len(layers) > 2 * MAX_LAYERS or not all(
        isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_LAYER_WIDTH for w in layers
    ):
        raise ValueError(f"net_arch: at most {MAX_LAYERS} layers of 1 to {MAX_LAYER_WIDTH} units")
    for name in ("use_sde", "use_expln", "normalize_images", "share_features_extractor"):
        if name in data and not isinstance(data[name], bool):
            raise ValueError(f"policy_kwargs.{name} must be true or false")
    if "n_critics" in data and data["n_critics"] not in range(1, 11):
        raise ValueError("policy_kwargs.n_critics must be 1 to 10")
    for name in ("log_std_init", "clip_mean"):
        if name in data and data[name] in ("inf", "-inf"):
            raise ValueError(f"policy_kwargs.{name} must be finite")
        if name in data:
            _number(data[name], f"policy_kwargs.{name}")
    return data


def _read_member(archive: zipfile.ZipFile, name: str, limit: int) -> bytes:
    try:
        info = archive.getinfo(name)
    except KeyError:
        raise ValueError(f"it has no {name}") from None
    if info.file_size > limit:
        raise ValueError(f"its {name} is larger than {limit} bytes")
    with archive.open(info) as member:
        data = member.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"its {name} is larger than {limit} bytes")
    return data


def check_sb3_data(archive: zipfile.ZipFile) -> None:
    """Refuse a zip whose SB3 ``data`` member pickles more than SB3's own objects (read
    with ``pickle_scan``, never unpickled): ``SAC.load`` would run that code.

    Raises:
        ValueError: A ``:serialized:`` entry names a global outside
            ``pickle_scan.SB3_GLOBALS`` or is not a readable pickle.
    """
    if SB3_DATA_MEMBER not in archive.namelist():
        return
    document = json.loads(_read_member(archive, SB3_DATA_MEMBER, MAX_SB3_DATA_BYTES))
    if not isinstance(document, dict):
        raise ValueError(f"its {SB3_DATA_MEMBER} member is not a JSON object")
    for key, value in document.items():
        if not (isinstance(value, dict) and isinstance(value.get(":serialized:"), str)):
            continue
        try:
            names = unknown_globals(base64.b64decode(value[":serialized:"], validate=True))
        except ValueError:  # binascii.Error included
            names = ["an unreadable pickle"]
        if names:
            shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
            raise ValueError(
                f"its {SB3_DATA_MEMBER} entry {key[:40]!r} would run code when unpickled "
                f"({shown}); do not open it with stable_baselines3's load"
            )


def _rebuild(archive: zipfile.ZipFile) -> BasePolicy:
    import torch
    from stable_baselines3 import SAC

    check_sb3_data(archive)
    settings = parse_json(_read_member(archive, SETTINGS_MEMBER, MAX_SETTINGS_BYTES))
    if not isinstance(settings, dict) or settings.get("version") != SETTINGS_VERSION:
        raise ValueError(f"its {SETTINGS_MEMBER} is not version {SETTINGS_VERSION}")
    if settings.get("algorithm") != "SAC" or settings.get("policy") not in POLICY_ALIASES:
        raise ValueError(f"it is not an SAC {' or '.join(POLICY_ALIASES)}")
    observation_space = space_from_json(settings.get("observation_space"), "observation_space")
    action_space = space_from_json(settings.get("action_space"), "action_space")
    if action_space.dtype.kind != "f":
        raise ValueError("action_space: SAC needs a float Box")
    kwargs = _policy_kwargs(settings.get("policy_kwargs", {}))
    weights = _read_member(archive, WEIGHTS_MEMBER, MAX_WEIGHTS_BYTES)
    # weights_only: tensors and plain containers only, never a pickled object.
    state = torch.load(io.BytesIO(weights), map_location="cpu", weights_only=True)
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise ValueError(f"its {WEIGHTS_MEMBER} is not a state_dict of tensors")
    policy_class = SAC.policy_aliases[settings["policy"]]
    # What SAC._setup_model builds (SB3 2.9); the learning rate only feeds the optimiser.
    policy = policy_class(observation_space, action_space, lambda _: 0.0, **kwargs)
    policy.load_state_dict(state, strict=True)  # RuntimeError on any missing or extra key
    policy.set_training_mode(False)
    return policy


def write_policy(out: Path, config: RunConfig, data: bytes) -> str:
    """Write a policy zip atomically to ``out/policies/``; returns its ``policy_file``.

    Args:
        out: Sweep folder (``DIR``).
        config: The run.
        data: ``policy_bytes`` of the trained model.
    """
    relative = policy_file(config)
    with atomic_open(out / relative) as f:
        f.write(data)
    return relative


def load_policy(path: Path, root: Path | None = None) -> BasePolicy:
    """Load a saved policy on the CPU without unpickling anything: the SB3 policy (an
    ``SACPolicy``: ``predict``, ``observation_space``, ``action_space``) rebuilt from the
    zip's plain settings and its weights (loaded with ``weights_only=True``).

    Args:
        path: The policy zip.
        root: The results folder it was found in (a file linking outside it is not read),
            or None for a file named on the command line.

    Raises:
        UserError: The file is missing, links outside ``root``, is no regular file or over
            ``MAX_POLICY_BYTES``, is not a zip of the suite, or its settings or weights
            are malformed, out of bounds or do not fit each other.
    """
    if not path.is_file():
        raise UserError(f"policy file not found: {path}")
    try:
        data = read_bytes(path, path.resolve().parent if root is None else root, MAX_POLICY_BYTES)
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            return _rebuild(archive)
    except (
        zipfile.BadZipFile,
        zlib.error,
        pickle.UnpicklingError,  # weights_only refused an object (a payload, say)
        EOFError,
        KeyError,
        ValueError,
        TypeError,
        RuntimeError,
        OSError,
        RecursionError,
        MemoryError,
    ) as error:
        reason = " ".join(str(error).split())[:200] or type(error).__name__
        raise UserError(f"{path}: not a loadable SAC policy ({reason})") from None
