import signal
import sys

try:
    from .cli import main

    code = main()
except KeyboardInterrupt:  # Ctrl-C while the command line itself was being imported
    from .early_interrupt import end_summary

    end_summary(sys.argv[1:])
    print("error: interrupted (Ctrl-C)", file=sys.stderr)
    code = 130
signal.signal(signal.SIGINT, signal.SIG_IGN)  # the outcome is decided: a late Ctrl-C cannot change the exit code
sys.exit(code)
