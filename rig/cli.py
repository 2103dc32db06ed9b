"""The `rig` command line: a thin shell over the rig package.

Each subcommand lives in its own module under rig/commands/ and exposes
`register(subparsers)`, which adds its parser and sets `func` to a callable
`run(args) -> int`. Errors the user can act on end as one line on stderr:
exit 2 for bad input (`UsageError`), exit 1 for a run that failed (`RunFailed`,
device errors). Nothing here catches errors to hide them: an unexpected
exception is still reported, as one line, with exit 1.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rig import __version__
from rig.errors import RunFailed, UsageError

# Order is the order of `rig --help`.
COMMAND_MODULES = (
    "rig.commands.sweep",
    "rig.commands.ramp",
    "rig.commands.scan",
    "rig.commands.show",
    "rig.commands.runs",
    "rig.commands.gui",
    "rig.commands.calibrate",
    "rig.commands.model",
    "rig.commands.envelope",
    "rig.commands.devices",
    "rig.commands.selftest",
    "rig.commands.sim_daq",
)


class _ArgumentParser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's default prints usage; one line is enough
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(
        prog="rig",
        description="AFM air-stream rig: pressure sweeps, grating scans, calibrations and the "
        "paper's cantilever model, on the simulated rig (default) or real hardware. "
        "Values take units: --stop 20kPa, --speed 112um/s.",
    )
    parser.add_argument("--version", action="version", version=f"rig {__version__}")
    subparsers = parser.add_subparsers(
        title="commands", dest="command", required=True, parser_class=_ArgumentParser
    )
    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:  # a command not built yet is simply absent
                continue
            raise
        module.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    from rig.engine.signals import install_process_handlers

    control = install_process_handlers()
    try:
        args = build_parser().parse_args(argv)
        from rig.engine import command

        command.set_from_arguments(args)
        if not getattr(args, "stops_by_request", False):
            from rig.engine.signals import interrupt_instead

            if control.stop_reason is not None:  # came while the command was starting
                print(f"rig: {control.stop_reason}", file=sys.stderr)
                return 1
            interrupt_instead()
        code = int(args.func(args) or 0)
        if control.stop_reason is not None and code == 0:
            # the request came when there was no run to stop (before it, or after it had
            # completed): the command still ends as stopped, with its files complete
            print(f"rig: {control.stop_reason}; what was done is complete", file=sys.stderr)
            return 1
        return code
    except UsageError as exc:
        from rig.parameters import ParameterError

        text = exc.for_command_line() if isinstance(exc, ParameterError) else str(exc)
        print(f"rig: error: {text}", file=sys.stderr)
        return 2
    except RunFailed as exc:
        print(f"rig: run failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # only where no handler was installed (not the main thread)
        print("rig: interrupted", file=sys.stderr)
        return 1
    except Exception as exc:  # last resort: one line, never a traceback
        print(f"rig: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    finally:
        from rig.engine import command
        from rig.engine.signals import release_process_handlers

        command.clear()
        release_process_handlers(restore=argv is not None)


if __name__ == "__main__":
    raise SystemExit(main())
