"""``python -m pontryagin_cov``: the command line, as `pontryagin-cov` (`pontryagin_cov.cli`)."""

import sys

from .cli import main

sys.exit(main())
