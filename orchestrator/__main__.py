import signal
import sys

from .early_interrupt import exit_code, handle_termination, signal_name

handle_termination()  # SIGTERM and SIGHUP from here on end the command like Ctrl-C
try:
    from .cli import main

    code = main()
except KeyboardInterrupt:  # Ctrl-C while the command line itself was being imported
    from .early_interrupt import end_summary

    end_summary(sys.argv[1:])
    print(f"error: interrupted ({signal_name()})", file=sys.stderr)
    code = exit_code()
for _signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the outcome is decided: a late signal cannot change it
    signal.signal(_signum, signal.SIG_IGN)
sys.exit(code)
