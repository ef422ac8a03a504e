"""``python -m harness SUBCOMMAND ...``: the `t3nwr` command (harness/cli.py) from a
checkout, without the package installed."""
from harness.cli import main

if __name__ == "__main__":
    main()
