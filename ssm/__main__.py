"""``python -m ssm``: the ``ssm`` command."""

import sys

from ssm.cli import main

sys.exit(main())
