"""Checks shared by the whole package: config fields, command-line values, arguments and arrays.

One rule for each kind of check, so that a bad value is refused with the same
message wherever it is given.

Config fields. ``check_fields(config)`` is the first line of a config's
``__post_init__``; the config then checks only its value ranges. It first makes
values plain (numpy scalars become Python ``bool`` / ``int`` / ``float``, so that
a config saved in a skill file loads with ``weights_only=True``; lists and arrays
given for tuple fields, as JSON and command lines give them, become tuples). It
then refuses, from the field annotations, what a range check cannot see and what
would otherwise go wrong much later, or silently:

* ``bool`` fields take only ``True`` / ``False`` (the string ``"false"`` is truthy);
* ``int`` fields take only integers (not ``2.5``, not ``True``);
* ``float`` fields take any real number but NaN and +-inf (``nan > 0`` is False, so
  ``if not x > 0`` catches NaN, but nothing catches ``inf`` learning rates);
* ``str`` fields take only strings; ``tuple[T, ...]`` / ``tuple[T, U]`` fields
  take tuples whose items pass ``T``;
* ``X | None`` takes ``None`` or what ``X`` takes. Other annotations (arrays,
  objects, ``dict``) are left to the config.

Command lines. ``coerce_text(text, annotation)`` turns a command-line string into
a value of a field's type (``"false"`` -> ``False``, ``"1e4"`` -> ``10000`` for an
``int``), so that command lines and configs share these rules; ``positive_int``
and its kin are the ``argparse`` types of every command's counts (``path_option`` of its
paths); ``reader_may_stop`` ends a command quietly when its reader stops reading
(``cmd | head``).

Arguments. ``check_instance`` refuses an argument that must be one of the
package's objects (a ``Road``) with ``WrongTypeError``, a ``TypeError`` that is
also a ``ValueError``; ``check_widths`` checks the hidden layer sizes of every
network config; ``random_generator`` / ``seeded_generator`` turn seeds into numpy
generators; ``path_argument`` refuses a path that is ``None`` or empty; ``file_in_the_way`` finds the
file that blocks an output folder.

Arrays. ``float_array`` (an array built once) and ``real_array`` (the inputs of
every step) refuse what is not real numbers; ``check_shape`` and ``check_finite``
are the array checks every public function of the package uses, and
``checked_real_array`` is all three for a step's input.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import dataclasses
import functools
import math
import numbers
import os
import select
import sys
import types
import typing
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np

# --- config fields -------------------------------------------------------------------------------


def check_fields(config: Any) -> None:
    """Make the fields of dataclass ``config`` plain, then raise ``ValueError`` naming the first
    that is not of its annotated type."""
    hints = _hints(type(config))  # type: ignore[arg-type]  # mypy takes a class for unhashable
    for f in dataclasses.fields(config):
        value = _plain(getattr(config, f.name), hints[f.name])
        object.__setattr__(config, f.name, value)  # works on frozen dataclasses too, as in __post_init__
        problem = _problem(value, hints[f.name])
        if problem:
            raise ValueError(f"{type(config).__name__}.{f.name} must be {problem}, got {value!r}")


def plain_dict(config: Any) -> dict:
    """A config's fields by name, tuples as lists: what JSON and skill files store."""
    return {f.name: (list(v) if isinstance(v := getattr(config, f.name), tuple) else v)
            for f in dataclasses.fields(config)}


def field_type(config_type: type, name: str) -> object:
    """The resolved annotation of field ``name`` of dataclass ``config_type``."""
    return _hints(config_type)[name]


@functools.cache
def _hints(config_type: type) -> dict[str, object]:
    """Resolved field annotations, once per class (configs are built per episode)."""
    return typing.get_type_hints(config_type)


