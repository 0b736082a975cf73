"""`python -m pixeldrive`: the `pixeldrive` command, run by this interpreter."""

import sys

from .cli import main

sys.exit(main())
