"""``activetouch sim-abb``: serve a simulated ABB controller until Ctrl-C."""

from __future__ import annotations

import argparse
import time

from activetouch.cli.arguments import CommandError, SharedOptions, integer


def add_parser(sub: argparse._SubParsersAction, shared: SharedOptions) -> None:
    """Add ``sim-abb``."""
    sim_abb = sub.add_parser(
        "sim-abb",
        parents=[shared.debug],
        help="serve a simulated ABB controller (RAPID socket protocol) until Ctrl-C",
    )
    sim_abb.add_argument(
        "--port", type=integer(0, 65535), default=5000, help="port (0 picks a free one)"
    )
    sim_abb.add_argument("--host", default="127.0.0.1", help="address to bind (loopback)")
    sim_abb.add_argument(
        "--time-scale",
        type=float,
        default=1.0,
        help="real seconds per simulated second of motion (0: instant moves)",
    )
    sim_abb.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Run ``activetouch sim-abb`` until Ctrl-C; returns the exit status."""
    from activetouch.hardware.sim import SimulatedAbbController

    controller = SimulatedAbbController(args.host, args.port, time_scale=args.time_scale)
    try:
        controller.start()
    except OSError as exc:
        raise CommandError(f"cannot listen on {args.host}:{args.port}: {exc}") from exc
    host, port = controller.address
    # announced inside the try: a Ctrl-C right after the announcement is a clean stop too
    try:
        print(
            f"simulated ABB controller listening on {host}:{port} "
            f"(time scale {args.time_scale:g}); Ctrl-C stops it",
            flush=True,
        )
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("simulated ABB controller stopped", flush=True)
    finally:
        controller.stop()
