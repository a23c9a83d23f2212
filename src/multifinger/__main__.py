"""``python -m multifinger`` runs the command line."""

import sys

from multifinger.cli import main

sys.exit(main())
