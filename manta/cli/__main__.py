"""`python -m manta.cli ...`: the `manta` command."""
import sys

from .command import main

sys.exit(main())
