"""The ``railvib`` command's entry point: Ctrl-C and SIGTERM are taken from the first statement
on, before the command line and its imports load (a loaded machine can take seconds there), so
that a signal during start-up ends the program with one line and the usual exit code (130, 143),
never a traceback."""

import signal
import sys


def _during_start_up(signum, frame):
    print("railvib: interrupted during start-up; nothing was written", file=sys.stderr)
    raise SystemExit(143 if signum == signal.SIGTERM else 130)


def main() -> int:
    signal.signal(signal.SIGINT, _during_start_up)
    signal.signal(signal.SIGTERM, _during_start_up)
    from .cli import main as cli_main

    signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C is a KeyboardInterrupt from here
    return cli_main()
