"""``python -m parallel_ctc ...`` is ``parallel-ctc ...``."""

import sys

from parallel_ctc.cli import main

sys.exit(main())
