"""The report of real runs: what it shows, and that it references nothing outside itself."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import cv2
import numpy as np

import rotcal.vision
from rotcal.report import build_report, load_run, write_report
from rotcal.report.page import CSP
from rotcal.vision import read_grey
from rotcal.vision.synthetic import edge_image
from tests.fakes import FakeMachine
from tests.helpers import run_text
from tests.report.html_scan import external_references, scan
from tests.report.records import ABORT_LINE, ABORTING_PROGRAM


def _journal(run: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run / "journal.jsonl").read_text().splitlines()]


def test_calibration_report_is_self_contained(calibration_run: Path) -> None:
    path = write_report(calibration_run)
    assert path == calibration_run / "report.html"
    html = path.read_text(encoding="utf-8")
    page = scan(html)
    assert external_references(page) == []
    assert "url(" not in html and "@import" not in html
    assert [s.attrs for s in page.all("script")] == [{}]  # the one inline self-check
    csp = [m.attrs["content"] for m in page.all("meta")
           if m.attrs.get("http-equiv") == "Content-Security-Policy"]
    assert csp == [CSP] and "default-src 'none'" in CSP


def test_calibration_report_shows_every_edge_on_its_image(calibration_run: Path) -> None:
    page = scan(build_report(load_run(calibration_run)))
    edges = [e for e in _journal(calibration_run) if e["event"] == "edge"]
    figures = [f for f in page.all("figure") if "edge" in f.attrs.get("class", "").split()]
    assert edges and len(figures) == len(edges)
    # each edge: a preview of its whole image, and its zoom in exact pixels
    wholes = [i for i in page.all("img") if i.attrs.get("alt", "").endswith(", whole")]
    zooms = [i for i in page.all("img") if "around the edge" in i.attrs.get("alt", "")]
    assert len(wholes) == len(zooms) == len(edges)
    assert all(i.attrs["src"].startswith("data:image/jpeg;base64,") for i in wholes)
    assert all(i.attrs["src"].startswith("data:image/png;base64,") for i in zooms)
    # the re-measured points agree with the record, so they are drawn
    assert len(page.with_class("pt")) > 10 * len(edges)
    assert len(page.with_class("fit")) == 2 * len(edges)


def test_calibration_report_shows_results_focus_and_timeline(calibration_run: Path) -> None:
    result = json.loads((calibration_run / "result.json").read_text())
    page = scan(build_report(load_run(calibration_run)))
    text = page.plain_text
    assert "COMPLETED" in text and f"all {len(result['checks'])} checks" in text
    for name in result["values"]:
        assert name in text
    focus = [e for e in _journal(calibration_run) if e["event"] == "focus"]
    titles = re.findall(r"<title>([^<]*)</title>", build_report(load_run(calibration_run)))
    assert focus and sum(t.startswith("focus curve") for t in titles) == len(focus)
    assert "journal timeline" in titles and "checks against tolerance" in titles
    assert len(page.with_class("sample")) == sum(len(e["samples"]) for e in focus)
    assert len(page.with_class("dot")) == len(result["checks"])
    assert "axis origin O_R (X, Y, Z)" in text
    assert len(page.with_class("badge")) == len(result["checks"])


def test_aborted_report_shows_the_error_and_the_line(aborted_run: Path) -> None:
    result = json.loads((aborted_run / "result.json").read_text())
    page = scan(write_report(aborted_run).read_text(encoding="utf-8"))
    assert "ABORTED" in page.plain_text
    assert result["error"]["message"] in page.plain_text
    failing = [e.attrs.get("id") for e in page.with_class("err")]
    assert failing == [None, f"src0-L{ABORT_LINE}"]  # quoted in the error box, and listed
    assert ABORTING_PROGRAM.splitlines()[ABORT_LINE - 1] in page.plain_text
    links = [a.attrs["href"] for a in page.all("a")]
    assert f"#src0-L{ABORT_LINE}" in links
    assert external_references(page) == []
    # every anchor a link points to is on the page
    ids = {e.attrs["id"] for e in page.elements if "id" in e.attrs}
    assert {h[1:] for h in links} <= ids


def test_budget_report_has_each_component(budget_run: Path) -> None:
    result = json.loads((budget_run / "result.json").read_text())
    page = scan(build_report(load_run(budget_run)))
    text = page.plain_text
    for budget in result["budgets"]:
        assert budget["name"] in text
        for component in budget["components"]:
            assert component["component"] in text
        assert f"{budget['U']:.3f}" in text  # µm to the nanometre
    assert "Monte Carlo (200000 trials, seed 1)" in text
    assert len(page.all("img")) == 0


def test_partial_record_still_reports(aborted_run: Path, tmp_path: Path) -> None:
    """Images gone, the journal cut mid-line, result.json reduced to its status."""
    run = tmp_path / "partial"
    shutil.copytree(aborted_run, run)
    shutil.rmtree(run / "images")
    journal = (run / "journal.jsonl").read_text()
    (run / "journal.jsonl").write_text(journal[: len(journal) // 2] + "{\"t_s\": 1.0, \"ev")
    (run / "result.json").write_text(json.dumps({"status": "aborted"}))
    page = scan(write_report(run).read_text(encoding="utf-8"))
    assert "ABORTED" in page.plain_text
    assert "1 line(s) of journal.jsonl are not JSON objects" in page.plain_text
    assert "the record does not say why" in page.plain_text


def test_a_failed_check_turns_the_header_amber(tmp_path: Path) -> None:
    checks = [{"name": "L_mm", "value": 20.0031, "nominal": 20.0, "lower": 19.998,
               "upper": 20.002, "unit": "mm", "passed": False, "line": 3},
              {"name": "W_mm", "value": 10.0, "nominal": 10.0, "lower": 9.99, "upper": 10.01,
               "unit": "mm", "passed": True, "line": 4}]
    (tmp_path / "result.json").write_text(json.dumps({"status": "completed", "checks": checks}))
    page = scan(build_report(load_run(tmp_path)))
    assert [h.attrs["class"] for h in page.all("header")] == ["failed"]
    assert "CHECK FAILED" in page.plain_text and "1 of 2 checks out of tolerance" in page.plain_text
    assert [d.attrs["class"] for d in page.with_class("dot")] == ["dot fail", "dot pass"]
    assert "+3.100 µm" in page.plain_text  # the deviation, in µm for a ±2 µm zone


def test_a_repeated_check_is_plotted_as_a_series(tmp_path: Path) -> None:
    lengths_mm = [80.0032, 80.0008, 80.0121, 80.0022]  # the third is out of ±10 µm
    checks = [{"name": "length", "value": v, "nominal": 80.0, "lower": 79.99, "upper": 80.01,
               "unit": "mm", "passed": abs(v - 80.0) <= 0.01, "line": 30} for v in lengths_mm]
    checks.append({"name": "psi_deg", "value": 0.05, "nominal": 0.0, "lower": -0.2,
                   "upper": 0.2, "unit": "deg", "passed": True, "line": 31})
    (tmp_path / "result.json").write_text(json.dumps({"status": "completed", "checks": checks}))
    html = build_report(load_run(tmp_path))
    page = scan(html)
    assert "length against tolerance, in run order" in html
    assert "checks against tolerance" in html  # psi_deg, alone, as a row
    assert [d.attrs["class"] for d in page.with_class("dot")] == [
        "dot pass", "dot pass", "dot fail", "dot pass", "dot pass"]
    assert "3 of 4 pass" in page.plain_text
    assert "mean deviation 4.575" in page.plain_text  # (3.2 + 0.8 + 12.1 + 2.2) / 4 µm


def test_the_scene_line_names_a_machine_seed_other_than_the_seed(tmp_path: Path) -> None:
    def scene_line(seeds: dict[str, int]) -> str:
        provenance = {"scene": {"source": "verify.toml"}, **seeds}
        (tmp_path / "result.json").write_text(json.dumps({"status": "completed",
                                                          "provenance": provenance}))
        text = scan(build_report(load_run(tmp_path))).plain_text
        return text[text.index("verify.toml"):].split("\n")[0]

    assert "seed 11, machine seed 7" in scene_line({"seed": 11, "machine_seed": 7})
    assert "machine seed" not in scene_line({"seed": 7, "machine_seed": 7})


def _procedure_record(folder: Path) -> Path:
    """An aborted run whose focus and error were inside a library procedure."""
    chain = [{"file": "lib/focus.mprog", "line": 9, "column": 12, "procedure": "focus_face"},
             {"file": "block.mprog", "line": 20, "column": 8, "procedure": "measure"}]
    focus = {"t_s": 1.0, "event": "focus", "file": "lib/focus.mprog", "line": 4,
             "called_from": chain, "axis": "X", "lower_mm": 1.0, "upper_mm": 2.0,
             "best_mm": 1.5, "samples": [[1.0, 0.2], [1.5, 1.0], [2.0, 0.3]]}
    error = {"message": "focus along X: the focus curve is flat", "file": "lib/focus.mprog",
             "line": 6, "column": 5, "called_from": chain}
    unreported = [{"name": "guess_mm", "procedure": None, "value": 194.5, "unit": "mm"},
                  {"name": "face", "procedure": "focus_face", "value": 1.5, "unit": "mm"}]
    program_text = "\n".join(f"# line {n}" for n in range(1, 25))
    provenance = {"program_file": "block.mprog", "program_text": program_text,
                  "included_files": {"lib/focus.mprog": {"text": program_text}}}
    (folder / "result.json").write_text(json.dumps({
        "status": "aborted", "error": error, "values": {}, "unreported_values": unreported,
        "provenance": provenance}))
    (folder / "journal.jsonl").write_text(json.dumps(focus) + "\n")
    return folder


def test_captions_and_the_error_name_the_calling_lines(tmp_path: Path) -> None:
    page = scan(build_report(load_run(_procedure_record(tmp_path))))
    text = page.plain_text
    assert ("line 4 of lib/focus.mprog in focus_face, called from line 9 of lib/focus.mprog "
            "in measure, called from line 20 of block.mprog") in text  # the focus caption
    assert ("at lib/focus.mprog:6:5 in focus_face, called from lib/focus.mprog:9:12 in "
            "measure, called from block.mprog:20:8") in text
    links = [a.attrs["href"] for a in page.all("a")]
    assert "#src0-L20" in links and "#src1-L9" in links  # each calling line, in its listing


def test_values_not_reported_have_their_own_section(tmp_path: Path) -> None:
    page = scan(build_report(load_run(_procedure_record(tmp_path))))
    sections = {s.attrs.get("id"): s for s in page.all("section")}
    assert "unreported" in sections
    text = page.plain_text
    assert "Values not reported" in text and "not results of the program" in text
    assert "guess_mmmain program194.50000\u2009mm" in text  # name, where, value: one row
    assert "facein focus_face1.50000\u2009mm" in text
    assert len(page.with_class("unreported")) == 1
    assert "No value was reported." in text  # the reported values stay apart


def test_calibration_report_states_uncertainties_descriptions_and_the_nominal_pixel_size(
        calibration_run: Path) -> None:
    result = json.loads((calibration_run / "result.json").read_text())
    page = scan(build_report(load_run(calibration_run)))
    text = page.plain_text
    x0 = result["values"]["X0"]
    assert x0["uncertainty"]["budget"] == "X0_um" and x0["uncertainty"]["k"] == 2.0
    assert "the axis origin O_R, X" in text and "(k = 2, budget X0_um)" in text
    unstated = [n for n, v in result["values"].items()
                if v["uncertainty"] is None and not n.startswith("u_")]
    assert text.count("no uncertainty stated") == len(unstated) + 1  # and the note's
    # no pixel-size calibration in this store: the data sheet's k was used, and it says so
    (place,) = result["provenance"]["nominal_pixel_size"]["read_at"]
    assert place.endswith("lib/pixel.mprog:6")  # camera_pixel_size() in pixel_size()
    assert [n.attrs["class"] for n in page.with_class("warn")] == ["note warn"]
    assert "Nominal pixel size." in text and place in text


def test_guarded_checks_state_their_rule_and_each_verdict(tmp_path: Path) -> None:
    def check(value: float, passed: bool, verdict: str, guard: float | None) -> dict[str, Any]:
        return {"name": "E_um", "value": value, "nominal": 0.0, "lower": -10.0, "upper": 10.0,
                "unit": "µm", "passed": passed, "verdict": verdict, "guard": guard,
                "rule": "simple acceptance" if guard is None else "guarded acceptance",
                "line": 5}
    checks = [check(3.0, True, "conforms", 4.0), check(8.2, False, "not proven", 4.0),
              check(15.0, False, "does not conform", 4.0), check(8.2, True, "pass", None)]
    (tmp_path / "result.json").write_text(json.dumps({"status": "completed", "checks": checks}))
    html = build_report(load_run(tmp_path))
    page = scan(html)
    text = page.plain_text
    assert ("1 of 4 checks out of tolerance; 1 of 4 not proven to conform (within the guard "
            "band of a limit)") in text
    assert _texts(html, r'span class="badge [a-z]+"') == [
        "conforms", "NOT PROVEN", "DOES NOT CONFORM", "pass"]
    assert text.count("guarded acceptance, guard band U = 4.0 µm") == 3
    assert "Simple acceptance: a value passes when it lies within its limits" in text
    # the series of E_um: each guarded value with its ± U bar, coloured by its verdict
    assert [d.attrs["class"] for d in page.with_class("dot")] == [
        "dot pass", "dot unproven", "dot fail", "dot pass"]
    assert [g.attrs["class"] for g in page.with_class("guard")] == [
        "guard pass", "guard unproven", "guard fail"]


def test_values_show_their_uncertainty_or_that_none_was_stated(tmp_path: Path) -> None:
    values = {
        "X0": {"value": 204.83312, "unit": "mm", "description": "the axis origin, X",
               "uncertainty": {"U": 0.977, "k": 2.0, "unit": "µm", "budget": "X0_um"}},
        "gap": {"value": 3.0, "unit": "mm", "description": None,
                "uncertainty": {"U": 0.5, "k": None, "unit": "µm", "budget": None}},
        "Y1": {"value": 296.4675, "unit": "mm", "description": None, "uncertainty": None},
        "e": {"value": {"offset": {"value": 1.5, "unit": "px"}}, "unit": None, "kind": "edge",
              "description": None, "uncertainty": None},
    }
    (tmp_path / "result.json").write_text(json.dumps({"status": "completed", "values": values}))
    rows = _texts(build_report(load_run(tmp_path)), "tr")
    assert "X0204.83312 mmU = 0.98 µm (k = 2, budget X0_um)the axis origin, X" in rows
    assert "gap3.00000 mmU = 0.50 µm (k not stated)" in rows
    assert "Y1296.46750 mmno uncertainty stated" in rows
    assert not any(r.startswith("e") and "no uncertainty" in r for r in rows)  # a record


def test_the_calibrations_used_are_listed_with_their_values(tmp_path: Path) -> None:
    used = [{"id": 4, "program": "calibrate_axis", "saved_at": "2026-12-17T14:32:57Z",
             "run_dir": "runs/cal", "values": {"origin_mm": [204.8, 278.5, -10.3],
                                               "direction": [0.0, 0.0, 1.0],
                                               "u_X0_um": {"value": 0.489, "unit": "µm"}}},
            {"id": 5, "program": "calibrate_pixel_size", "saved_at": "2026-12-17T15:00:00Z",
             "run_dir": "runs/pix", "values": {"k_ratio": {"value": 1.0003, "unit": "1"}}}]
    (tmp_path / "result.json").write_text(json.dumps(
        {"status": "completed", "provenance": {"calibrations_used": used}}))
    (text,) = _texts(build_report(load_run(tmp_path)), 'section id="used"')
    assert "#4 from calibrate_axis" in text and "#5 from calibrate_pixel_size" in text
    assert "axis origin O_R (X, Y, Z)(204.80000, 278.50000, −10.30000) mm" in text
    assert "u_X0_um0.489 µm" in text and "k_ratio1.0003" in text
    assert text.count("not saved with this calibration") == 1  # the pixel size's


def _texts(html: str, opening: str) -> list[str]:
    """The text inside each element opened by `<OPENING ...>` (not nested in its own kind),
    thin spaces (between a number and its unit) as spaces."""
    tag = opening.split()[0]
    return [scan(inner).plain_text.replace("\u2009", " ")
            for inner in re.findall(rf"<{opening}[^>]*>(.*?)</{tag}>", html, re.S)]


def _mono10_record(folder: Path) -> Path:
    """A run of a fake Mono10 camera (10-bit levels in 16-bit words, stepping from 20 % to
    50 % of 1023: under the 10 % minimum contrast against 4095 or 65535) whose frame was
    captured, saved and its edge measured."""
    image = edge_image((96, 128), offset_px=-4.2, angle_deg=0.5, blur_sigma_px=1.2, dark=0.2,
                       bright=0.5, dtype=np.uint16)
    frame = np.asarray(np.rint(image / 65535.0 * 1023.0), np.uint16)
    camera = FakeMachine(shape=frame.shape, frame_pixels=frame, frame_bits=10)
    outcome, _ = run_text(folder, "capture\ne = edge vertical\nreport e\n", machine=camera,
                          vision=rotcal.vision)
    assert outcome.exit_code == 0, outcome.error
    return folder / "run"


def _edge_caption_and_points(run: Path) -> tuple[str, int]:
    html = build_report(load_run(run))
    (caption,) = _texts(html, 'figure class="edge"')
    return caption, len(scan(html).with_class("pt"))


def test_an_edge_figure_takes_its_frame_s_bit_depth(tmp_path: Path) -> None:
    """The full scale of an edge figure (its re-measurement, its grey levels) is its
    frame's, as the capture event records it; for an older journal, what the saved PNG
    states (sBIT); for an older image too, the camera's in the machine description."""
    run = _mono10_record(tmp_path)
    caption, points = _edge_caption_and_points(run)
    assert "grey levels linear, 0 to 1023 (10-bit)" in caption and points >= 30
    journal_path = run / "journal.jsonl"
    events = [json.loads(line) for line in journal_path.read_text().splitlines()]
    journal_path.write_text("".join(json.dumps({k: v for k, v in e.items() if k != "bit_depth"})
                                    + "\n" for e in events))
    caption, points = _edge_caption_and_points(run)
    assert "0 to 1023 (10-bit)" in caption and points >= 30
    image = run / "images" / "capture_0001.png"
    assert cv2.imwrite(str(image), read_grey(image))  # no sBIT now
    caption, points = _edge_caption_and_points(run)
    assert "0 to 65535 (the pixel type's full scale)" in caption and points == 0
    result = json.loads((run / "result.json").read_text())
    result["provenance"]["machine"] = {"camera": {"bit_depth": 10}}
    (run / "result.json").write_text(json.dumps(result))
    caption, points = _edge_caption_and_points(run)
    assert "0 to 1023 (10-bit)" in caption and points >= 30


