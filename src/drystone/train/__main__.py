"""``python -m drystone.train train|eval ...`` (the same commands as ``drystone train|eval``)."""

import sys

from drystone.train.cli import main

sys.exit(main())
