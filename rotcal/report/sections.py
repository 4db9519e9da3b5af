"""The report's sections as HTML: header, values, checks, calibration, budgets, program."""

from __future__ import annotations

from typing import Any

from rotcal.report.markup import (
    as_float,
    definition_list,
    entry_html,
    esc,
    is_number,
    num,
    section,
    table,
    unit_text,
    value_html,
)
from rotcal.report.run_data import RunData, as_dict, as_list


# ------------------------------------------------------------------ header
def status_of(run: RunData) -> tuple[str, str, str]:
    """(css class, headline, one-line explanation) of the run's outcome."""
    checks = run.checks
    failed = [c for c in checks if not c.get("passed")]
    if run.status == "aborted":
        return "aborted", "ABORTED", "the run stopped before its end; what it measured is kept"
    if run.status != "completed":
        return "unknown", run.status.upper(), "the record does not say how the run ended"
    if failed:
        return "failed", "CHECK FAILED", f"{len(failed)} of {len(checks)} checks out of tolerance"
    if len(checks) == 1:
        return "passed", "COMPLETED", "its one check within tolerance"
    if checks:
        return "passed", "COMPLETED", f"all {len(checks)} checks within tolerance"
    return "passed", "COMPLETED", "no checks in this program"


def _utc(stamp: object) -> str:
    """An ISO time as the record writes it (2026-12-13T02:29:22Z), shown as 02:29:22 UTC."""
    if not isinstance(stamp, str):
        return "<span class=\"muted\">not recorded</span>"
    return esc(stamp.replace("T", " ").removesuffix("Z") + " UTC")


def _seconds(value: object) -> str:
    return num(value, "s") if is_number(value) else "<span class=\"muted\">not recorded</span>"


def header(run: RunData) -> str:
    p = run.provenance
    css, headline, explanation = status_of(run)
    name = p.get("program") or run.run_dir.name
    machine = as_dict(p.get("machine"))
    camera = as_dict(machine.get("camera"))
    scene = as_dict(p.get("scene"))
    kind = machine.get("kind", "unknown")
    machine_text = esc(kind)
    if machine.get("decimation") not in (None, 1):
        machine_text += f", sensor decimated ×{esc(machine['decimation'])}"
    shape = as_list(camera.get("shape_px"))
    if len(shape) == 2:
        machine_text += (f"; camera {esc(shape[1])} × {esc(shape[0])} px, "
                         f"{num(camera.get('pixel_size_mm'), 'mm')}/px, "
                         f"{esc(camera.get('bit_depth', '?'))}-bit")
    scene_text = "<span class=\"muted\">none (a real machine)</span>"
    if kind == "none":
        machine_text = "none: the program never uses the machine"
        scene_text = "<span class=\"muted\">none needed</span>"
    elif scene:
        scene_text = f"<code>{esc(scene.get('source', '?'))}</code>"
        if p.get("seed") is not None:
            scene_text += f", seed {esc(p['seed'])}"
        if p.get("machine_seed") not in (None, p.get("seed")):
            scene_text += f", machine seed {esc(p['machine_seed'])}"
    sha = str(p.get("program_sha256", ""))
    facts = [
        ("program file", f"<code>{esc(p.get('program_file', '?'))}</code>"
                         + (f" <span class=\"muted\" title=\"{esc(sha)}\">SHA-256 "
                            f"{esc(sha[:12])}…</span>" if sha else "")),
        ("machine", machine_text),
        ("scene", scene_text),
        ("started", _utc(p.get("start_time"))),
        ("ended", _utc(p.get("end_time"))),
        ("wall time", _seconds(p.get("wall_time_s"))),
        ("machine time", _seconds(p.get("machine_time_s"))
         + " <span class=\"muted\">(simulated on a virtual machine)</span>"
         if kind == "virtual" else _seconds(p.get("machine_time_s"))),
        ("rotcal", esc(p.get("rotcal_version", "?"))),
        ("run record", f"<code>{esc(run.run_dir)}</code>"),
    ]
    used = [u for u in as_list(p.get("calibrations_used")) if isinstance(u, dict)]
    if used:
        facts.append(("calibrations used", ", ".join(
            f"#{esc(u.get('id'))} from {esc(u.get('program'))} ({esc(u.get('saved_at'))})"
            for u in used)))
    error_box = _error_box(run) if run.status == "aborted" or run.error else ""
    notes = "".join(f"<p class=\"note\">{esc(n)}</p>" for n in run.notes)
    return (f"<header class=\"{css}\"><div class=\"status\">{esc(headline)}</div>"
            f"<h1>{esc(name)}</h1><p class=\"explain\">{esc(explanation)}</p></header>"
            f"{error_box}{notes}<section id=\"run\">{definition_list(facts)}</section>")


