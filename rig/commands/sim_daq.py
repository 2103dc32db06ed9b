"""`rig sim-daq`: serve the simulated USB-6361 over the NI gRPC Device Server protocol.

Any nidaqmx program, not only this rig, can then be run against the simulated rig by
passing `grpc_options` (docs/nidaqmx-sim.md). Runs until Ctrl-C or SIGTERM; on the way
out it prints how many calls it answered and any it could not (UNIMPLEMENTED or not
modelled), so a third-party script's gaps are visible.
"""

from __future__ import annotations

import signal
import sys

from rig.errors import UsageError

_CONNECT_SNIPPET = """\
Connect from Python (nidaqmx[grpc]==1.7.0):
    import grpc, nidaqmx
    options = nidaqmx.GrpcSessionOptions(grpc.insecure_channel("{address}"), "")
    with nidaqmx.Task(grpc_options=options) as task:
        task.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=0.0, max_val=5.0)
Wiring: {wiring}
Pace: {pace}. Ctrl-C to stop."""


# Repeated here so that `rig --help` does not import grpc and nidaqmx (0.4 s);
# tests/test_nidaq_device.py checks they match sim_backends.nidaqmx_grpc.
DEFAULT_PORT = 31763
PACES = ("fast", "realtime")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "sim-daq",
        help="serve a simulated USB-6361 to nidaqmx programs (NI gRPC Device Server)",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"loopback TCP port (default {DEFAULT_PORT}; 0 picks a free one)",
    )
    parser.add_argument("--seed", type=int, default=0, help="simulated world seed (default 0)")
    parser.add_argument(
        "--pace",
        choices=PACES,
        default="realtime",
        help="realtime: samples arrive at the wall-clock rate (default); "
        "fast: a read returns at once and moves the world on",
    )
    parser.set_defaults(func=run)


def _stop_on_sigterm(signum, frame) -> None:
    raise KeyboardInterrupt


def run(args) -> int:
    from sim_backends.nidaqmx_grpc import SimulatedDaqServer

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: a TCP port is 0..65535")
    try:
        server = SimulatedDaqServer(port=args.port, pace=args.pace, seed=args.seed)
    except OSError as exc:
        raise UsageError(f"{exc}; choose another with --port") from None
    previous = signal.signal(signal.SIGTERM, _stop_on_sigterm)
    server.start()
    try:
        print(f"simulated USB-6361 (Dev1) serving nidaqmx_grpc.NiDAQmx on {server.address}")
        print(
            _CONNECT_SNIPPET.format(
                address=server.address, wiring=server.daq.wiring.describe(), pace=args.pace
            ),
            flush=True,
        )
        try:
            server.wait()
        except KeyboardInterrupt:
            pass
    finally:
        server.stop()
        signal.signal(signal.SIGTERM, previous)
    print(f"stopped; {server.call_log.summary()}", flush=True)
    problems = server.call_log.problems()
    if problems:
        print(
            f"rig sim-daq: {len(problems)} call(s) were not answered faithfully (see above)",
            file=sys.stderr,
        )
    return 0
