"""`python -m gadp_stack.cli`: the `gadp` command (`train` re-executes itself this way)."""

import sys

from gadp_stack.cli import main

sys.exit(main())