def _source_text(run: RunData, file: object) -> str | None:
    p = run.provenance
    if file == p.get("program_file") and isinstance(p.get("program_text"), str):
        return str(p["program_text"])
    included = as_dict(as_dict(p.get("included_files")).get(str(file)))
    text = included.get("text")
    return text if isinstance(text, str) else None


def _error_box(run: RunData) -> str:
    error = run.error or {}
    line, column, file = error.get("line"), error.get("column"), error.get("file", "?")
    message = error.get("message", "the record does not say why")
    where = f"{esc(file)}:{esc(line)}:{esc(column)}"
    quoted = ""
    source = _source_text(run, file)
    lines = source.splitlines() if source is not None else []
    if isinstance(line, int) and 1 <= line <= len(lines):
        width = len(str(min(line + 2, len(lines))))
        shown = []
        for number in range(max(1, line - 3), min(line + 2, len(lines)) + 1):
            code = esc(lines[number - 1])
            if number == line:
                shown.append(f"<span class=\"err\">▶ {number:>{width}} | {code}</span>")
                if isinstance(column, int) and column >= 1:
                    shown.append(" " * (width + 5 + column - 1) + "^")
            else:
                shown.append(f"<span class=\"ctx\">  {number:>{width}} | {code}</span>")
        quoted = "<pre class=\"quote\">" + "\n".join(shown) + "</pre>"
        where = f"<a href=\"#{_anchor(run, file, line)}\">{where}</a>"
    return (f"<section id=\"error\" class=\"error\"><h2>Where it stopped</h2>"
            f"<p class=\"message\">{esc(message)}</p><p>at {where}{_calls(run, error)}</p>"
            f"{quoted}{_last_position(run)}</section>")


def _calls(run: RunData, error: dict[str, Any]) -> str:
    """`in P, called from FILE:LINE:COL …` (each calling line linked to the listing) for an
    error inside a procedure; "" in the main program."""
    text = ""
    for call in as_list(error.get("called_from")):
        call = as_dict(call)
        file, line = call.get("file", "?"), call.get("line")
        place = f"{esc(file)}:{esc(line)}:{esc(call.get('column'))}"
        if isinstance(line, int):
            place = f"<a href=\"#{_anchor(run, file, line)}\">{place}</a>"
        text += f" in <code>{esc(call.get('procedure', '?'))}</code>, called from {place}"
    return text


def _last_position(run: RunData) -> str:
    """Where the machine was last seen: the readings of the last frame taken, and any move
    asked for after it."""
    captures = run.events("capture")
    if not captures:
        return ""
    last = captures[-1]
    readings = ", ".join(f"{esc(k)} {num(v, 'mm')}"
                         for k, v in as_dict(last.get("readings_mm")).items())
    if is_number(last.get("table_deg")):
        readings += f", table {num(last['table_deg'], 'deg')}"
    later = run.journal[run.journal.index(last) + 1:]
    moves = [e for e in later if e.get("event") in ("move", "rotate", "home")]
    tail = (f"; then {len(moves)} more motion command(s), the last at line "
            f"{esc(moves[-1].get('line', '?'))}" if moves else "")
    return (f"<p class=\"muted\">Last frame taken at {readings} (line "
            f"{esc(last.get('line', '?'))}){tail}.</p>")


def _anchor(run: RunData, file: object, line: int) -> str:
    files = [run.provenance.get("program_file"),
             *as_dict(run.provenance.get("included_files")).keys()]
    index = files.index(file) if file in files else 0
    return f"src{index}-L{line}"


# ------------------------------------------------------------------ values and checks
def values_section(run: RunData) -> str:
    values = as_dict(run.result.get("values"))
    if not values:
        return section("values", "Values", "<p class=\"muted\">No value was reported.</p>")
    cells = "".join(f"<div class=\"value\"><code>{esc(k)}</code><span>{entry_html(v)}</span></div>"
                    for k, v in values.items())
    return section("values", "Values", f"<div class=\"values\">{cells}</div>")


