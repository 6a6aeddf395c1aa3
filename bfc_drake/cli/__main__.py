"""`python -m bfc_drake.cli`: the command line (importing the package installed the signal
handlers)."""

import sys

from bfc_drake.cli import entry

if __name__ == "__main__":
    sys.exit(entry())
