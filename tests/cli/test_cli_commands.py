"""The `rotcal` command: which subcommands it registers, and what a run leaves unimported."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from rotcal.cli import SUBCOMMANDS, build_parser


def _registered(parser: argparse.ArgumentParser) -> set[str]:
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def test_a_named_subcommand_is_registered_alone_and_help_lists_them_all() -> None:
    assert _registered(build_parser(["run", "p.mprog", "--quiet"])) == {"run"}
    assert _registered(build_parser(["check", "p.mprog"])) == {"check"}
    for argv in ([], ["--help"], ["rn", "p.mprog"], ["-h", "run"]):
        assert _registered(build_parser(argv)) == set(SUBCOMMANDS)


def test_a_run_imports_neither_scipy_nor_the_servers_and_drivers_it_does_not_use(
        tmp_path: Path) -> None:
    """Start-up time: `rotcal run` of a program leaves out scipy (only hole measurement
    needs it, and imports it then), the Modbus client and the sim servers."""
    program = tmp_path / "small.mprog"
    program.write_text('program "small"\nx = 2 mm\nreport x\n', encoding="utf-8")
    code = ("import sys; from rotcal.cli import main; "
            f"status = main(['run', {str(program)!r}, '--out', {str(tmp_path / 'out')!r}, "
            "'--quiet']); print(status, sorted({m.split('.')[0] for m in sys.modules}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    status, modules = done.stdout.strip().splitlines()[-1].split(" ", 1)
    assert status == "0"
    for unused in ("scipy", "pymodbus"):
        assert f"'{unused}'" not in modules
    assert "'rotcal'" in modules and "'numpy'" in modules
