"""`python -m formation_mj`: the `formation-mj` command line."""

import sys

from formation_mj.cli import main

sys.exit(main())
