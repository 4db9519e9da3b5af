"""Which reported value is compared with which truth: a table, not code per program.

A target names a truth of the drawn scene, in mm:

- `axis.origin.x` (`.y`, `.z`): the true axis origin O_R as the CMM's scales read it (each
  scale's error added: the frame every calibration is made in);
- `objects.NAME.size.I`: dimension I of an artifact, as drawn (the size its `size` key
  gives, plus the drawn departure from it when `size_u_mm` is set);
- `holes.NAME.entry.x` (`.y`, `.z`): a hole's true entry, in the true table frame;
- `holes.NAME.diameter`: a hole's true diameter.

A value's name is matched as written (`X0`, `lengths[2]`, `hole.position[0]`), else by a
pattern whose `[*]` stands for any index (`lengths[*]`, `holes[*].position[0]`; the one with
the fewest `[*]` where several match). A hole's name may be `{FIELD}`, the text field FIELD
of the record the value lies in: `holes.{name}.entry.x` for a list of hole records reported
by index, each matched to the scene's hole by its `name`. `DEFAULT_TRUTHS` holds the shipped
programs' mappings by program name; a scene's `[simulate] truth` table adds to them and
overrides them.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from rotcal.drivers.virtual.machine import Truth
from rotcal.drivers.virtual.scene import Scene

DEFAULT_TRUTHS: Mapping[str, Mapping[str, str]] = {
    "calibrate_axis": {"X0": "axis.origin.x", "Y0": "axis.origin.y", "Z0": "axis.origin.z",
                       "X0_paper": "axis.origin.x", "Y0_paper": "axis.origin.y"},
    "calibrate_axis_paper": {"X0": "axis.origin.x", "Y0": "axis.origin.y",
                             "Z0": "axis.origin.z"},
    "verify_gauge_block": {"lengths[*]": "objects.gauge.size.0",
                           "mean_mm": "objects.gauge.size.0"},
    "measure_holes": {"holes[*].position[0]": "holes.{name}.entry.x",
                      "holes[*].position[1]": "holes.{name}.entry.y",
                      "holes[*].position[2]": "holes.{name}.entry.z",
                      "holes[*].diameter": "holes.{name}.diameter"},
}

_XYZ = {"x": 0, "y": 1, "z": 2}
_TARGET = re.compile(r"^(?:axis\.origin\.(?P<axis>[xyz])"
                     r"|objects\.(?P<object>[^.]+)\.size\.(?P<index>\d+)"
                     r"|holes\.(?P<hole>[^.]+)\.(?:entry\.(?P<coord>[xyz])|(?P<diameter>diameter)))$")
_FIELD = re.compile(r"\{(?P<field>[A-Za-z_][A-Za-z0-9_]*)\}")


class TruthError(Exception):
    """A truth target the scene cannot give; the message names the file and the key."""


def truth_map(program: str, scene: Scene) -> dict[str, str]:
    """The program's default mapping with the scene's own on top, each target checked
    against the scene: a target it cannot give is an error naming its key."""
    mapping = {**DEFAULT_TRUTHS.get(program, {}), **scene.spec.simulate.truth}
    for name, target in mapping.items():
        problem = target_problem(target, scene)
        if problem is not None:
            key = f"simulate.truth.{name}" if name in scene.spec.simulate.truth else name
            where = scene.source if name in scene.spec.simulate.truth else \
                f"the default truths of {program!r}"
            raise TruthError(f"{where}: key '{key}': {problem}")
    return mapping


def target_problem(target: str, scene: Scene) -> str | None:
    """Why `target` names no truth of `scene`; None when it does."""
    match = _TARGET.match(target)
    if match is None:
        return (f"unknown truth {target!r}; known: axis.origin.x|y|z, objects.NAME.size.I, "
                "holes.NAME.entry.x|y|z, holes.NAME.diameter")
    objects = {o.name: o for o in scene.objects}
    if match["object"] is not None:
        artifact = objects.get(match["object"])
        if artifact is None:
            return f"no object {match['object']!r} in the scene"
        size = getattr(artifact, "size", ())
        if int(match["index"]) >= len(size):
            return f"{match['object']!r} has {len(size)} dimensions (0 to {len(size) - 1})"
    if match["hole"] is not None:
        holes = {h.name for o in scene.objects for h in o.holes}
        if _FIELD.fullmatch(match["hole"]) is not None:
            return None if holes else "no holes in the scene"
        if match["hole"] not in holes:
            return f"no hole {match['hole']!r} in the scene"
    return None


def target_for(name: str, mapping: Mapping[str, str]) -> str | None:
    """The truth a value `name` is compared with: its own entry, else the pattern's (`[*]`
    any index) with the fewest `[*]` that matches it."""
    if name in mapping:
        return mapping[name]
    matching = [key for key in mapping if "[*]" in key and re.fullmatch(
        re.escape(key).replace(re.escape("[*]"), r"\[\d+\]"), name)]
    return mapping[min(matching, key=lambda k: k.count("[*]"))] if matching else None


def resolved(target: str, fields: Mapping[str, str]) -> str | None:
    """`target` with each `{FIELD}` replaced by the record's text field; None where the
    record has no such field."""
    missing = [m["field"] for m in _FIELD.finditer(target) if m["field"] not in fields]
    return None if missing else _FIELD.sub(lambda m: fields[m["field"]], target)


def truth_mm(target: str, scene: Scene, truth: Truth) -> float:
    """The truth `target` names, in mm, for the drawn `scene` and its machine's `truth`."""
    match = _TARGET.match(target)
    if match is None:
        raise TruthError(f"unknown truth {target!r}")
    if match["axis"] is not None:
        return truth.scale_reading_mm(scene.spec.axis.origin)[_XYZ[match["axis"]]]
    if match["object"] is not None:
        artifact = next(o for o in scene.objects if o.name == match["object"])
        return float(getattr(artifact, "size", ())[int(match["index"])])
    bore = next((b for b in truth.holes_in_table_frame() if b.name == match["hole"]), None)
    if bore is None:
        raise TruthError(f"no hole {match['hole']!r} in the scene")
    if match["diameter"] is not None:
        return 2.0 * bore.radius_mm
    return float(bore.entry_mm[_XYZ[match["coord"]]])
