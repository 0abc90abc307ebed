"""``python -m memsgyro_ctrl`` is the ``memsgyro`` command."""

import sys

from .cli import main

sys.exit(main())