def _union_args(annotation: object) -> tuple:
    """The options of a union annotation (``X | None`` -> ``(X, NoneType)``); ``(annotation,)`` otherwise."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return typing.get_args(annotation)
    return (annotation,)


def _plain(value: object, annotation: object) -> object:
    """A numpy scalar as its Python value; a list or array for a tuple field as a tuple of plain items."""
    if isinstance(value, np.generic):
        return value.item()
    is_tuple_field = any(typing.get_origin(option) is tuple for option in _union_args(annotation))
    if is_tuple_field and isinstance(value, (list, tuple, np.ndarray)):
        items = value.tolist() if isinstance(value, np.ndarray) else value
        return tuple(v.item() if isinstance(v, np.generic) else v for v in items)
    return value


def _problem(value: object, annotation: object) -> str | None:
    """What ``value`` would have to be to match ``annotation``; None when it matches (or is not checked)."""
    options = _union_args(annotation)
    if len(options) > 1:
        problems = [_problem(value, option) for option in options]
        return None if None in problems else " or ".join(p for p in problems if p)
    if annotation is type(None):
        return None if value is None else "None"
    if annotation is bool:
        return None if isinstance(value, bool) else "True or False"
    if annotation is int:
        return None if is_int(value) else "an integer"
    if annotation is float:
        return None if is_finite_real(value) else "a finite number"
    if annotation is str:
        return None if isinstance(value, str) else "a string"
    if typing.get_origin(annotation) is tuple:
        args = typing.get_args(annotation)
        if not isinstance(value, tuple):
            return "a tuple"
        items = args[:1] * len(value) if len(args) == 2 and args[1] is Ellipsis else args
        if len(items) != len(value):
            return f"a tuple of {len(items)} items"
        for item, item_type in zip(value, items):
            problem = _problem(item, item_type)
            if problem:
                return f"a tuple of items that are each {problem}"
        return None
    return None


# --- scalars -------------------------------------------------------------------------------------


def is_int(value: object) -> TypeGuard[int]:
    """True for integers of any kind (Python, numpy), False for bools, floats and the rest."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_bool(value: object) -> TypeGuard[bool]:
    """True for ``True`` / ``False`` (Python or numpy), False for the rest (``"false"`` and ``0`` included)."""
    return isinstance(value, (bool, np.bool_))


def is_finite_real(value: object) -> TypeGuard[float]:
    """True for a finite real number (Python or numpy), False for bools, NaN, infinities and the rest."""
    return isinstance(value, numbers.Real) and not is_bool(value) and math.isfinite(value)


# --- command lines -------------------------------------------------------------------------------

_BOOL_WORDS = {"true": True, "false": False, "1": True, "0": False, "yes": True, "no": False}


def coerce_text(text: str, annotation: object) -> object:
    """``text`` from a command line as a value for a field annotated ``annotation``.

    Python literals are read as such (``0.02``, ``(256, 256)``, ``None``); anything
    else stays a string (``random``). Booleans also take true/false/yes/no/1/0 in any
    case, an ``int`` field takes an integral float such as ``1e4``, and a ``float``
    field reads ``1`` as ``1.0`` (so equal settings look equal in a run's name). The
    result is not checked here: the config's ``check_fields`` does that, with its message.
    """
    options = _union_args(annotation)
    word = text.strip().lower()
    if bool in options and word in _BOOL_WORDS:
        return _BOOL_WORDS[word]
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text
    if int in options and float not in options and isinstance(value, float) and value.is_integer():
        return int(value)
    if float in options and int not in options and is_int(value):
        return float(value)
    return value


