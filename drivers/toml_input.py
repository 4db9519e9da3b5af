"""Reading TOML input files (scenes, machine configurations) into strict pydantic models,
with errors that name the file and the key.

Input is bounded before it is built: a file larger than its limit is refused after reading
only that much, and the parsed document is walked (without recursion) for its nesting depth
and its number of values before any model sees it, so a hostile or mistaken file costs
milliseconds, not minutes, and never a RecursionError.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import ValidationError


@dataclass(frozen=True)
class InputLimits:
    """How large one kind of input file may be (docs/virtual-machine.md, docs/drivers.md).

    `max_depth` counts levels of tables and arrays, the document itself the first:
    `objects[0].size` of a scene is 4 levels deep. `max_values` counts every key's value
    and every array item, tables and arrays included.
    """

    kind: str  # "scene", "machine configuration": how messages name the file
    max_bytes: int = 64 * 1024
    max_depth: int = 8
    max_values: int = 4096


def read_input(path: Path, limits: InputLimits, error: type[Exception]) -> str:
    """The file's text, reading at most one character past the limit (a 50 MB file is
    refused after 64 KiB, not read whole)."""
    try:
        with path.open(encoding="utf-8") as stream:
            text = stream.read(limits.max_bytes + 1)
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot read: {exc}") from None
    if len(text) > limits.max_bytes:
        raise error(_too_large(path, limits))
    return text


def load_toml(text: str, source: object, error: type[Exception], limits: InputLimits) -> Any:
    """The TOML document with arrays as tuples (the strict models take fixed-length tuples),
    once it is known to be within `limits`."""
    if len(text.encode("utf-8")) > limits.max_bytes:
        raise error(_too_large(source, limits))
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses into inline tables and arrays
        raise error(f"{source}: tables and arrays nest too deeply to read; a "
                    f"{limits.kind} may nest at most {limits.max_depth} levels") from None
    problem = _shape_problem(document, limits)
    if problem is not None:
        raise error(f"{source}: {problem}")
    return _tuples(document)


def _too_large(source: object, limits: InputLimits) -> str:
    size = ""
    if isinstance(source, Path) and source.is_file():
        size = f" ({source.stat().st_size / 1e6:.3g} MB)"
    return (f"{source}: larger than the {limits.max_bytes // 1024} KiB a {limits.kind} may "
            f"be{size}; is it the right file?")


def _shape_problem(document: dict[str, Any], limits: InputLimits) -> str | None:
    """The first place the document nests deeper or holds more values than `limits`
    allow, in a user's words; None if it is within them. Iterative: depth costs no stack."""
    stack: list[tuple[Any, tuple[int | str, ...], int]] = [(document, (), 1)]
    values = 0
    while stack:
        value, loc, depth = stack.pop()
        if isinstance(value, dict):
            children: list[tuple[int | str, Any]] = list(value.items())
        elif isinstance(value, list):
            children = list(enumerate(value))
        else:
            continue
        if depth > limits.max_depth:
            return (f"key '{key_path(loc)}': tables and arrays nest deeper here than the "
                    f"{limits.max_depth} levels a {limits.kind} may have")
        values += len(children)
        if values > limits.max_values:
            return (f"more values (keys and array items) than the {limits.max_values} a "
                    f"{limits.kind} may hold")
        stack.extend((child, (*loc, key), depth + 1) for key, child in reversed(children))
    return None


def _tuples(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def key_path(loc: tuple[int | str, ...]) -> str:
    """`("objects", 0, "size")` → `objects[0].size`."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def first_error(exc: ValidationError, prefix: tuple[int | str, ...] = ()) -> tuple[str, str]:
    """The first validation error as (key, message) in a user's words."""
    err = exc.errors()[0]
    loc = prefix + tuple(p for p in err["loc"] if p != "[key]")
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["type"] == "missing" and loc and isinstance(loc[-1], int):
        loc, msg = loc[:-1], "has the wrong number of values (too few)"
    elif err["type"] in ("too_long", "too_short"):
        msg = f"has the wrong number of values (got {err['input']!r})"
    elif ("input" in err and err["type"] != "missing" and "got" not in msg
          and not isinstance(err["input"], dict)):
        msg += f" (got {err['input']!r})"
    return key_path(loc), msg