def test_a_list_of_records_shows_as_one_table_a_row_per_item(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
holes = []
repeat 2 as i
    append holes {name: "H1", diameter: 0.5 mm + i * 1 um, position: (i * 1 mm, 0 mm, \\
                  0 mm), axis_angle: 30 deg}
end
report holes
""")
    assert outcome.exit_code == 0, outcome.error
    page = scan(build_report(load_run(tmp_path / "run")))
    values = page.plain_text.split("Values", 1)[1]
    assert "namediameterpositionaxis_angle" in values  # the inner table's header row
    assert "H10.50000\u2009mm(0.00000, 0.00000, 0.00000)\u2009mm30.00000\u2009deg" in values
    assert "H10.50100\u2009mm(1.00000, 0.00000, 0.00000)\u2009mm" in values


def test_an_edge_on_a_window_s_capture_is_drawn_where_the_window_holds_it(
        tmp_path: Path) -> None:
    """The edge's offset is the whole sensor's (issue 20); the figure places it in the
    saved window by the window its capture event records, and finds it again there."""
    image = edge_image((96, 128), offset_px=-4.2, angle_deg=0.5, blur_sigma_px=1.2,
                       dtype=np.uint16)
    camera = FakeMachine(shape=image.shape, frame_pixels=image, frame_bits=16)
    outcome, _ = run_text(tmp_path, "capture in region(8 px, 16 px, 88 px, 80 px)\n"
                                    "e = edge vertical\nreport e\n", machine=camera,
                          vision=rotcal.vision)
    assert outcome.exit_code == 0, outcome.error
    run = tmp_path / "run"
    caption, points = _edge_caption_and_points(run)
    assert "Measured again within 40 px of the recorded line" in caption and points >= 20
    assert "of 80 × 64 px" in caption and "blue cross: the sensor's centre" in caption
    journal_path = run / "journal.jsonl"  # without the window, the line lands 16 px off
    events = [json.loads(line) for line in journal_path.read_text().splitlines()]
    journal_path.write_text("".join(json.dumps({k: v for k, v in e.items() if k != "window"})
                                    + "\n" for e in events))
    caption, points = _edge_caption_and_points(run)
    assert "not the recorded offset" in caption and points == 0


def test_the_run_s_report_from_its_frames_in_memory_is_the_one_its_files_make(
        calibration_run: Path, tmp_path: Path) -> None:
    """`rotcal run` hands the report the pixels it saved (no decoding them again): its
    report.html is the one the record's files make, and the frames handed over are used
    in place of the files."""
    written = (calibration_run / "report.html").read_text(encoding="utf-8")
    assert build_report(load_run(calibration_run)) == written
    copy = tmp_path / "run"
    shutil.copytree(calibration_run, copy)
    names = sorted(f"images/{p.name}" for p in (copy / "images").glob("*.png"))
    assert names
    frames = {name: read_grey(copy / name) for name in names}
    for name in names:
        (copy / name).write_bytes(b"")  # undecodable: only the frames can show them
    shown = build_report(load_run(copy), frames)
    assert shown.count("data:image/jpeg") == written.count("data:image/jpeg") > 0
    assert "image missing" not in shown
    assert "image missing" in build_report(load_run(copy))