def positive_int(text: str) -> int:
    """An ``argparse`` type: the integer ``text``, refused (one usage line) unless it is >= 1."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """An ``argparse`` type: the integer ``text``, refused (one usage line) unless it is >= 0."""
    return _int_at_least(text, 0)


def positive_ints(text: str) -> list[int]:
    """An ``argparse`` type: ``"10,100"`` -> ``[10, 100]``, ``""`` -> ``[]``; every item >= 1."""
    return _int_list(text, positive_int)


def int_between(minimum: int, maximum: int) -> Callable[[str], int]:
    """An ``argparse`` type: the integer ``text``, refused (one usage line) outside ``[minimum, maximum]``."""
    return lambda text: _int_at_least(text, minimum, maximum)


#: how ``path_option`` and ``path_argument`` refuse an empty path
_EMPTY_PATH = "must be a path, got an empty string (which would mean the current folder)"


def path_option(text: str) -> Path:
    """An ``argparse`` type: the path ``text``, refused (one usage line) when empty, as ``path_argument`` refuses
    it (an empty shell variable would otherwise write into the current folder)."""
    if not text:
        raise argparse.ArgumentTypeError(_EMPTY_PATH)
    return Path(text)


def ints_between(minimum: int, maximum: int) -> Callable[[str], list[int]]:
    """An ``argparse`` type: ``positive_ints`` with every item in ``[minimum, maximum]``."""
    return lambda text: _int_list(text, int_between(minimum, maximum))


def _int_list(text: str, item: Callable[[str], int]) -> list[int]:
    return [item(part) for part in text.split(",")] if text.strip() else []


#: The most torch CPU threads a command takes: far beyond it torch's thread pool fails to start its threads
#: or crashes the process (100000: a segmentation fault; 10**20: an overflow traceback).
MAX_THREADS = 1024
#: An ``argparse`` type: a torch thread count, refused (one usage line) outside ``[1, MAX_THREADS]``.
thread_count = int_between(1, MAX_THREADS)


def _int_at_least(text: str, minimum: int, maximum: int | None = None) -> int:
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < minimum or (maximum is not None and value > maximum):
        wanted = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise argparse.ArgumentTypeError(f"must be an integer {wanted}, got {text!r}")
    return value


@contextlib.contextmanager
def reader_may_stop() -> Iterator[None]:
    """Around a command's printing (or, as a decorator, its whole ``main``): a reader that stops reading
    stdout (``cmd | head``) ends the command quietly.

    Python's ``BrokenPipeError`` would be a traceback, and its flush at exit a second one; stdout is
    pointed at ``os.devnull`` instead. A broken pipe that is not stdout's (a worker's) is raised as ever.
    """
    try:
        yield
        sys.stdout.flush()
    except BrokenPipeError:
        if not _stdout_reader_gone():
            raise
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _stdout_reader_gone() -> bool:
    """Whether stdout is a pipe or socket whose reader has closed it: poll reports an error (a Linux pipe)
    or a hang-up (a socket; a pipe on macOS and the BSDs) on its write end."""
    if not hasattr(select, "poll"):  # Windows: no poll on pipes; a broken pipe there is taken to be stdout's
        return True
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a stream in memory (a test's captured stdout): no pipe
        return False
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))


def print_lines(lines: Iterable[str]) -> None:
    """Print a command's output ``lines``; a reader that stops reading ends it quietly (``reader_may_stop``)."""
    with reader_may_stop():
        for line in lines:
            print(line)


# --- arguments -----------------------------------------------------------------------------------


class WrongTypeError(TypeError, ValueError):
    """An argument that is not of the type it must be: a ``TypeError``, and a ``ValueError`` as well, so that
    the commands and callers that turn a bad setting (a ``ValueError``) into one line keep doing so."""


def check_instance(name: str, value: object, expected: type) -> None:
    """Raise ``WrongTypeError`` naming ``name`` unless ``value`` is an ``expected`` (a dict of a config's
    fields, a number or an array in its place fails later with an ``AttributeError`` that names neither)."""
    if not isinstance(value, expected):
        hint = f" (build one with {expected.__name__}(**settings))" if isinstance(value, dict) else ""
        raise WrongTypeError(f"{name} must be a {expected.__module__}.{expected.__name__}, "
                             f"got a {type(value).__name__}{hint}")


def check_widths(name: str, widths: tuple[int, ...]) -> None:
    """Raise ``ValueError`` unless ``widths`` (a network's hidden layer sizes) is non-empty and all >= 1."""
    if not widths or min(widths) < 1:
        raise ValueError(f"{name} must be a non-empty tuple of positive widths, got {widths}")


def random_generator(rng: object, what: str = "rng") -> np.random.Generator | np.random.RandomState:
    """``rng`` ready to draw from: a Generator or legacy RandomState as it is, an integer seed >= 0 or
    None (fresh entropy) as a new Generator. Anything else raises ``TypeError`` naming ``what``, rather
    than an AttributeError from deep inside the first draw."""
    if isinstance(rng, (np.random.Generator, np.random.RandomState)):
        return rng
    if is_int(rng) and rng < 0:
        raise ValueError(f"{what} seed must be >= 0, got {rng}")
    if rng is None or is_int(rng):
        return np.random.default_rng(rng)
    raise TypeError(f"{what} must be a numpy Generator or RandomState, an integer seed or None, got {rng!r}")


