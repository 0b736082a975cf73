"""`python -m pixeldrive.cli`: the `pixeldrive` command, run by this interpreter."""

import sys

from . import main

sys.exit(main())
