"""harness/core/process.py: run_and_exit ends a command's process with main()'s exit code,
through the exit handlers, with what main() printed.  Each case runs in a child process."""
import subprocess
import sys
import textwrap

import pytest

CASES = {
    # main's body -> (exit code, text on stderr or None)
    "return 0": (0, None),
    "return None": (0, None),
    "return 3": (3, None),
    "return 'bad input'": (1, "bad input"),
    "raise SystemExit(2)": (2, None),
    "raise SystemExit('error: no such file')": (1, "error: no such file"),
    "raise KeyboardInterrupt": (130, "interrupted"),
    "raise ValueError('boom')": (1, "ValueError: boom"),
}


def run(body):
    code = textwrap.dedent(f"""
        import atexit, sys
        from harness.core.process import run_and_exit
        atexit.register(lambda: print("atexit ran", file=sys.stderr))
        def main():
            print("printed by main", end="")      # no newline: still in stdout's buffer
            {body}
        run_and_exit(main)
        print("after run_and_exit", file=sys.stderr)
    """)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize("body", list(CASES))
def test_exit_code_and_message(body):
    code, said = CASES[body]
    r = run(body)
    assert r.returncode == code, r.stderr
    assert r.stdout == "printed by main"
    if said is not None:
        assert said in r.stderr
    # the process ends there, through Python's exit handlers
    assert "after run_and_exit" not in r.stderr and "atexit ran" in r.stderr


def test_an_unexpected_exception_prints_its_traceback():
    r = run("raise ValueError('boom')")
    assert "Traceback (most recent call last)" in r.stderr


def test_a_message_of_systemexit_is_printed_once_without_a_traceback():
    r = run("raise SystemExit('error: no such file')")
    assert r.stderr.count("error: no such file") == 1 and "Traceback" not in r.stderr
