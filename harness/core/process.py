"""How the harness's commands end their process."""
import os
import sys
import traceback

from harness.core.fmu import remove_extracted


def run_and_exit(main):
    """Run a command's ``main()`` and end the process with its exit code.

    The process ends by ``os._exit``, without the C exit handlers: there pythonfmu 0.7's
    native layer releases its interpreter state twice, a write to freed heap memory that can
    abort a process that loaded one of its FMUs (docs/fmi-notes.md, "Hosts").  Python's own
    clean-up is skipped too, so ``main()`` closes its files and pools itself.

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
    remove_extracted()          # os._exit runs no atexit handler
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)
