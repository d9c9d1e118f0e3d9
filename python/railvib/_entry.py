"""The ``railvib`` command's entry point: Ctrl-C and SIGTERM are taken from the first statement
on, and until the command has imported what it needs (a loaded machine can take seconds there)
a signal ends the program at once with one line and the usual exit code (130, 143): never a
traceback, and never swallowed by a library's ``except:`` inside an import, which a
KeyboardInterrupt raised there could be (the run then went on, or died by SIGINT)."""

import os
import signal
import sys


def _during_start_up(signum, frame):
    try:
        sys.stderr.write("railvib: interrupted during start-up; nothing was written\n")
        sys.stderr.flush()
    finally:
        os._exit(143 if signum == signal.SIGTERM else 130)


def main() -> int:
    signal.signal(signal.SIGINT, _during_start_up)
    signal.signal(signal.SIGTERM, _during_start_up)
    from . import cli

    cli.EXIT_AT_ONCE_ON_INTERRUPT = True
    return cli.main()
