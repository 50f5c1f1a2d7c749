"""`python -m bridge.cli sitl ...`: `manta sitl` without manta's CLI."""
from . import main

raise SystemExit(main())