def unreported_section(run: RunData) -> str:
    """An aborted run's variables as they stood, never reported: kept as evidence."""
    entries = [e for e in as_list(run.result.get("unreported_values")) if isinstance(e, dict)]
    if not entries:
        return ""
    rows = [[f"<code>{esc(e.get('name', '?'))}</code>",
             "main program" if e.get("procedure") is None
             else f"in <code>{esc(e['procedure'])}</code>",
             entry_html(e)] for e in entries]
    note = ("<p class=\"muted\">The run stopped before reporting these: each variable as it "
            "stood at the error, in the main program and in the procedures under way. They are "
            "not results of the program: nothing checked or reported them.</p>")
    return section("unreported", "Values not reported",
                   note + table(["name", "where", "value (not reported)"], rows,
                                css="unreported"))


def checks_table(run: RunData) -> str:
    rows, classes = [], []
    for c in run.checks:
        unit = c.get("unit")
        value, nominal = as_float(c.get("value")), as_float(c.get("nominal"))
        deviation = "" if value is None or nominal is None else num(value - nominal, unit)
        passed = bool(c.get("passed"))
        verdict = "<span class=\"badge pass\">pass</span>" if passed else \
            "<span class=\"badge fail\">FAIL</span>"
        line = c.get("line")
        where = (f"<a href=\"#{_anchor(run, run.provenance.get('program_file'), line)}\">"
                 f"{line}</a>" if isinstance(line, int) else "")
        rows.append([f"<code>{esc(c.get('name', '?'))}</code>", num(c.get("value"), unit),
                     num(nominal, unit) if nominal is not None else "—",
                     num(c.get("lower"), unit), num(c.get("upper"), unit), deviation, verdict,
                     where])
        classes.append("pass" if passed else "fail")
    return table(["check", "measured", "nominal", "lower limit", "upper limit",
                  "measured − nominal", "verdict", "line"], rows, css="checks",
                 row_classes=classes)


# ------------------------------------------------------------------ calibration
def calibration_section(run: RunData) -> str:
    cal = run.result.get("calibration")
    if not isinstance(cal, dict):
        return ""
    items: list[tuple[str, str]] = []
    origin = as_list(cal.get("origin_mm"))
    if len(origin) == 3:
        items.append(("axis origin O_R (X, Y, Z)", value_html(origin, "mm")))
    direction = as_list(cal.get("direction"))
    if len(direction) == 3:
        items.append(("axis direction (unit vector)", value_html(direction)))
    for key, entry in cal.items():
        if key in ("origin_mm", "direction", "store"):
            continue
        items.append((key, entry_html(entry)))
    camera = as_dict(as_dict(run.provenance.get("machine")).get("camera"))
    if is_number(camera.get("pixel_size_mm")):
        items.append(("pixel size (machine configuration)",
                      num(camera["pixel_size_mm"], "mm/px")))
    k = as_dict(as_dict(run.provenance.get("parameters")).get("k"))
    if is_number(k.get("value")):
        items.append(("pixel size the program used (k)", num(k["value"], unit_text(k.get("unit")))))
    store = as_dict(cal.get("store"))
    if store:
        items.append(("saved", f"calibration #{esc(store.get('id'))} in "
                               f"<code>{esc(store.get('path'))}</code> at "
                               f"{esc(store.get('saved_at'))} UTC"))
    if not any("uncert" in key or key.startswith("u_") for key in cal):
        items.append(("uncertainty", "<span class=\"muted\">not saved with this calibration; "
                                     "see the budgets, if any</span>"))
    return section("calibration", "Calibration", definition_list(items))


