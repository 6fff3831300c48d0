"""``python -m planargrasp``: the same command line as ``planargrasp``."""

from planargrasp.cli.main import run

if __name__ == "__main__":
    run()
