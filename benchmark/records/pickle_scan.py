"""What a pickle would import, read without running it.

SB3's zip (``data``) holds cloudpickled objects, and unpickling one calls whatever
callables it names. The suite never unpickles them (``policies.load_policy`` rebuilds the
policy from plain settings), but it names a zip that carries more than SB3's own pickles
as hostile instead of replaying it silently: a colleague who trusts the file would run
its code with ``stable_baselines3.SAC.load``. ``pickle_globals`` walks the opcodes with
``pickletools.genops`` and a model of the unpickler's stack (each opcode's documented
``stack_before`` and ``stack_after``), so that a global built from strings on the stack
(``STACK_GLOBAL``, protocol 4 and later) is resolved as the unpickler would resolve it.
"""

from __future__ import annotations

import pickletools
from typing import Any

# Every global the pickles of an SB3 2.9 SAC zip name (its ``:serialized:`` entries: the
# policy and buffer classes, spaces, numpy arrays and generators, deques, schedules).
SB3_GLOBALS = frozenset(
    {
        ("stable_baselines3.sac.policies", "SACPolicy"),
        ("stable_baselines3.sac.policies", "CnnPolicy"),
        ("stable_baselines3.sac.policies", "MultiInputPolicy"),
        ("stable_baselines3.common.buffers", "ReplayBuffer"),
        ("stable_baselines3.common.type_aliases", "TrainFreq"),
        ("stable_baselines3.common.type_aliases", "TrainFrequencyUnit"),
        ("stable_baselines3.common.utils", "FloatSchedule"),
        ("stable_baselines3.common.utils", "ConstantSchedule"),
        ("gymnasium.spaces.box", "Box"),
        ("collections", "deque"),
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy.random._pickle", "__generator_ctor"),
        ("numpy.random._pickle", "__bit_generator_ctor"),
        ("numpy.random._pcg64", "PCG64"),
        ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
        ("numpy.random.bit_generator", "SeedSequence"),
    }
)
# Opcodes that fetch objects from outside the pickle (persistent ids, copyreg's registry).
_OPAQUE = frozenset({"PERSID", "BINPERSID", "EXT1", "EXT2", "EXT4"})
_STRINGS = frozenset({"SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "UNICODE"})
_MARK = object()  # the unpickler's mark on the modelled stack
_OTHER = object()  # any object the model does not need to know


def pickle_globals(data: bytes) -> set[tuple[str, str]]:
    """The ``(module, name)`` of every global a pickle would import (and might call).

    Args:
        data: The pickle's bytes.

    Returns:
        The globals named by ``GLOBAL``, ``INST`` and ``STACK_GLOBAL`` opcodes.

    Raises:
        ValueError: The bytes are not a well-formed pickle, a global's name is not a
            string the model can follow, or an opcode loads objects from outside it.
    """
    found: set[tuple[str, str]] = set()
    stack: list[Any] = []
    memo: dict[int, Any] = {}
    for opcode, arg, _ in pickletools.genops(data):
        name = opcode.name
        if name in _OPAQUE:
            raise ValueError(f"opcode {name} loads an object from outside the pickle")
        if name in ("GLOBAL", "INST"):
            module, _, qualified = str(arg).partition(" ")
            found.add((module, qualified))
        elif name == "STACK_GLOBAL":
            if len(stack) < 2 or not all(isinstance(s, str) for s in stack[-2:]):
                raise ValueError("a global whose name is not a plain string")
            found.add((stack[-2], stack[-1]))
        elif name == "MEMOIZE":
            memo[len(memo)] = _top(stack)
            continue
        elif name in ("PUT", "BINPUT", "LONG_BINPUT"):
            memo[_memo_key(arg)] = _top(stack)
            continue
        elif name in ("GET", "BINGET", "LONG_BINGET"):
            if _memo_key(arg) not in memo:
                raise ValueError(f"memo key {arg} read before it is written")
            stack.append(memo[_memo_key(arg)])
            continue
        elif name == "DUP":
            stack.append(_top(stack))
            continue
        _apply(stack, opcode, arg if name in _STRINGS else _OTHER)
    return found


def _memo_key(arg: object) -> int:
    """The memo index a PUT or GET opcode names (pickletools decodes it as an int)."""
    if not isinstance(arg, int):
        raise ValueError(f"a memo key that is not an integer: {arg!r}")
    return arg


def _top(stack: list[Any]) -> Any:
    if not stack:
        raise ValueError("an opcode reads an empty stack")
    return stack[-1]


def _apply(stack: list[Any], opcode: pickletools.OpcodeInfo, pushed: Any) -> None:
    """Pop what ``opcode`` takes (down to the mark where it takes a slice), push its result."""
    before = opcode.stack_before
    if pickletools.markobject in before:
        below = before.index(pickletools.markobject)  # items under the mark it also takes
        marks = [i for i, item in enumerate(stack) if item is _MARK]
        if not marks:
            raise ValueError(f"opcode {opcode.name} without a mark")
        del stack[marks[-1] :]
    else:
        below = len(before)
    if len(stack) < below:
        raise ValueError(f"opcode {opcode.name} reads an empty stack")
    if below:
        del stack[-below:]
    for item in opcode.stack_after:
        stack.append(_MARK if item is pickletools.markobject else pushed)


def unknown_globals(data: bytes) -> list[str]:
    """The globals of a pickle outside ``SB3_GLOBALS``, as ``module.name``, sorted.

    Raises:
        ValueError: As ``pickle_globals``.
    """
    return sorted(f"{m}.{n}" for m, n in pickle_globals(data) - SB3_GLOBALS)
