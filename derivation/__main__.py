"""`python -m bact_symbolic.derivation`: derive and generate the numeric modules."""

import sys

from bact_symbolic.derivation.generate import main

sys.exit(main())
