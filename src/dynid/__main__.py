"""``python -m dynid`` runs the command line."""

import sys

from dynid.cli import main

sys.exit(main())
