"""python -m ergoshort <command>: each command imports only what it needs."""
from __future__ import annotations

import argparse

from ..guard import Parser, run_command
from . import (complete, demo, design, diversity, draw, evaluate, explain, export, export_plan, generate, plausible,
               reproduce, room_sizes, train)

# a command is a module with COMMAND = (name, help, add_arguments, run), listed here in --help's order
COMMANDS = {name: (help_, add_args, run) for name, help_, add_args, run in (
    m.COMMAND for m in (demo, draw, evaluate, train, generate, room_sizes, plausible, export, export_plan, design,
                        explain, complete, reproduce, diversity))}


def build_parser() -> argparse.ArgumentParser:
    ap = Parser(prog="python -m ergoshort", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="command", parser_class=Parser)
    for name, (help_, add_args, _) in COMMANDS.items():
        add_args(sub.add_parser(name, help=help_, description=help_))
    return ap


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return run_command(COMMANDS[a.cmd][2], a)