def seeded_generator(seed: Any, what: str) -> np.random.Generator:
    """``np.random.default_rng(seed)``: a Generator as it is, a new one from integer seeds >= 0, a
    ``SeedSequence`` or None; anything else a ``ValueError`` that names ``what`` (numpy's does not)."""
    try:
        return np.random.default_rng(seed)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be a numpy Generator, integer seeds >= 0 or a SeedSequence, got {seed!r} "
                         f"({exc})") from None


def path_argument(name: str, value: object) -> Path:
    """``value`` as a ``Path``, refused (naming ``name``) unless a non-empty ``str`` or ``os.PathLike``: ``None``
    would end in pathlib's "expected str, bytes or os.PathLike object", and ``""`` is ``Path(".")``, the current
    folder, which a writer would fill and a reader would call a folder."""
    if not isinstance(value, (str, os.PathLike)):
        raise WrongTypeError(f"{name} must be a path, a str or os.PathLike, got a {type(value).__name__}")
    try:
        text = os.fspath(value)
        path = Path(text)
    except TypeError as exc:  # an os.PathLike whose path is bytes
        raise WrongTypeError(f"{name} must be a path, a str or os.PathLike, got {value!r} ({exc})") from None
    if not text:
        raise ValueError(f"{name} {_EMPTY_PATH}")
    return path



def file_in_the_way(folder: Path) -> Path | None:
    """The first of ``folder`` and the folders above it that exists as a file, else None: creating
    ``folder`` would fail there with a bare "[Errno 17] File exists" that does not say which."""
    return next((p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()), None)


# --- arrays --------------------------------------------------------------------------------------


def float_array(name: str, value: object) -> np.ndarray:
    """``value`` as a new float64 array, or a ``ValueError`` naming ``name`` unless it holds real numbers
    (numbers as text, as a CSV file gives them, included): not words, complex numbers (numpy drops their
    imaginary part with only a warning) or a ragged list. For arrays a caller builds once (traffic, a start
    state, controls), not per step."""
    try:
        array = np.asarray(value)
        if array.dtype.kind in "OUS":  # numbers of mixed Python / numpy types, text, or something else
            array = array.astype(float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of real numbers ({exc})") from None
    if array.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be an array of real numbers, got dtype {array.dtype}")
    return np.array(array, dtype=float)


def real_array(name: str, value: object, dtype: type = np.float64) -> np.ndarray:
    """``value`` as an array of ``dtype``, refused as ``float_array`` refuses it (text that is not numbers,
    complex numbers, objects) rather than with numpy's message or a dropped imaginary part. An array of
    real numbers is not copied when it already has ``dtype``: for inputs of every step (observations, actions)."""
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        array = float_array(name, array)
    return array.astype(dtype, copy=False)


def checked_real_array(name: str, value: object, shape: tuple[int | str | None, ...]) -> np.ndarray:
    """``real_array(name, value)``, refused unless it has ``shape`` (``check_shape``) and is finite
    (``check_finite``): the one check of a step's input (observations, actions)."""
    array = real_array(name, value)
    check_shape(name, array, shape)
    check_finite(name, array)
    return array


def check_finite(name: str, array: np.ndarray) -> None:
    """Raise ``ValueError`` naming ``name`` if ``array`` holds NaN or infinite values, or is not numbers."""
    try:
        finite = np.isfinite(array)
    except TypeError:  # numpy's message ("ufunc 'isfinite' not supported for the input types") names nothing
        raise ValueError(f"{name} must be numbers, got dtype {np.asarray(array).dtype}") from None
    if not finite.all():
        bad = np.argwhere(~finite)[0].tolist()
        raise ValueError(f"{name} contains NaN or infinite values (first at index {bad})")


def check_shape(name: str, array: np.ndarray, shape: tuple[int | str | None, ...]) -> None:
    """Raise ``ValueError`` unless ``array`` has ``shape``.

    A name (``"T"``) or ``None`` (shown as ``N``) matches any size.
    """
    ok = array.ndim == len(shape) and all(
        not isinstance(want, (int, np.integer)) or got == want for got, want in zip(array.shape, shape)
    )
    if not ok:
        expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {expected}, got {tuple(array.shape)}")