# ------------------------------------------------------------------ budgets
def budget_table(budget: dict[str, Any]) -> str:
    unit = budget.get("unit")
    uc = as_float(budget.get("uc"))
    rows = []
    for comp in as_list(budget.get("components")):
        if not isinstance(comp, dict):
            continue
        in_unit = comp.get("input_unit")
        contribution = as_float(comp.get("contribution"))
        share = (contribution / uc) ** 2 if contribution is not None and uc else None
        bar = "" if share is None else (
            f"<span class=\"bar\"><span style=\"width:{min(share, 1.0) * 100:.1f}%\"></span>"
            f"</span> {num(100 * share, '%')}")
        n = comp.get("n")
        rows.append([f"<code>{esc(comp.get('component', '?'))}</code>",
                     esc(comp.get("type", "?")), esc(comp.get("distribution", "?")),
                     num(comp.get("value"), in_unit), esc(n) if n is not None else "—",
                     num(comp.get("u"), in_unit),
                     num(comp.get("sensitivity"), comp.get("sensitivity_unit")),
                     num(contribution if contribution is not None else comp.get("contribution"),
                         unit), bar])
    headers = ["component", "type", "distribution", "value (s or half-width)", "n",
               "standard uncertainty u", "sensitivity c", "contribution |c|·u",
               "share of u_c²"]
    body = table(headers, rows, css="budget")
    totals = [("combined standard uncertainty u_c", num(budget.get("uc"), unit)),
              ("coverage factor k", num(budget.get("k"))),
              ("expanded uncertainty U = k·u_c", f"<b>{num(budget.get('U'), unit)}</b>")]
    mc = as_dict(budget.get("monte_carlo"))
    if mc:
        coverage = as_float(mc.get("coverage"))
        totals.append((f"Monte Carlo ({esc(mc.get('trials'))} trials, seed {esc(mc.get('seed'))})",
                       f"u = {num(mc.get('u'), unit)}; "
                       f"{num(100 * coverage if coverage else None, '%')} interval "
                       f"[{num(mc.get('low'), unit)}, {num(mc.get('high'), unit)}]"))
    description = budget.get("description")
    title = f"<h3><code>{esc(budget.get('name', '?'))}</code>" + (
        f" — {esc(description)}" if description else "") + "</h3>"
    return f"<div class=\"budget\">{title}{body}{definition_list(totals)}</div>"


def budgets_section(run: RunData) -> str:
    budgets = [b for b in as_list(run.result.get("budgets")) if isinstance(b, dict)]
    if not budgets:
        return ""
    note = ("<p class=\"muted\">GUM: u_c² = Σ (c·u)² over uncorrelated components; "
            "type B uniform u = a/√3.</p>")
    return section("budgets", "Uncertainty budgets",
                   note + "".join(budget_table(b) for b in budgets))


# ------------------------------------------------------------------ program text
def program_section(run: RunData) -> str:
    p = run.provenance
    error = run.error or {}
    check_lines = {c["line"]: bool(c.get("passed")) for c in run.checks
                   if isinstance(c.get("line"), int)}
    files = [(p.get("program_file"), p.get("program_text"))]
    files += [(name, as_dict(f).get("text"))
              for name, f in as_dict(p.get("included_files")).items()]
    blocks = []
    for index, (name, text) in enumerate(files):
        if not isinstance(text, str):
            continue
        lines = []
        for number, code in enumerate(text.splitlines(), start=1):
            css = []
            mark = " "
            if name == error.get("file") and number == error.get("line"):
                css.append("err")
                mark = "▶"
            if index == 0 and number in check_lines:
                css.append("chk-pass" if check_lines[number] else "chk-fail")
                mark = "✓" if check_lines[number] else "✗"
            cls = f" class=\"{' '.join(css)}\"" if css else ""
            lines.append(f"<span id=\"src{index}-L{number}\"{cls}><span class=\"ln\">"
                         f"{number}</span><span class=\"mk\">{mark}</span>{esc(code)}</span>")
        is_error_file = name == error.get("file")
        opened = " open" if is_error_file else ""
        blocks.append(f"<details{opened}><summary><code>{esc(name)}</code> "
                      f"({len(lines)} lines)</summary><pre class=\"listing\">"
                      + "".join(lines) + "</pre></details>")
    parameters = as_dict(p.get("parameters"))
    params = ""
    if parameters:
        overrides = as_dict(p.get("overrides"))
        rows = [[f"<code>{esc(k)}</code>", entry_html(v),
                 f"<code>{esc(overrides[k])}</code> (--set)" if k in overrides else "default"]
                for k, v in parameters.items()]
        params = "<h3>Parameters as used</h3>" + table(["name", "value", "from"], rows)
    if not blocks and not params:
        return ""
    return section("program", "Program", params + "".join(blocks))
