"""Short docs for hover and completion: each statement (docs/language.md has each at
length, under a heading of the same word: tests/lsp/test_words.py holds them in step) and
each unit's name."""

from __future__ import annotations

STATEMENTS: dict[str, tuple[str, str]] = {
    # word: (form, what it does)
    "program": ('program "NAME"', "names the program; its record and calibrations carry it"),
    "param": ('param NAME = VALUE ["DESCRIPTION"] [within (LOW, HIGH)]',
              "a parameter: a default with its unit, set from the command line with --set"),
    "include": ('include "FILE.mprog"',
                "reads another file's procedures and parameters (rotcal:lib/… for the "
                "standard library)"),
    "procedure": ("procedure NAME(ARGS) … end", "a procedure; `return VALUE` gives its result"),
    "return": ("return [VALUE]", "ends a procedure, giving its result"),
    "append": ("append NAME VALUE", "adds a value to the end of a list"),
    "move": ("move AXIS to VALUE|by VALUE, …", "moves X, Y, Z to a place, or by a distance"),
    "rotate": ("rotate table to ANGLE | rotate table by ANGLE", "turns the rotary table"),
    "home": ("home", "homes every axis"),
    "lock": ("lock AXIS, …", "holds axes still: a move of a locked axis is an error"),
    "unlock": ("unlock AXIS, …", "releases locked axes"),
    "capture": ("capture [in REGION]", "takes an image (of a window of the sensor only)"),
    "focus": ("focus along AXIS within ± RANGE [in REGION] [captures N]",
              "autofocus along an axis; the value is the reading at best focus"),
    "edge": ("edge vertical|horizontal [polarity rising|falling] [in REGION]",
             "finds a straight edge in the last image: an edge record"),
    "shadow": ("shadow [in REGION]", "measures the dark part of the last image"),
    "seek": ("seek AXIS by STEP until edge ORIENTATION [polarity P] within RANGE",
             "steps an axis until an edge comes into view"),
    "hole": ("hole [dark|bright] [about D] [near U, V] [in REGION]",
             "finds a hole's rim in the last image: a hole record"),
    "repeat": ("repeat N [as I] … end", "runs a block N times"),
    "for": ("for NAME in LIST … end", "runs a block once for each item of a list"),
    "if": ("if CONDITION … elif … else … end", "runs the first block whose condition holds"),
    "report": ('report NAME [± U] ["DESCRIPTION"], …', "puts values in the run's result"),
    "check": ("check NAME within NOMINAL ± TOL [guard G] | check NAME between LOW and HIGH",
              "a tolerance check: its verdict goes into the result (exit 4 if it fails)"),
    "assert": ('assert CONDITION "MESSAGE"', "aborts the run with the message unless it holds"),
    "save": ("save calibration NAME VALUE, …", "stores a calibration when the run completes"),
    "budget": ('budget NAME ["DESCRIPTION"] … end',
               "an uncertainty budget (GUM): type A and B components, coverage, Monte Carlo"),
}

UNITS: dict[str, str] = {
    "nm": "nanometre (length)", "um": "micrometre (length)", "µm": "micrometre (length)",
    "μm": "micrometre (length)", "mm": "millimetre (length)", "m": "metre (length)",
    "rad": "radian (angle)", "deg": "degree (angle)", "arcsec": "second of arc (angle)",
    "px": "pixel (image distance)", "ms": "millisecond (time)", "s": "second (time)",
}

AXES = ("X", "Y", "Z")
