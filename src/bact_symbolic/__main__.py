"""`python -m bact_symbolic`: the ``bact`` command line."""

import sys

from bact_symbolic.cli import program

sys.exit(program())
