"""How the harness's commands end their process."""
import sys
import traceback


def run_and_exit(main):
    """Run a command's ``main()`` and end the process with its exit code.

    An exception is reported the way Python reports it, an interrupt as "interrupted" with
    code 130, a message returned or raised with SystemExit on stderr with code 1.  The
    process then exits normally, through Python's and the C exit handlers.

    Parameters
    ----------
    main : callable
        Returns the exit code (an int, None for 0, or a message string for 1).
    """
    try:
        code = main()
    except SystemExit as exc:
        code = exc.code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        code = 130
    except BaseException:       # noqa: BLE001 -- reported, then the same exit as Python's
        traceback.print_exc()
        code = 1
    if isinstance(code, str):
        print(code, file=sys.stderr)
        code = 1
    sys.exit(code or 0)
