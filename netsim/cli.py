"""The ``netsim`` command line: parse, call a function that returns an exit code.

Each sub-command lives in its own module of :mod:`netsim.commands` and provides
``register(subparsers)``, which adds its parser and sets ``func`` (args -> exit code).
A module ``group__name.py`` registers ``netsim group name`` (``optimise__wess.py``).
Bad input (:class:`~netsim.foundation.errors.InputError`) prints one line to stderr and exits 2;
a run that fails its own checks (:class:`~netsim.foundation.errors.RunCheckError`: a ledger that
does not close, a solver that did not converge, a running time missed) prints one line and exits
1. Either way no result is written (see :class:`netsim.foundation.io.OutputFolder`).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from netsim import __version__
from netsim.foundation.errors import InputError, RunCheckError


GROUP_HELP = {
    "line": "generate line files (Kim & Chien's parabolic alignments)",
    "optimise": "energy-optimal speed profiles; WESS siting and sizing",
    "timetable": "convert timetables (GTFS to netsim's format)",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse exits 2 too; keep it one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    import netsim.commands as cmds

    parser = _Parser(prog="netsim", description="Energy simulation of DC electrified commuter railways.")
    parser.add_argument("--version", action="version", version=f"netsim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    groups: dict[str, argparse._SubParsersAction] = {}
    names = sorted(m.name for m in pkgutil.iter_modules(cmds.__path__) if not m.name.startswith("_"))
    # ``a.py`` is a top-level command; ``a__b.py`` is ``netsim a b`` (e.g. optimise__wess.py)
    for name in sorted(names, key=lambda n: ("__" in n, n)):
        mod = importlib.import_module(f"netsim.commands.{name}")
        if "__" not in name:
            mod.register(sub)
            continue
        group = name.split("__", 1)[0]
        if group not in groups:
            gp = sub.add_parser(group, help=GROUP_HELP.get(group, f"{group} sub-commands"))
            groups[group] = gp.add_subparsers(dest=f"{group}_command", metavar="SUBCOMMAND",
                                              parser_class=_Parser)
        mod.register(groups[group])
    return parser


def _name(args) -> str:
    sub = getattr(args, f"{args.command}_command", None)
    return f"netsim {args.command}" + (f" {sub}" if sub else "")


def run(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"{_name(args)}: error: {e}", file=sys.stderr)
        return 2
    except RunCheckError as e:
        print(f"{_name(args)}: the run failed its own checks, no results written: {e}",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("netsim: interrupted; no results written as complete", file=sys.stderr)
        return 130


def main() -> None:
    try:
        code = run()
        sys.stdout.flush()
    except BrokenPipeError:
        # the reader of our output went away (``netsim ... | head``): not an error of ours;
        # the rest of the output goes nowhere instead of into a traceback at exit
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    sys.exit(code)


if __name__ == "__main__":
    main()
