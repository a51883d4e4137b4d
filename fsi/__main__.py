"""``python -m fsi``: the command line of the ``fsi`` entry point (fsi.cli)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
