"""`rig ramp`: the setpoint ramps at a constant rate; displacement binned by pressure."""

from __future__ import annotations

from rig.commands._run import given_values, json_safe, run_protocol
from rig.commands.sweep import add_common_run_options
from rig.parameters import add_options
from rig.protocols import pressure_ramp


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "ramp",
        help="pressure ramp at a constant rate; displacement vs pressure in bins",
        description=__doc__,
    )
    add_options(parser, pressure_ramp.PARAMETERS)
    add_common_run_options(parser)
    parser.add_argument("--json", action="store_true", help="print the bin table as JSON")
    parser.set_defaults(func=run, stops_by_request=True)


def _bins_json(rows) -> dict:
    return {"bins": [json_safe(r) for r in (rows or [])]}


def run(args) -> int:
    from rig.plotting import plot_ramp

    given = given_values(args, pressure_ramp.PARAMETERS)
    return run_protocol(args, pressure_ramp.NAME, given, plot=plot_ramp, json_result=_bins_json)
