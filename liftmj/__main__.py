"""`python -m liftmj` runs the command line."""

import sys

from liftmj.cli import main

sys.exit(main())
