"""`python -m bact_symbolic.derivation`: derive and generate the numeric modules."""

import os
import sys

from bact_symbolic.derivation.generate import main

status = main()
# Leave without the interpreter's teardown: freeing SymPy's caches object by
# object takes a few tenths of a second (a sixth of the whole run), and
# nothing is left to write: the files are closed, the streams flushed here.
sys.stdout.flush()
sys.stderr.flush()
os._exit(status)
