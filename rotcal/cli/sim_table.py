"""`rotcal sim table`: serve the virtual machine's rotary table over Modbus TCP.

The served table uses the register map of docs/drivers.md (or a machine configuration's),
so `rotcal run --machine programs/machines/hybrid_modbus.toml` and any Modbus client
(e.g. `mbpoll`) can drive it. It binds to 127.0.0.1 unless `--host` says otherwise.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from rotcal.drivers.config import ConfigError, load_machine_config
from rotcal.drivers.modbus_registers import RegisterMap
from rotcal.drivers.modbus_table import is_host
from rotcal.drivers.sim_table import MAX_TIME_SCALE, SimTableServer
from rotcal.drivers.virtual import (
    EXAMPLE_SCENE,
    SceneError,
    VirtualMachine,
    load_scene,
    parse_scene,
)
from rotcal.machine import MachineError

DEFAULT_PORT = 5020  # 502 needs root


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "table",
        help="serve the virtual rotary table over Modbus TCP",
        description="Serve the virtual machine's rotary table over Modbus TCP until "
        "interrupted (Ctrl-C). Moves take the table's simulated motion time, scaled by "
        "--time-scale. Prints the address it listens on. Exit 0, or 1 with a message.",
    )
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=None,
                   help=f"TCP port (default {DEFAULT_PORT}, or the --machine config's; "
                   "0 picks a free one)")
    p.add_argument("--scene", metavar="FILE", default=None,
                   help="scene file of the virtual machine (default: the built-in example)")
    p.add_argument("--time-scale", type=float, default=1.0, metavar="FACTOR",
                   help="real seconds per simulated second of motion (0.01: 100x faster)")
    p.add_argument("--machine", metavar="CONFIG", default=None,
                   help="take the register map, device id and port from this machine "
                   "configuration's [table.modbus] section")
    p.set_defaults(func=run)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    try:
        server = _server(args)
        server.start()
    except (SceneError, ConfigError, MachineError, ValueError) as exc:
        print(f"rotcal sim table: error: {exc}", file=sys.stderr)
        return 1
    print(f"serving the virtual rotary table on {server.host}:{server.port} "
          f"(Modbus device {server.device_id}); Ctrl-C stops", flush=True)
    # both, explicitly: a process started in the background by a shell inherits SIGINT
    # ignored, and Python then installs no Ctrl-C handler of its own
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        server.serve_until_interrupted()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


def _server(args: argparse.Namespace) -> SimTableServer:
    if not 0 <= (args.port if args.port is not None else 0) <= 65535:
        raise ValueError(f"--port {args.port} is outside 0..65535")
    if not 0 <= args.time_scale <= MAX_TIME_SCALE:  # NaN fails this too
        raise ValueError(f"--time-scale {args.time_scale} must be a number from 0 to "
                         f"{MAX_TIME_SCALE:g} (real seconds per simulated second)")
    if not is_host(args.host):
        raise ValueError(f"--host {args.host!r} must name an address of this computer to "
                         "listen on (e.g. 127.0.0.1); an empty one would mean every address")
    registers, device_id, port = RegisterMap(), 1, DEFAULT_PORT
    if args.machine is not None:
        modbus = load_machine_config(Path(args.machine)).spec.table.modbus
        if modbus is None:
            raise ConfigError(f"{args.machine}: the table is not driven over Modbus")
        registers, device_id, port = modbus.registers.register_map(), modbus.device_id, modbus.port
    scene = (load_scene(args.scene) if args.scene is not None
             else parse_scene(EXAMPLE_SCENE, "<built-in example scene>"))
    return SimTableServer(
        VirtualMachine(scene).table,
        host=args.host,
        port=args.port if args.port is not None else port,
        registers=registers,
        device_id=device_id,
        time_scale=args.time_scale,
    )
