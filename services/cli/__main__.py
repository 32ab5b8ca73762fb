"""`python -m services.cli`: the `pleura` command, for child processes of the same interpreter."""

import sys

from services.cli import main

sys.exit(main())
