"""``python -m planargrasp``: the same command line as ``planargrasp``."""

import sys

from planargrasp.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
