"""`python -m liftmj` runs the command line."""

import sys

from liftmj.cli import main

if __name__ == "__main__":  # not when a spawned batch worker re-imports this module
    sys.exit(main())
