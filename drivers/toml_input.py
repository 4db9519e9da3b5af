"""Reading TOML input files (scenes, machine configurations) into strict pydantic models,
with errors that name the file and the key."""

from __future__ import annotations

import tomllib
from typing import Any

from pydantic import ValidationError


def load_toml(text: str, source: object, error: type[Exception]) -> Any:
    """The TOML document with arrays as tuples (the strict models take fixed-length tuples)."""
    try:
        return _tuples(tomllib.loads(text))
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None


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
