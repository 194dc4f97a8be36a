"""``python -m avtest``: the same as the ``avtest`` console script."""

import sys

from avtest.cli import main

if __name__ == "__main__":
    sys.exit(main())
