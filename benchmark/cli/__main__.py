"""``python -m hfbench.cli``: the ``hfbench`` command."""

import sys

from hfbench.cli.entry import main

sys.exit(main())
