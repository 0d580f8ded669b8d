"""python -m bench.peers: see run.py."""

import sys

from .run import main

sys.exit(main())
